//! The illumination equation at one surface point.

use glam::Vec3;

use crate::light::{Light, LightKind};
use crate::material::Material;

/// Which specular term to use.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq)]
pub enum SpecularModel {
    /// `(r·v)^f`, with the mirror direction `r = -s + 2 (s·m) m`.
    Phong,
    /// `(h·m)^f`, with the normalised halfway vector `h = (s + v) / |s + v|`.
    #[default]
    BlinnPhong,
}

/// One light's contribution at a point: the three terms of the equation.
#[derive(Debug, Clone, Copy, Default, PartialEq)]
pub struct LightTerms {
    /// `I_a ρ_a`.
    pub ambient: Vec3,
    /// `max(0, I_s ρ_d (s·m))`, with `I_s` attenuated and spot-faded.
    pub diffuse: Vec3,
    /// `max(0, I_s ρ_sp (r·v)^f)` (or `(h·m)^f`); zero where `s·m <= 0`.
    pub specular: Vec3,
}

impl LightTerms {
    /// The terms with the light seen by a fraction `visibility` in [0, 1]
    /// (shadows, an extension of the lecture's local model): the diffuse
    /// and specular terms are scaled by it, the ambient term is not.
    #[must_use]
    pub fn seen(self, visibility: f32) -> LightTerms {
        LightTerms {
            ambient: self.ambient,
            diffuse: self.diffuse * visibility,
            specular: self.specular * visibility,
        }
    }

    /// The sum of the three terms (not clamped).
    #[must_use]
    pub fn sum(&self) -> Vec3 {
        self.ambient + self.diffuse + self.specular
    }
}

/// The light's direct part at `p`: the unit source vector `s` (from `p`
/// towards the light) and the effective intensity, `I_s` times the distance
/// attenuation and, for a spot, `cos(beta)^e` (0 outside the cone). `None` when
/// the light sends no direct light to `p`: outside a spot's cone, a light at
/// `p` itself (no defined direction), or a zero direction.
///
/// The light must be in the same space as `p` (see [`Light::to_world`]).
#[must_use]
pub fn source_vector(light: &Light, p: Vec3) -> Option<(Vec3, Vec3)> {
    match light.kind {
        LightKind::Directional { direction } => {
            let s = unit(-direction)?;
            Some((s, light.intensity))
        }
        LightKind::Point { position } => {
            let to = position - p;
            let d = to.length();
            let s = (to / d).try_normalize_finite()?;
            Some((s, light.intensity * light.attenuation.factor(d)))
        }
        LightKind::Spot {
            position,
            direction,
            cutoff_degrees,
            exponent,
        } => {
            let to = position - p;
            let d = to.length();
            let s = (to / d).try_normalize_finite()?;
            let axis = unit(direction)?;
            // beta: between the spot's axis and the vector from the light to p.
            let cos_beta = (-s).dot(axis);
            let cos_cutoff = cutoff_degrees.clamp(0.0, 180.0).to_radians().cos();
            if cos_beta < cos_cutoff {
                return None;
            }
            let fade = pow_exponent(cos_beta.max(0.0), exponent.max(0.0));
            Some((s, light.intensity * light.attenuation.factor(d) * fade))
        }
    }
}

/// `x^f` for `x` in [0, 1] and `f >= 0`: by repeated multiplication when `f` is
/// a whole number up to 1024 (the usual Phong exponents; within a few ulps of
/// `powf` and several times faster), `powf` otherwise.
#[inline]
#[must_use]
pub fn pow_exponent(x: f32, f: f32) -> f32 {
    // `f as i32` round-trips exactly for whole numbers in range (no call to
    // `truncf`, which `fract` makes without SSE4.1).
    if (0.0..=1024.0).contains(&f) && (f as i32) as f32 == f {
        x.powi(f as i32)
    } else {
        x.powf(f)
    }
}

/// A unit vector in the direction of `d` (`None` for zero or non-finite):
/// vectors that are already unit length (lights carried to world space are)
/// skip the square root.
#[inline]
pub(crate) fn unit(d: Vec3) -> Option<Vec3> {
    let l2 = d.length_squared();
    if (l2 - 1.0).abs() <= 1e-6 {
        Some(d)
    } else {
        d.try_normalize()
    }
}

/// Normalises a vector that may hold infinities or NaN (from a division by 0).
trait NormalizeFinite: Sized {
    fn try_normalize_finite(self) -> Option<Self>;
}

impl NormalizeFinite for Vec3 {
    #[inline]
    fn try_normalize_finite(self) -> Option<Vec3> {
        if self.is_finite() {
            self.try_normalize()
        } else {
            None
        }
    }
}

