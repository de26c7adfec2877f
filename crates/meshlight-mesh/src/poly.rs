//! Polygon meshes: a vertex list and a face list in CSR form.
//!
//! ```text
//! face_offsets: [0,        4,           9 ]     faces + 1 entries
//! face_indices: [0 1 2 3,  0 1 4 2 3     ]     face i = indices[offsets[i]..offsets[i+1]]
//! ```

use glam::{Vec2, Vec3};
use rayon::prelude::*;

use crate::error::MeshError;

/// Optional per-vertex attributes that travel with the positions.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct VertexAttributes {
    /// Normals stored in the file, if any.
    pub normals: Option<Vec<Vec3>>,
    /// RGBA colours.
    pub colors: Option<Vec<[u8; 4]>>,
    /// Texture coordinates.
    pub uvs: Option<Vec<Vec2>>,
}

impl VertexAttributes {
    fn check(&self, n: usize) -> Result<(), MeshError> {
        let lens = [
            ("normals", self.normals.as_ref().map(Vec::len)),
            ("colors", self.colors.as_ref().map(Vec::len)),
            ("uvs", self.uvs.as_ref().map(Vec::len)),
        ];
        for (attribute, len) in lens {
            if let Some(found) = len
                && found != n
            {
                return Err(MeshError::AttributeLength {
                    attribute,
                    found,
                    expected: n,
                });
            }
        }
        Ok(())
    }
}

/// A polygon mesh whose invariants were checked once, when it was built.
///
/// Invariants: offsets start at 0, never decrease and end at `face_indices.len()`;
/// every index is below `positions.len()`; attributes have one entry per vertex;
/// positions are finite. Code that takes a `PolyMesh` relies on them.
#[derive(Debug, Clone, PartialEq)]
pub struct PolyMesh {
    positions: Vec<Vec3>,
    face_offsets: Vec<u32>,
    face_indices: Vec<u32>,
    /// Per-vertex attributes.
    pub attributes: VertexAttributes,
    /// Per-face RGBA colours, when the file has them (one per face).
    pub face_colors: Option<Vec<[u8; 4]>>,
}

impl PolyMesh {
    /// Builds a mesh from CSR buffers, checking every invariant.
    ///
    /// # Errors
    /// The first broken invariant.
    pub fn from_buffers(
        positions: Vec<Vec3>,
        face_offsets: Vec<u32>,
        face_indices: Vec<u32>,
        attributes: VertexAttributes,
    ) -> Result<PolyMesh, MeshError> {
        let n = positions.len();
        if u32::try_from(n).is_err() || u32::try_from(face_indices.len()).is_err() {
            return Err(MeshError::TooLarge);
        }
        let offsets_ok = face_offsets.first() == Some(&0)
            && face_offsets.last().copied() == Some(face_indices.len() as u32);
        if !offsets_ok {
            return Err(MeshError::BadOffsets {
                face: 0,
                indices: face_indices.len(),
            });
        }
        if let Some(face) = face_offsets.windows(2).position(|w| w[0] > w[1]) {
            return Err(MeshError::BadOffsets {
                face,
                indices: face_indices.len(),
            });
        }
        check_indices(&face_indices, n, |k| {
            face_offsets.partition_point(|&o| o as usize <= k) - 1
        })?;
        check_finite(&positions)?;
        attributes.check(n)?;
        Ok(PolyMesh {
            positions,
            face_offsets,
            face_indices,
            attributes,
            face_colors: None,
        })
    }

    /// Builds an all-triangle mesh from three indices per face.
    ///
    /// # Errors
    /// As [`PolyMesh::from_buffers`].
    pub fn from_triangles(
        positions: Vec<Vec3>,
        indices: Vec<u32>,
        attributes: VertexAttributes,
    ) -> Result<PolyMesh, MeshError> {
        let faces = indices.len() / 3;
        if !indices.len().is_multiple_of(3) || u32::try_from(indices.len()).is_err() {
            return Err(MeshError::BadOffsets {
                face: faces,
                indices: indices.len(),
            });
        }
        let offsets = (0..=faces as u32).map(|i| 3 * i).collect();
        PolyMesh::from_buffers(positions, offsets, indices, attributes)
    }

    /// Vertex positions.
    #[must_use]
    pub fn positions(&self) -> &[Vec3] {
        &self.positions
    }

    /// CSR offsets, `faces + 1` entries.
    #[must_use]
    pub fn face_offsets(&self) -> &[u32] {
        &self.face_offsets
    }

    /// All face indices, face after face.
    #[must_use]
    pub fn face_indices(&self) -> &[u32] {
        &self.face_indices
    }

    /// Number of faces.
    #[must_use]
    pub fn face_count(&self) -> usize {
        self.face_offsets.len() - 1
    }

    /// The vertex indices of face `i`.
    ///
    /// # Panics
    /// If `i >= self.face_count()`.
    #[must_use]
    pub fn face(&self, i: usize) -> &[u32] {
        &self.face_indices[self.face_offsets[i] as usize..self.face_offsets[i + 1] as usize]
    }

    /// The faces as a [`FaceList`](crate::FaceList), for the normal functions.
    #[must_use]
    pub fn faces(&self) -> crate::FaceList<'_> {
        crate::FaceList::polygons(&self.face_offsets, &self.face_indices)
    }

    /// Whether every face has exactly three vertices.
    #[must_use]
    pub fn is_all_triangles(&self) -> bool {
        self.face_indices.len() == 3 * self.face_count()
            && self.face_offsets.par_windows(2).all(|w| w[1] - w[0] == 3)
    }

    /// Takes the buffers back out: positions, offsets, indices, attributes.
    #[must_use]
    pub fn into_parts(self) -> (Vec<Vec3>, Vec<u32>, Vec<u32>, VertexAttributes) {
        (
            self.positions,
            self.face_offsets,
            self.face_indices,
            self.attributes,
        )
    }
}

/// Checks every index against `n`; `face_of(k)` names the face of index `k` for the error.
pub(crate) fn check_indices(
    indices: &[u32],
    n: usize,
    face_of: impl Fn(usize) -> usize,
) -> Result<(), MeshError> {
    let max = indices
        .par_chunks(1 << 16)
        .map(|c| c.iter().copied().max().unwrap_or(0))
        .max();
    if max.is_some_and(|m| m as usize >= n)
        && let Some(k) = indices.iter().position(|&i| i as usize >= n)
    {
        return Err(MeshError::IndexOutOfRange {
            face: face_of(k),
            index: indices[k],
            vertices: n,
        });
    }
    Ok(())
}

fn check_finite(positions: &[Vec3]) -> Result<(), MeshError> {
    if positions
        .par_chunks(1 << 16)
        .all(|c| c.iter().all(|p| p.is_finite()))
    {
        return Ok(());
    }
    let vertex = positions.iter().position(|p| !p.is_finite()).unwrap_or(0);
    Err(MeshError::NonFinitePosition { vertex })
}
