//! Building a [`PolyMesh`] from what `meshlight-ply` reads, moving its buffers.

use glam::{Vec2, Vec3};
use meshlight_ply::{Faces, PlyMesh};

use crate::error::MeshError;
use crate::poly::{PolyMesh, VertexAttributes};

impl PolyMesh {
    /// Builds a polygon mesh from a PLY mesh view. Positions, normals and uvs are
    /// moved, not copied (`[f32; 3]` and `Vec3` share a layout); triangle strips
    /// are appended as triangles after the faces.
    ///
    /// # Errors
    /// As [`PolyMesh::from_buffers`].
    pub fn from_ply(mesh: PlyMesh) -> Result<PolyMesh, MeshError> {
        let PlyMesh {
            positions,
            normals,
            colors,
            uvs,
            faces,
            strip_triangles,
            face_colors,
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
        Ok(poly)
    }
}
