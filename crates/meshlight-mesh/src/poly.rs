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
///
/// A mesh whose faces are all triangles stores no offsets at all.
#[derive(Debug, Clone, PartialEq)]
pub struct PolyMesh {
    positions: Vec<Vec3>,
    /// `None` when every face is a triangle.
    face_offsets: Option<Vec<u32>>,
    face_indices: Vec<u32>,
    /// Per-vertex attributes.
    pub attributes: VertexAttributes,
    /// Per-face RGBA colours, when the file has them (one per face).
    pub face_colors: Option<Vec<[u8; 4]>>,
    /// The texture images the uvs index, and each face's image (indexed
    /// like the faces).
    pub textures: meshlight_ply::Textures,
}

impl PolyMesh {
    /// Makes the winding consistent in every edge-connected piece and turns
    /// each piece outwards (see [`plan_orientation`](crate::plan_orientation)),
    /// in place. Returns the plan that was applied.
    pub fn orient(&mut self) -> crate::OrientPlan {
        crate::steps::finish(self.orient_stepped(&crate::steps::Pause::never()))
    }

    /// [`PolyMesh::orient`] in steps that stop at `pause`'s points.
    pub async fn orient_stepped(&mut self, pause: &crate::steps::Pause) -> crate::OrientPlan {
        let plan = crate::orient::plan_orientation_stepped(
            &self.positions,
            self.faces(),
            self.attributes.normals.as_deref(),
            pause,
        )
        .await;
        pause.point().await;
        plan.apply(self.face_offsets.as_deref(), &mut self.face_indices);
        plan
    }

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
        let len = face_indices.len();
        let offsets_ok =
            face_offsets.first() == Some(&0) && face_offsets.last().copied() == Some(len as u32);
        if u32::try_from(len).is_err() {
            return Err(MeshError::TooLarge);
        }
        if !offsets_ok {
            return Err(MeshError::BadOffsets {
                face: 0,
                indices: len,
            });
        }
        if !face_offsets.par_windows(2).all(|w| w[0] <= w[1])
            && let Some(face) = face_offsets.windows(2).position(|w| w[0] > w[1])
        {
            return Err(MeshError::BadOffsets { face, indices: len });
        }
        let all_triangles = len == 3 * (face_offsets.len() - 1)
            && face_offsets
                .par_iter()
                .enumerate()
                .all(|(i, &o)| o as usize == 3 * i);
        let offsets = (!all_triangles).then_some(face_offsets);
        PolyMesh::checked(positions, offsets, face_indices, attributes)
    }

    /// Builds an all-triangle mesh from three indices per face (no offsets are stored).
    ///
    /// # Errors
    /// As [`PolyMesh::from_buffers`].
    pub fn from_triangles(
        positions: Vec<Vec3>,
        indices: Vec<u32>,
        attributes: VertexAttributes,
    ) -> Result<PolyMesh, MeshError> {
        if !indices.len().is_multiple_of(3) {
            return Err(MeshError::BadOffsets {
                face: indices.len() / 3,
                indices: indices.len(),
            });
        }
        if u32::try_from(indices.len()).is_err() {
            return Err(MeshError::TooLarge);
        }
        PolyMesh::checked(positions, None, indices, attributes)
    }

    fn checked(
        positions: Vec<Vec3>,
        face_offsets: Option<Vec<u32>>,
        face_indices: Vec<u32>,
        attributes: VertexAttributes,
    ) -> Result<PolyMesh, MeshError> {
        PolyMesh::checked_with(positions, face_offsets, face_indices, attributes, true)
    }

    /// As [`PolyMesh::checked`]; `check_bounds: false` when the indices were already
    /// checked against this vertex count (by the PLY reader).
    pub(crate) fn checked_with(
        positions: Vec<Vec3>,
        face_offsets: Option<Vec<u32>>,
        face_indices: Vec<u32>,
        attributes: VertexAttributes,
        check_bounds: bool,
    ) -> Result<PolyMesh, MeshError> {
        let n = positions.len();
        if u32::try_from(n).is_err() {
            return Err(MeshError::TooLarge);
        }
        if check_bounds {
            let faces = match &face_offsets {
                Some(o) => crate::FaceList::polygons(o, &face_indices),
                None => crate::FaceList::triangles(&face_indices),
            };
            check_indices(&face_indices, n, |k| match faces.offsets() {
                Some(o) => o.partition_point(|&x| x as usize <= k) - 1,
                None => k / 3,
            })?;
        }
        check_finite(&positions)?;
        attributes.check(n)?;
        Ok(PolyMesh {
            positions,
            face_offsets,
            face_indices,
            attributes,
            face_colors: None,
            textures: meshlight_ply::Textures::default(),
        })
    }

    /// Vertex positions.
    #[must_use]
    pub fn positions(&self) -> &[Vec3] {
        &self.positions
    }

    /// CSR offsets, `faces + 1` entries; `None` when every face is a triangle.
    #[must_use]
    pub fn face_offsets(&self) -> Option<&[u32]> {
        self.face_offsets.as_deref()
    }

    /// All face indices, face after face.
    #[must_use]
    pub fn face_indices(&self) -> &[u32] {
        &self.face_indices
    }

    /// The faces as a [`FaceList`](crate::FaceList), for the normal functions.
    #[must_use]
    pub fn faces(&self) -> crate::FaceList<'_> {
        match &self.face_offsets {
            Some(o) => crate::FaceList::polygons(o, &self.face_indices),
            None => crate::FaceList::triangles(&self.face_indices),
        }
    }

    /// Number of faces.
    #[must_use]
    pub fn face_count(&self) -> usize {
        self.faces().len()
    }

    /// The vertex indices of face `i`.
    ///
    /// # Panics
    /// If `i >= self.face_count()`.
    #[must_use]
    pub fn face(&self, i: usize) -> &[u32] {
        &self.face_indices[self.faces().range(i)]
    }

    /// Whether every face has exactly three vertices.
    #[must_use]
    pub fn is_all_triangles(&self) -> bool {
        self.face_offsets.is_none()
    }

    /// The mesh split along creases: `c`'s new vertices appended, each a copy of
    /// its source vertex's position, colour and texture coordinates; the moved
    /// corners repointed to them; and `c`'s normals as the vertex normals. The
    /// faces and face colours stay. The index buffer is patched in place.
    ///
    /// # Panics
    /// When `c` was not computed for this mesh (its sizes do not fit).
    #[must_use]
    pub fn split(mut self, c: crate::Creased) -> PolyMesh {
        let indices = std::mem::take(&mut self.face_indices);
        self.split_into(c, indices)
    }

    /// [`split`](Self::split), keeping this mesh (a viewer recomputes from it):
    /// every buffer is copied once, in parallel.
    ///
    /// # Panics
    /// As [`split`](Self::split).
    #[must_use]
    pub fn split_copy(&self, c: crate::Creased) -> PolyMesh {
        let mut indices = Vec::with_capacity(self.face_indices.len());
        indices.par_extend(self.face_indices.par_iter().copied());
        self.split_into(c, indices)
    }

    /// The split, with `indices` this mesh's index buffer (taken or copied).
    fn split_into(&self, c: crate::Creased, mut indices: Vec<u32>) -> PolyMesh {
        let n = self.positions.len();
        let total = c.normals.len();
        let sources = &c.new_vertex_sources;
        assert!(
            c.input_vertices() == n
                && sources.par_iter().all(|&s| (s as usize) < n)
                && c.moved_corners
                    .par_iter()
                    .all(|&(k, v)| (k as usize) < indices.len() && (v as usize) < total),
            "PolyMesh::split: the creases of another mesh"
        );
        // The invariants hold: new vertices copy finite positions, and every
        // index is an old one or a new vertex below `total`.
        c.apply(&mut indices);
        let attributes = VertexAttributes {
            normals: Some(c.normals),
            colors: self
                .attributes
                .colors
                .as_deref()
                .map(|v| extended(v, sources)),
            uvs: self.attributes.uvs.as_deref().map(|v| extended(v, sources)),
        };
        PolyMesh {
            positions: extended(&self.positions, sources),
            face_offsets: self.face_offsets.clone(),
            face_indices: indices,
            attributes,
            face_colors: self.face_colors.clone(),
            textures: self.textures.clone(),
        }
    }

    /// The face colours as vertex colours, for renderers that colour
    /// vertices: a vertex whose faces have more than one colour is copied
    /// once for each further colour (position, normal and texture
    /// coordinates with it), so every face keeps exactly its colour. A mesh
    /// with vertex colours, or without face colours, is returned as it is.
    /// Compute smooth normals before, so that a colour border is no crease.
    #[must_use]
    pub fn face_colors_to_vertices(mut self) -> PolyMesh {
        if self.attributes.colors.is_some() {
            return self;
        }
        let Some(fc) = self.face_colors.take() else {
            return self;
        };
        let n = self.positions.len();
        let mut colour: Vec<Option<[u8; 4]>> = vec![None; n];
        let mut copies: std::collections::HashMap<(u32, [u8; 4]), u32> =
            std::collections::HashMap::new();
        let mut sources: Vec<u32> = Vec::new();
        let faces = self.face_count();
        for f in 0..faces {
            let c = fc[f];
            let range = match &self.face_offsets {
                Some(o) => o[f] as usize..o[f + 1] as usize,
                None => 3 * f..3 * f + 3,
            };
            for k in range {
                let v = self.face_indices[k];
                match colour[v as usize] {
                    None => colour[v as usize] = Some(c),
                    Some(c0) if c0 == c => {}
                    Some(_) => {
                        let id = *copies.entry((v, c)).or_insert_with(|| {
                            sources.push(v);
                            (n + sources.len() - 1) as u32
                        });
                        self.face_indices[k] = id;
                    }
                }
            }
        }
        let mut colors: Vec<[u8; 4]> = colour
            .iter()
            .map(|c| c.unwrap_or([204, 204, 204, 255]))
            .collect();
        colors.resize(n + sources.len(), [0; 4]);
        for (&(_, c), &id) in &copies {
            colors[id as usize] = c;
        }
        self.positions = extended(&self.positions, &sources);
        self.attributes.normals = self
            .attributes
            .normals
            .as_deref()
            .map(|v| extended(v, &sources));
        self.attributes.uvs = self
            .attributes
            .uvs
            .as_deref()
            .map(|v| extended(v, &sources));
        self.attributes.colors = Some(colors);
        self
    }

    /// Takes the buffers back out: positions, offsets (`None` for triangles), indices, attributes.
    #[must_use]
    pub fn into_parts(self) -> (Vec<Vec3>, Option<Vec<u32>>, Vec<u32>, VertexAttributes) {
        (
            self.positions,
            self.face_offsets,
            self.face_indices,
            self.attributes,
        )
    }
}

/// `v` followed by `v[s]` for each source `s`, in one fresh buffer, in parallel.
fn extended<T: Copy + Send + Sync>(v: &[T], sources: &[u32]) -> Vec<T> {
    let mut out = Vec::with_capacity(v.len() + sources.len());
    out.par_extend(
        v.par_iter()
            .copied()
            .chain(sources.par_iter().map(|&s| v[s as usize])),
    );
    out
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
