//! # meshlight-ply
//!
//! A PLY reader and writer built for speed and for hostile input.
//!
//! The data flow is `&[u8]` → [`Header`] → [`PlyData`] (one typed column per
//! property, lists in CSR form) → [`PlyMesh`] (positions, normals, colours,
//! texture coordinates and faces, under the usual property names).
//!
//! - Every element and property is kept, so [`write()`] can round-trip a file.
//! - Binary bodies decode in either byte order on any host; ascii bodies are
//!   parsed in parallel when they are big.
//! - Cosmetic deviations (trailing whitespace, CR line endings, comments before
//!   `format`, ...) are accepted with a [`Warning`]; [`ReadOptions::strict`]
//!   turns them into errors. Everything else is an [`Error`] with its location.
//! - No header count makes the reader allocate more than the file can hold.
//!
//! ```
//! use meshlight_ply::{read_mesh, ReadOptions, Faces};
//! let file = b"ply
//! format ascii 1.0
//! element vertex 3
//! property float x
//! property float y
//! property float z
//! element face 1
//! property list uchar int vertex_indices
//! end_header
//! 0 0 0
//! 1 0 0
//! 0 1 0
//! 3 0 1 2
//! ";
//! let (_header, mesh, warnings) = read_mesh(file, &ReadOptions::new())?;
//! assert!(warnings.is_empty());
//! assert_eq!(mesh.positions[1], [1.0, 0.0, 0.0]);
//! assert_eq!(mesh.faces, Faces::Triangles { indices: vec![0, 1, 2] });
//! assert_eq!(mesh.faces.triangles(), Some(&[[0, 1, 2]][..]));
//! # Ok::<(), meshlight_ply::Error>(())
//! ```

mod ascii;
mod binary;
mod builder;
mod data;
mod error;
mod header;
mod locate;
mod mesh;
pub mod output;
mod read;
mod steps;
mod types;
mod write;

pub use data::{
    Column, ColumnVec, ElementData, ListColumn, ListLengths, PlyData, PropertyData, Scalar,
};
pub use error::{Error, ErrorDetail, ErrorKind, Location, Warning, WarningKind};
pub use header::{ElementDef, Header, NotePlace, PropertyDef, PropertyType, Spelling};
pub use mesh::{
    Faces, MeshRest, PlyMesh, TextureImage, Textures, missing_axes, read_mesh, read_mesh_with_rest,
};
pub use read::{FileBytes, Parallel, ReadOptions, read, read_file, read_header};
pub use steps::SteppedRead;
pub use types::{Format, ScalarType};
pub use write::{write, write_file};
