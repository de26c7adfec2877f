//! Scene to image, for every front end: the `meshlight` command line, the
//! viewer and the Python package all call this crate, and none of them
//! repeats it.
//!
//! ```text
//! PolyMesh + Scene ── prepare ──► Prepared (normals, crease, tessellation, bounding sphere)
//! Prepared + Scene ── frame_settings / settings_for ──► Camera + RenderSettings
//! Prepared + Scene ── render_frame ──► Image ── encode_png / write_png ──► PNG
//! ```
//!
//! It also holds the mesh pipeline of `convert` ([`convert`]: tessellation
//! and normals written back as PLY, keeping every other element and
//! property) and the analysis behind `info`'s surface report ([`analyse`]).
//!
//! Errors are typed ([`PipelineError`]); nothing here prints.
//!
//! ```
//! use meshlight_pipeline::{prepare, read_poly, render_frame, Timings};
//! use meshlight_scene::Scene;
//!
//! let cube = b"ply\nformat ascii 1.0\nelement vertex 4\nproperty float x\nproperty float y\n\
//! property float z\nelement face 1\nproperty list uchar int vertex_indices\nend_header\n\
//! 0 0 0\n1 0 0\n1 1 0\n0 1 0\n4 0 1 2 3\n";
//! let (poly, warnings, _non_finite) = read_poly(cube, &meshlight_ply::ReadOptions::new())?;
//! assert!(warnings.is_empty());
//! let mut scene = Scene::default();
//! scene.render.width = 64;
//! scene.render.height = 48;
//! let prepared = prepare(poly, &scene, &mut Timings::new())?;
//! let (image, _stats) = render_frame(&prepared, &scene, scene.camera.azimuth)?;
//! assert_eq!((image.width, image.height), (64, 48));
//! let png = meshlight_pipeline::encode_png(&image)?;
//! assert_eq!(&png[1..4], b"PNG");
//! # Ok::<(), meshlight_pipeline::PipelineError>(())
//! ```

mod convert;
mod error;
mod frame;
pub mod info;
mod memory;
mod output;
mod prepare;
pub mod splats;
mod timings;

pub use convert::{
    Analysis, MeshArgs, MeshReport, NormalsAgreement, NormalsChoice, analyse, convert,
};
pub use error::{PipelineError, WriteError, panic_message};
pub use frame::{
    camera, check_memory, density_point_size, edl_of, effective, frame_path, frame_settings,
    point_size, raster_mesh, raster_points, render_frame, render_with, settings_for, world_frame,
};
pub use memory::{available_bytes, check_fits, render_bytes};
pub use output::{
    ImageFormat, JPEG_QUALITY, encode_image, encode_png, write_encoded, write_image, write_png,
};
pub use prepare::{
    PrepareReport, Prepared, Primitive, Reuse, add_ground, check_positions, estimate_options,
    estimates, orient, orient_stepped, orientation_note, origin_note, prepare, prepare_stepped,
    prepare_with, primitive, read_any_poly, read_poly, remove_ground, skip_origin_points,
    splits_creases, weighting,
};
pub use timings::Timings;
