//! # meshlight-mesh
//!
//! Polygon and triangle meshes, as the lecture defines them: a vertex list plus
//! a face list.
//!
//! ```text
//! PolyMesh (CSR faces) ─ tessellate ─► TriMesh (indexed triangles) + TessellationReport
//!
//! Normals work on any FaceList (a PolyMesh's polygons or a TriMesh's triangles):
//!   face_normals / flat_normals        cross product for triangles, Newell for polygons
//!   vertex_normals(weighting)          smooth, shared vertices
//!   crease_normals(weighting, angle)   vertices split along sharp edges
//!   CreaseSetup::new(weighting)        the same for many angles (a slider):
//!     .normals(angle)                  the angle-independent part done once
//! PolyMesh::split / split_copy ─ apply a crease split (new vertices copy their source)
//! closure ─ closed, every piece facing outwards (back faces never visible)
//! plan_orientation / PolyMesh::orient ─ consistent winding per piece, pieces facing out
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
//! let n = vertex_normals(&tri.positions, tri.faces(), NormalWeighting::Area);
//! assert!(n.normals.iter().all(|v| (*v - Vec3::Z).length() < 1e-6));
//! # Ok::<(), meshlight_mesh::MeshError>(())
//! ```

mod bounds;
mod closed;
mod crease;
mod error;
mod estimate;
mod faces;
#[cfg(feature = "ply")]
mod from_ply;
mod normals;
mod orient;
mod poly;
pub mod steps;
mod tessellate;
mod tri;

pub use bounds::{Aabb, Sphere, origin_samples, used_vertices};
pub use closed::{Closure, closure};
pub use crease::{CreaseSetup, Creased, crease_normals, crease_normals_stepped};
pub use error::MeshError;
pub use estimate::{EstimateOptions, Estimated, estimate_normals, estimate_normals_stepped};
pub use faces::FaceList;
#[cfg(feature = "ply")]
pub use from_ply::NonFinite;
pub use normals::{
    FALLBACK_NORMAL, NormalWeighting, VertexNormals, face_normal, face_normals, flat_normals,
    newell, triangle_normal, vertex_normals,
};
pub use orient::{OrientPlan, Orientation, plan_orientation, plan_orientation_stepped};
pub use poly::{PolyMesh, VertexAttributes};
pub use tessellate::{TessellationReport, tessellate};
pub use tri::TriMesh;
