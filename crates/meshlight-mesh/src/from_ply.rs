//! Building a [`PolyMesh`] from what `meshlight-ply` reads, moving its buffers.

use glam::{Vec2, Vec3};
use meshlight_ply::{Faces, PlyMesh};
use rayon::prelude::*;

use crate::error::MeshError;
use crate::poly::{PolyMesh, VertexAttributes};

impl PolyMesh {
    /// Builds a polygon mesh from a PLY mesh view. Positions, normals and uvs are
    /// moved, not copied (`[f32; 3]` and `Vec3` share a layout); triangle strips
    /// are appended as triangles after the faces. Normals that are all
    /// (0, 0, 0) are none ([`PlyMesh::zero_normals`]).
    ///
    /// # Errors
    /// As [`PolyMesh::from_buffers`].
    pub fn from_ply(mut mesh: PlyMesh) -> Result<PolyMesh, MeshError> {
        corner_uvs_to_vertices(&mut mesh);
        if mesh.zero_normals() {
            mesh.normals = None;
        }
        let PlyMesh {
            positions,
            normals,
            colors,
            uvs,
            faces,
            strip_triangles,
            face_colors,
            textures,
        } = mesh;
        let positions: Vec<Vec3> = bytemuck::allocation::cast_vec(positions);
        let attributes = VertexAttributes {
            normals: normals.map(bytemuck::allocation::cast_vec::<[f32; 3], Vec3>),
            colors,
            uvs: uvs.map(bytemuck::allocation::cast_vec::<[f32; 2], Vec2>),
        };
        let strips: &[u32] = bytemuck::cast_slice(&strip_triangles);
        let mut poly = match faces {
            Faces::Triangles { mut indices } => {
                indices.extend_from_slice(strips);
                // The PLY reader checked every index against the vertex count.
                PolyMesh::checked_with(positions, None, indices, attributes, false)?
            }
            Faces::Polygons {
                mut offsets,
                mut indices,
            } => {
                for t in strip_triangles.iter() {
                    indices.extend_from_slice(t);
                    offsets.push(indices.len() as u32);
                }
                PolyMesh::from_buffers(positions, offsets, indices, attributes)?
            }
        };
        poly.face_colors = face_colors.filter(|c| c.len() == poly.face_count());
        poly.textures = textures;
        if poly
            .textures
            .per_face
            .as_ref()
            .is_some_and(|p| p.len() != poly.face_count())
        {
            poly.textures = meshlight_ply::Textures::default();
        }
        Ok(poly)
    }

    /// [`PolyMesh::from_ply`] for real files: vertices with a NaN or
    /// infinite coordinate are left out (an organised scan marks its missing
    /// samples that way), with every face that uses one, and counted. The
    /// other vertices keep their order; faces are renumbered.
    ///
    /// # Errors
    /// As [`PolyMesh::from_buffers`], for anything but non-finite positions.
    pub fn from_ply_skipping_non_finite(
        mut mesh: PlyMesh,
    ) -> Result<(PolyMesh, NonFinite), MeshError> {
        corner_uvs_to_vertices(&mut mesh);
        let bad = mesh
            .positions
            .par_iter()
            .filter(|p| !p.iter().all(|c| c.is_finite()))
            .count();
        if bad == 0 {
            return Ok((PolyMesh::from_ply(mesh)?, NonFinite::default()));
        }
        let n = mesh.positions.len();
        // New index of each vertex, or u32::MAX for a dropped one.
        let mut remap = vec![u32::MAX; n];
        let mut kept = Vec::with_capacity(n - bad);
        for (i, p) in mesh.positions.iter().enumerate() {
            if p.iter().all(|c| c.is_finite()) {
                remap[i] = kept.len() as u32;
                kept.push(i as u32);
            }
        }
        let gather = |k: &[u32]| -> Vec<[f32; 3]> {
            k.iter().map(|&i| mesh.positions[i as usize]).collect()
        };
        let positions = gather(&kept);
        let normals = mesh
            .normals
            .as_ref()
            .map(|v| kept.iter().map(|&i| v[i as usize]).collect());
        let colors = mesh
            .colors
            .as_ref()
            .map(|v| kept.iter().map(|&i| v[i as usize]).collect());
        let uvs = mesh
            .uvs
            .as_ref()
            .map(|v| kept.iter().map(|&i| v[i as usize]).collect());
        // Faces: a face survives when all its indices do (an index past the
        // vertex count is left for the checks to report).
        let alive = |i: u32| (i as usize) >= n || remap[i as usize] != u32::MAX;
        let renumber = |i: u32| {
            if (i as usize) < n {
                remap[i as usize]
            } else {
                i
            }
        };
        let mut kept_faces = Vec::new();
        let faces_before;
        let faces = match std::mem::replace(
            &mut mesh.faces,
            Faces::Triangles {
                indices: Vec::new(),
            },
        ) {
            Faces::Triangles { indices } => {
                faces_before = indices.len() / 3;
                let mut out = Vec::with_capacity(indices.len());
                for (f, t) in indices.chunks_exact(3).enumerate() {
                    if t.iter().all(|&i| alive(i)) {
                        out.extend(t.iter().map(|&i| renumber(i)));
                        kept_faces.push(f as u32);
                    }
                }
                Faces::Triangles { indices: out }
            }
            Faces::Polygons { offsets, indices } => {
                faces_before = offsets.len().saturating_sub(1);
                let mut out_offsets = vec![0u32];
                let mut out = Vec::with_capacity(indices.len());
                for (f, w) in offsets.windows(2).enumerate() {
                    let face = &indices[w[0] as usize..w[1] as usize];
                    if face.iter().all(|&i| alive(i)) {
                        out.extend(face.iter().map(|&i| renumber(i)));
                        out_offsets.push(out.len() as u32);
                        kept_faces.push(f as u32);
                    }
                }
                Faces::Polygons {
                    offsets: out_offsets,
                    indices: out,
                }
            }
        };
        let face_colors = mesh.face_colors.take().map(|c| {
            kept_faces
                .iter()
                .filter_map(|&f| c.get(f as usize).copied())
                .collect()
        });
        let mut textures = std::mem::take(&mut mesh.textures);
        if let Some(p) = textures.per_face.take() {
            textures.per_face = Some(
                kept_faces
                    .iter()
                    .map(|&f| {
                        p.get(f as usize)
                            .copied()
                            .unwrap_or(meshlight_ply::Textures::NONE)
                    })
                    .collect(),
            );
        }
        let strips_before = mesh.strip_triangles.len();
        let strip_triangles: Vec<[u32; 3]> = mesh
            .strip_triangles
            .iter()
            .filter(|t| t.iter().all(|&i| alive(i)))
            .map(|t| t.map(renumber))
            .collect();
        let dropped_faces =
            (faces_before - kept_faces.len()) + (strips_before - strip_triangles.len());
        let poly = PolyMesh::from_ply(PlyMesh {
            positions,
            normals,
            colors,
            uvs,
            faces,
            strip_triangles,
            face_colors,
            textures,
        })?;
        Ok((
            poly,
            NonFinite {
                vertices: bad,
                faces: dropped_faces,
                kept: Some(kept),
                kept_faces: Some(kept_faces),
            },
        ))
    }
}