/// One light's ambient, diffuse and specular terms at point `p` with unit
/// normal `m` and unit view vector `v` (from `p` towards the eye):
///
/// - ambient `I_a ρ_a`, always (also outside a spot's cone);
/// - diffuse `max(0, I_s ρ_d (s·m))`, per channel;
/// - specular `max(0, I_s ρ_sp (r·v)^f)` with `r = -s + 2 (s·m) m` (Phong) or
///   `(h·m)^f` with `h = (s + v)/|s + v|` (Blinn-Phong); 0 where `s·m <= 0`
///   (the light is behind the surface) or where `s + v = 0`.
///
/// `I_s` is attenuated by distance and, for a spot, scaled by `cos(beta)^e`.
#[must_use]
pub fn light_terms(
    light: &Light,
    p: Vec3,
    m: Vec3,
    v: Vec3,
    material: &Material,
    model: SpecularModel,
) -> LightTerms {
    let ambient = light.ambient * material.ambient;
    let Some((s, intensity)) = source_vector(light, p) else {
        return LightTerms {
            ambient,
            ..LightTerms::default()
        };
    };
    let sm = s.dot(m);
    let diffuse = (intensity * material.diffuse * sm).max(Vec3::ZERO);
    let specular = if sm > 0.0 {
        let cos = match model {
            SpecularModel::Phong => {
                let r = -s + 2.0 * sm * m;
                r.dot(v)
            }
            SpecularModel::BlinnPhong => (s + v).try_normalize().map_or(0.0, |h| h.dot(m)),
        };
        if cos > 0.0 {
            let f = material.shininess.max(0.0);
            (intensity * material.specular * pow_exponent(cos.min(1.0), f)).max(Vec3::ZERO)
        } else {
            Vec3::ZERO
        }
    } else {
        Vec3::ZERO
    };
    LightTerms {
        ambient,
        diffuse,
        specular,
    }
}

/// The lecture's sum over all lights at one point, clamped to [0, 1] per
/// channel. `m` and `v` are normalised here (a zero vector gives ambient only).
#[must_use]
pub fn shade(
    lights: &[Light],
    p: Vec3,
    m: Vec3,
    v: Vec3,
    material: &Material,
    model: SpecularModel,
) -> Vec3 {
    shade_unit(
        lights,
        p,
        m.normalize_or_zero(),
        v.normalize_or_zero(),
        material,
        model,
    )
}

/// [`shade`] for callers whose `m` and `v` are already unit vectors (or zero):
/// the same sum and clamp, without normalising again.
#[must_use]
pub fn shade_unit(
    lights: &[Light],
    p: Vec3,
    m: Vec3,
    v: Vec3,
    material: &Material,
    model: SpecularModel,
) -> Vec3 {
    shade_unit_visible(lights, &[], p, m, v, material, model)
}

/// [`shade_unit`] with shadows: light `k` is seen from `p` by the fraction
/// `visible[k]` in [0, 1], which scales its diffuse and specular terms
/// ([`LightTerms::seen`]); lights past the end of `visible` are fully seen.
/// The lecture's equation with each light's direct part multiplied by its
/// visibility:
///
/// ```text
/// I = Σ_k  I_a ρ_a + v_k (max(0, I_s ρ_d (s·m)) + max(0, I_s ρ_sp (r·v)^f))
/// ```
#[must_use]
pub fn shade_unit_visible(
    lights: &[Light],
    visible: &[f32],
    p: Vec3,
    m: Vec3,
    v: Vec3,
    material: &Material,
    model: SpecularModel,
) -> Vec3 {
    let mut sum = Vec3::ZERO;
    for (k, light) in lights.iter().enumerate() {
        let terms = light_terms(light, p, m, v, material, model);
        let terms = match visible.get(k) {
            Some(&seen) => terms.seen(seen),
            None => terms,
        };
        sum += terms.sum();
    }
    sum.clamp(Vec3::ZERO, Vec3::ONE)
}

/// Every light's terms at one point (for inspecting the equation), with `m`
/// and `v` normalised as in [`shade`].
#[must_use]
pub fn shade_terms(
    lights: &[Light],
    p: Vec3,
    m: Vec3,
    v: Vec3,
    material: &Material,
    model: SpecularModel,
) -> Vec<LightTerms> {
    let (m, v) = (m.normalize_or_zero(), v.normalize_or_zero());
    lights
        .iter()
        .map(|l| light_terms(l, p, m, v, material, model))
        .collect()
}
