//! Triangle meshes: indexed triangles ready for the GPU.

use glam::Vec3;

use crate::poly::VertexAttributes;

/// An indexed triangle mesh with a map back to the polygons it was cut from.
#[derive(Debug, Clone, PartialEq)]
pub struct TriMesh {
    /// Vertex positions.
    pub positions: Vec<Vec3>,
    /// Three vertex indices per triangle, counter-clockwise seen from the front.
    pub indices: Vec<u32>,
    /// The source polygon of each triangle; `None` when triangle `i` is face `i`.
    pub source_face: Option<Vec<u32>>,
    /// Per-vertex attributes carried over from the polygon mesh.
    pub attributes: VertexAttributes,
}

impl TriMesh {
    /// Number of triangles.
    #[must_use]
    pub fn triangle_count(&self) -> usize {
        self.indices.len() / 3
    }

    /// The triangles as `[a, b, c]` index triples.
    #[must_use]
    pub fn triangles(&self) -> &[[u32; 3]] {
        bytemuck::cast_slice(&self.indices)
    }

    /// The triangles as a [`FaceList`](crate::FaceList), for the normal functions.
    #[must_use]
    pub fn faces(&self) -> crate::FaceList<'_> {
        crate::FaceList::triangles(&self.indices)
    }

    /// The polygon that triangle `t` came from.
    #[must_use]
    pub fn source_of(&self, t: usize) -> usize {
        self.source_face.as_ref().map_or(t, |s| s[t] as usize)
    }
}