/// What [`PolyMesh::from_ply_skipping_non_finite`] left out.
#[derive(Debug, Clone, Default, PartialEq, Eq)]
pub struct NonFinite {
    /// Vertices with a NaN or infinite coordinate.
    pub vertices: usize,
    /// Faces (and strip triangles) that used one of them.
    pub faces: usize,
    /// For each vertex kept, its index in the file; `None` when all were kept.
    pub kept: Option<Vec<u32>>,
    /// For each face kept, its index in the file's face element; `None` when
    /// all were kept.
    pub kept_faces: Option<Vec<u32>>,
}

/// Per-corner texture coordinates ([`meshlight_ply::Textures::corner_uvs`])
/// made per-vertex: the first corner of each vertex gives it its uv, and
/// every further distinct (vertex, uv) is a copy of the vertex (position,
/// normal and colour with it) that the corner then uses. A list that does
/// not have one entry per face corner, or vertices that have uvs already,
/// leave the mesh as it is (the list dropped).
fn corner_uvs_to_vertices(mesh: &mut PlyMesh) {
    let Some(corner) = mesh.textures.corner_uvs.take() else {
        return;
    };
    let n = mesh.positions.len();
    let indices: &mut Vec<u32> = match &mut mesh.faces {
        Faces::Triangles { indices } | Faces::Polygons { indices, .. } => indices,
    };
    if mesh.uvs.is_some() || corner.len() != indices.len() {
        return;
    }
    let mut uvs: Vec<[f32; 2]> = vec![[0.0; 2]; n];
    let mut first: Vec<bool> = vec![false; n];
    // Copies: (vertex, u bits, v bits) -> its new index.
    let mut copies: std::collections::HashMap<(u32, u32, u32), u32> =
        std::collections::HashMap::new();
    let mut sources: Vec<u32> = Vec::new();
    for (i, uv) in indices.iter_mut().zip(&corner) {
        let v = *i as usize;
        if v >= n {
            continue;
        }
        if !first[v] {
            first[v] = true;
            uvs[v] = *uv;
            continue;
        }
        if uvs[v][0].to_bits() == uv[0].to_bits() && uvs[v][1].to_bits() == uv[1].to_bits() {
            continue;
        }
        let key = (*i, uv[0].to_bits(), uv[1].to_bits());
        let next = (n + sources.len()) as u32;
        let at = *copies.entry(key).or_insert_with(|| {
            sources.push(key.0);
            uvs.push(*uv);
            next
        });
        *i = at;
    }
    if sources.is_empty() {
        mesh.uvs = Some(uvs);
        return;
    }
    let copy = |values: &mut Vec<[f32; 3]>| {
        for &s in &sources {
            values.push(values[s as usize]);
        }
    };
    for &s in &sources {
        mesh.positions.push(mesh.positions[s as usize]);
    }
    if let Some(nrm) = &mut mesh.normals {
        copy(nrm);
    }
    if let Some(c) = &mut mesh.colors {
        for &s in &sources {
            c.push(c[s as usize]);
        }
    }
    mesh.uvs = Some(uvs);
}
