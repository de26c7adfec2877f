//! # meshlight-mesh
//!
//! Polygon and triangle meshes, as the lecture defines them: a vertex list plus
//! a face list.
//!
//! ```text
//! PolyMesh (CSR faces) ─ tessellate ─► TriMesh (indexed triangles) + TessellationReport
//!                                        ├─ vertex_normals(weighting)        smooth, shared vertices
//!                                        ├─ crease_normals(weighting, angle) split along sharp edges
//!                                        └─ flat_normals                     one per triangle (its polygon's)
//! Aabb / Sphere ─ unit_transform ─► fit any mesh into the unit view volume
//! ```
//!
//! ```
//! use glam::Vec3;
//! use meshlight_mesh::{PolyMesh, VertexAttributes, tessellate, vertex_normals, NormalWeighting};
//! // The lecture's exercise: A=(0,0,1), B=(1,0,1), C=(1,1,0) has normal (0,1,1).
//! let (a, b, c) = (Vec3::new(0.0, 0.0, 1.0), Vec3::new(1.0, 0.0, 1.0), Vec3::new(1.0, 1.0, 0.0));
//! assert_eq!(meshlight_mesh::triangle_normal(a, b, c), Vec3::new(0.0, 1.0, 1.0));
//! let quad = PolyMesh::from_buffers(
//!     vec![Vec3::ZERO, Vec3::X, Vec3::new(1.0, 1.0, 0.0), Vec3::Y],
//!     vec![0, 4],
//!     vec![0, 1, 2, 3],
//!     VertexAttributes::default(),
//! )?;
//! let (tri, report) = tessellate(quad);
//! assert_eq!(tri.triangle_count(), 2);
//! assert_eq!(report.dropped_faces(), 0);
//! let n = vertex_normals(&tri, NormalWeighting::Area);
//! assert!(n.normals.iter().all(|v| (*v - Vec3::Z).length() < 1e-6));
//! # Ok::<(), meshlight_mesh::MeshError>(())
//! ```

mod bounds;
mod crease;
mod error;
mod normals;
mod poly;
mod tessellate;
mod tri;

pub use bounds::{Aabb, Sphere};
pub use crease::{CreasedMesh, crease_normals};
pub use error::MeshError;
pub use normals::{
    FALLBACK_NORMAL, NormalWeighting, VertexNormals, flat_normals, newell, polygon_normals,
    triangle_normal, triangle_normals, vertex_normals,
};
pub use poly::{PolyMesh, VertexAttributes};
pub use tessellate::{TessellationReport, tessellate};
pub use tri::TriMesh;
