//! Surface materials.

use glam::Vec3;

/// The reflection coefficients of a surface, per colour channel.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Material {
    /// ρ_a: how much ambient light is reflected.
    pub ambient: Vec3,
    /// ρ_d: Lambert (diffuse) reflection.
    pub diffuse: Vec3,
    /// ρ_sp: specular reflection.
    pub specular: Vec3,
    /// f: the Phong exponent (larger is shinier, typically 1 to 128).
    pub shininess: f32,
}

impl Default for Material {
    /// A light grey plastic: ρ_a 0.2, ρ_d 0.8, ρ_sp 0.5, f 32.
    fn default() -> Material {
        Material {
            ambient: Vec3::splat(0.2),
            diffuse: Vec3::splat(0.8),
            specular: Vec3::splat(0.5),
            shininess: 32.0,
        }
    }
}

impl Material {
    /// The material with a vertex colour in place of ρ_a and ρ_d, as OpenGL's
    /// colour material does: the colour is both the ambient and the diffuse
    /// coefficient; ρ_sp and f stay.
    #[must_use]
    pub fn with_color(&self, color: Vec3) -> Material {
        Material {
            ambient: color,
            diffuse: color,
            ..*self
        }
    }
}
