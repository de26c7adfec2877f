//! The local illumination model of the lecture, and cameras.
//!
//! Pure data and pure functions, with no GPU, window or image dependencies: the
//! one reference implementation that the CPU rasterizer calls and the viewer's
//! shaders mirror.
//!
//! ```text
//! I = Σ_lights  I_a ρ_a + max(0, I_s ρ_d (s·m)) + max(0, I_s ρ_sp (r·v)^f)
//! r = -s + 2 (s·m) m                       (Phong)
//! (r·v) -> (h·m),  h = (s + v) / |s + v|   (Blinn-Phong)
//! ```
//!
//! - [`Material`]: ρ_a, ρ_d, ρ_sp (RGB) and the exponent f.
//! - [`Light`]: point, directional or spot, coloured I_s and I_a, optional
//!   distance attenuation, in world or camera space.
//! - [`light_terms`] / [`shade`]: the equation at one surface point.
//! - [`BatchShader`]: the same equation for a [`Batch`] of points, eight at a
//!   time (SIMD), for renderers.
//! - [`Camera`]: perspective or orthographic, eye/target/up or orbit angles,
//!   framed around a bounding sphere.

mod batch;
mod camera;
mod light;
mod material;
mod model;
mod texture;

pub use batch::{BATCH, Batch, BatchShader};
pub use camera::{Camera, Projection, orbit_eye, up_frame};
pub use light::{Attenuation, Light, LightKind, Space};
pub use material::Material;
pub use model::{
    LightTerms, SpecularModel, light_terms, pow_exponent, shade, shade_terms, shade_unit,
    shade_unit_visible, source_vector,
};
pub use texture::{Level, Texture, TextureSet, linear_to_srgb, srgb_to_linear};

pub use glam::{Mat4, Vec3};
