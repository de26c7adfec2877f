//! The lighting inspector: the lecture's vectors and every light's terms at
//! one surface point, computed by the shading crate.

use glam::Vec3;
use meshlight_shading::{
    Camera, Light, LightTerms, Material, SpecularModel, light_terms, source_vector,
};

/// One light at the inspected point.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct LightAtPoint {
    /// The unit source vector, from the point towards the light (`None`:
    /// outside a spot's cone, or no defined direction).
    pub s: Option<Vec3>,
    /// `I_s` after attenuation and the spot's `cos(beta)^e`.
    pub intensity: Vec3,
    /// `s·m`.
    pub s_dot_m: f32,
    /// The mirror direction `r = -s + 2 (s·m) m`.
    pub r: Vec3,
    /// The unit halfway vector `h = (s + v)/|s + v|`.
    pub h: Vec3,
    /// `r·v` (Phong) or `h·m` (Blinn-Phong): the specular cosine.
    pub specular_cos: f32,
    /// The three terms, as the renderers add them (the diffuse and
    /// specular ones scaled by `visible`).
    pub terms: LightTerms,
    /// The light's visibility `v` in [0, 1] at the point, from its shadow
    /// map (`None`: it casts no shadows, so `v` is 1).
    pub visible: Option<f32>,
}

/// The equation at one point.
#[derive(Debug, Clone, PartialEq)]
pub struct Inspection {
    /// The shading point (world).
    pub point: Vec3,
    /// The unit normal used (flipped for a back face under two-sided lighting).
    pub m: Vec3,
    /// The unit view vector, from the point towards the eye.
    pub v: Vec3,
    /// Whether the point is on a back face.
    pub back_face: bool,
    /// The material at the point (vertex colours applied).
    pub material: Material,
    /// Each light's part.
    pub lights: Vec<LightAtPoint>,
    /// The sum over lights, before clamping.
    pub sum: Vec3,
    /// The sum clamped to [0, 1] per channel: the pixel's linear value.
    pub clamped: Vec3,
    /// The shadow maps for these settings are still being built: the
    /// lights' terms are not yet scaled by their visibility.
    pub shadows_pending: bool,
}

/// Evaluates the equation at `point` with the surface normal `normal` and
/// the geometric (triangle) normal `face` (both world space, any length;
/// `face` decides which side is seen). `lights` are in world space.
#[must_use]
#[allow(clippy::too_many_arguments)]
pub fn inspect(
    point: Vec3,
    normal: Vec3,
    face: Vec3,
    camera: &Camera,
    lights: &[Light],
    material: &Material,
    model: SpecularModel,
    two_sided: bool,
) -> Inspection {
    let v = camera.view_vector(point).normalize_or_zero();
    let back_face = face.dot(v) < 0.0;
    let mut m = normal.normalize_or_zero();
    // As the renderers do: a back face's normal is turned round only when
    // it faces away from the eye (its winding may be wrong where its
    // normal is right).
    if back_face && two_sided && m.dot(v) < 0.0 {
        m = -m;
    }
    let per: Vec<LightAtPoint> = lights
        .iter()
        .map(|l| {
            let terms = light_terms(l, point, m, v, material, model);
            let (s, intensity) =
                source_vector(l, point).map_or((None, Vec3::ZERO), |(s, i)| (Some(s), i));
            let sv = s.unwrap_or(Vec3::ZERO);
            let s_dot_m = sv.dot(m);
            let r = -sv + 2.0 * s_dot_m * m;
            let h = (sv + v).normalize_or_zero();
            let specular_cos = match model {
                SpecularModel::Phong => r.dot(v),
                SpecularModel::BlinnPhong => h.dot(m),
            };
            LightAtPoint {
                s,
                intensity,
                s_dot_m,
                r,
                h,
                specular_cos,
                terms,
                visible: None,
            }
        })
        .collect();
    let sum = per.iter().map(|l| l.terms.sum()).sum::<Vec3>();
    Inspection {
        point,
        m,
        v,
        back_face,
        material: *material,
        lights: per,
        sum,
        clamped: sum.clamp(Vec3::ZERO, Vec3::ONE),
        shadows_pending: false,
    }
}

impl Inspection {
    /// Applies each light's visibility (`None`: no shadow map, `v` = 1):
    /// its diffuse and specular terms are scaled by it, the ambient one is
    /// not, and the sums follow (the shadow extension of the equation).
    pub fn with_visibility(&mut self, visible: &[Option<f32>]) {
        for (l, &v) in self.lights.iter_mut().zip(visible) {
            if let Some(v) = v {
                l.terms = l.terms.seen(v);
                l.visible = Some(v);
            }
        }
        self.sum = self.lights.iter().map(|l| l.terms.sum()).sum::<Vec3>();
        self.clamped = self.sum.clamp(Vec3::ZERO, Vec3::ONE);
    }
}
