//! The equation for many surface points at once.
//!
//! A renderer that shades a row of pixels fills a [`Batch`] (points, normals
//! and optional colours, one array per axis) and calls
//! [`BatchShader::shade`], which runs [`shade_unit`](crate::shade_unit)'s
//! arithmetic on eight points per instruction (SIMD lanes through the `wide`
//! crate). The operations are the scalar ones in the same order, so every
//! lane gives the value `shade_unit` gives for its point (the tests check this
//! bit for bit). What does not depend on the point (a directional light's
//! source vector, `I_a ρ_a`, `I_s ρ_d`, `I_s ρ_sp`, the cone's cosine, the
//! exponent's bits) is worked out once, in [`BatchShader::new`].

use glam::Vec3;
use wide::f32x8;

use crate::camera::{Camera, Projection};
use crate::light::{Attenuation, Light, LightKind};
use crate::material::Material;
use crate::model::{SpecularModel, unit};

/// Points per [`Batch`].
pub const BATCH: usize = 64;
const LANES: usize = 8;

/// Up to [`BATCH`] surface points to shade, one array per axis (structure of
/// arrays), and the result.
#[derive(Debug, Clone)]
pub struct Batch {
    /// How many points are filled in (the first `len` of each array).
    pub len: usize,
    /// The points, in the lights' space (world space).
    pub point: [[f32; BATCH]; 3],
    /// The surface normals, of any length: they are normalised here, and a
    /// zero normal gives ambient light only, as in [`shade`](crate::shade).
    pub normal: [[f32; BATCH]; 3],
    /// Vertex colours (linear RGB), which replace ρ_a and ρ_d when the shader
    /// was made to use them.
    pub color: [[f32; BATCH]; 3],
    /// The result: linear RGB clamped to [0, 1], per channel.
    pub out: [[f32; BATCH]; 3],
    /// Each light's visibility at each point, in [0, 1] (shadows): light
    /// `k`'s diffuse and specular terms are scaled by `visible[k][i]`. A
    /// light past the end of this list is fully visible everywhere (empty:
    /// no shadows).
    pub visible: Vec<[f32; BATCH]>,
}

impl Default for Batch {
    fn default() -> Batch {
        Batch {
            len: 0,
            point: [[0.0; BATCH]; 3],
            normal: [[0.0; BATCH]; 3],
            color: [[0.0; BATCH]; 3],
            out: [[0.0; BATCH]; 3],
            visible: Vec::new(),
        }
    }
}

impl Batch {
    /// Appends a point; returns false (and adds nothing) when the batch is full.
    #[inline]
    pub fn push(&mut self, point: Vec3, normal: Vec3, color: Vec3) -> bool {
        let i = self.len;
        if i >= BATCH {
            return false;
        }
        for (axis, (p, (n, c))) in point
            .to_array()
            .into_iter()
            .zip(normal.to_array().into_iter().zip(color.to_array()))
            .enumerate()
        {
            self.point[axis][i] = p;
            self.normal[axis][i] = n;
            self.color[axis][i] = c;
        }
        self.len = i + 1;
        true
    }

    /// The result for point `i`.
    #[inline]
    #[must_use]
    pub fn result(&self, i: usize) -> Vec3 {
        Vec3::new(self.out[0][i], self.out[1][i], self.out[2][i])
    }
}

/// Eight vectors, one per lane.
#[derive(Clone, Copy)]
struct V3 {
    x: f32x8,
    y: f32x8,
    z: f32x8,
}

impl V3 {
    fn splat(v: Vec3) -> V3 {
        V3 {
            x: f32x8::splat(v.x),
            y: f32x8::splat(v.y),
            z: f32x8::splat(v.z),
        }
    }

    fn load(a: &[[f32; BATCH]; 3], at: usize) -> V3 {
        let lane = |k: usize| {
            let mut l = [0.0; LANES];
            l.copy_from_slice(&a[k][at..at + LANES]);
            f32x8::from(l)
        };
        V3 {
            x: lane(0),
            y: lane(1),
            z: lane(2),
        }
    }

    fn store(self, a: &mut [[f32; BATCH]; 3], at: usize) {
        a[0][at..at + LANES].copy_from_slice(&self.x.to_array());
        a[1][at..at + LANES].copy_from_slice(&self.y.to_array());
        a[2][at..at + LANES].copy_from_slice(&self.z.to_array());
    }

    // Each operation is glam's, lane by lane, in glam's order.
    fn dot(self, o: V3) -> f32x8 {
        (self.x * o.x) + (self.y * o.y) + (self.z * o.z)
    }

    fn add(self, o: V3) -> V3 {
        V3 {
            x: self.x + o.x,
            y: self.y + o.y,
            z: self.z + o.z,
        }
    }

    fn sub(self, o: V3) -> V3 {
        V3 {
            x: self.x - o.x,
            y: self.y - o.y,
            z: self.z - o.z,
        }
    }

    fn mul(self, o: V3) -> V3 {
        V3 {
            x: self.x * o.x,
            y: self.y * o.y,
            z: self.z * o.z,
        }
    }

    fn scale(self, s: f32x8) -> V3 {
        V3 {
            x: self.x * s,
            y: self.y * s,
            z: self.z * s,
        }
    }

    fn div(self, s: f32x8) -> V3 {
        V3 {
            x: self.x / s,
            y: self.y / s,
            z: self.z / s,
        }
    }

    fn neg(self) -> V3 {
        V3 {
            x: -self.x,
            y: -self.y,
            z: -self.z,
        }
    }

    /// `glam::Vec3::max` (`if a > b { a } else { b }` per channel).
    fn max(self, o: V3) -> V3 {
        V3 {
            x: self.x.fast_max(o.x),
            y: self.y.fast_max(o.y),
            z: self.z.fast_max(o.z),
        }
    }

    /// `glam::Vec3::min` (`if a < b { a } else { b }` per channel).
    fn min(self, o: V3) -> V3 {
        V3 {
            x: self.x.fast_min(o.x),
            y: self.y.fast_min(o.y),
            z: self.z.fast_min(o.z),
        }
    }

    fn select(mask: f32x8, t: V3, f: V3) -> V3 {
        V3 {
            x: mask.select(t.x, f.x),
            y: mask.select(t.y, f.y),
            z: mask.select(t.z, f.z),
        }
    }

    fn is_finite(self) -> f32x8 {
        self.x.is_finite() & self.y.is_finite() & self.z.is_finite()
    }

    /// `glam::Vec3::try_normalize`: the unit vector and where it exists.
    fn try_normalize(self) -> (V3, f32x8) {
        let rcp = f32x8::ONE / self.dot(self).sqrt();
        let ok = rcp.is_finite() & rcp.simd_gt(f32x8::ZERO);
        (self.scale(rcp), ok)
    }
}

/// Where the view vector comes from.
#[derive(Debug, Clone, Copy)]
enum View {
    /// Perspective: towards the eye, or `fallback` at the eye itself.
    Eye { eye: Vec3, fallback: Vec3 },
    /// Orthographic: the same everywhere.
    Fixed(Vec3),
}

/// A light's parts that do not depend on the point.
#[derive(Debug, Clone, Copy)]
struct Prepared {
    kind: Kind,
    intensity: Vec3,
    attenuation: Attenuation,
    /// `I_a`.
    light_ambient: Vec3,
    /// `I_a ρ_a` (without vertex colours).
    ambient: Vec3,
    /// `I_s ρ_d` and `I_s ρ_sp` for lights whose `I_s` does not vary
    /// (directional ones).
    diffuse: Vec3,
    specular: Vec3,
}

#[derive(Debug, Clone, Copy)]
enum Kind {
    /// The unit source vector, or `None` for a zero direction (ambient only).
    Directional(Option<Vec3>),
    Point(Vec3),
    /// Position, unit axis (`None`: ambient only), cosine of the cutoff, and
    /// the fade exponent.
    Spot(Vec3, Option<Vec3>, f32, Power),
}

/// `x^f` as [`pow_exponent`](crate::pow_exponent) computes it.
#[derive(Debug, Clone, Copy)]
enum Power {
    /// By repeated squaring, as `powi` does.
    Whole(u32),
    /// By `powf`, lane by lane.
    Real(f32),
}

impl Power {
    fn new(f: f32) -> Power {
        if (0.0..=1024.0).contains(&f) && (f as i32) as f32 == f {
            Power::Whole(f as u32)
        } else {
            Power::Real(f)
        }
    }

    /// `powi`'s binary method: multiply in the squares of the set bits, from
    /// the lowest (the multiplications of `powi` in their order).
    fn apply(self, x: f32x8) -> f32x8 {
        match self {
            Power::Whole(mut n) => {
                let mut r = f32x8::ONE;
                let mut a = x;
                loop {
                    if n & 1 == 1 {
                        r *= a;
                    }
                    n /= 2;
                    if n == 0 {
                        break r;
                    }
                    a = a * a;
                }
            }
            Power::Real(f) => f32x8::from(x.to_array().map(|v| v.powf(f))),
        }
    }
}

/// The lights, material, specular model and view of one image, prepared for
/// shading [`Batch`]es.
#[derive(Debug, Clone)]
pub struct BatchShader {
    lights: Vec<Prepared>,
    material: Material,
    model: SpecularModel,
    shininess: Power,
    view: View,
    colors: bool,
    /// With `colors`: whether the colour replaces ρ_a too (else only ρ_d).
    ambient_from_color: bool,
}

impl BatchShader {
    /// Prepares the lights (in the same space as the points) for the material,
    /// the specular model and the camera's view vectors. With `colors`, each
    /// point's [`Batch::color`] replaces ρ_a and ρ_d (as
    /// [`Material::with_color`] does).
    #[must_use]
    pub fn new(
        lights: &[Light],
        material: &Material,
        model: SpecularModel,
        camera: &Camera,
        colors: bool,
    ) -> BatchShader {
        let back = camera.backward();
        let view = match camera.projection {
            Projection::Perspective { .. } => View::Eye {
                eye: camera.eye,
                fallback: back,
            },
            Projection::Orthographic { .. } => View::Fixed(back),
        };
        let lights = lights
            .iter()
            .map(|l| {
                let kind = match l.kind {
                    LightKind::Directional { direction } => Kind::Directional(unit(-direction)),
                    LightKind::Point { position } => Kind::Point(position),
                    LightKind::Spot {
                        position,
                        direction,
                        cutoff_degrees,
                        exponent,
                    } => Kind::Spot(
                        position,
                        unit(direction),
                        cutoff_degrees.clamp(0.0, 180.0).to_radians().cos(),
                        Power::new(exponent.max(0.0)),
                    ),
                };
                Prepared {
                    kind,
                    intensity: l.intensity,
                    attenuation: l.attenuation,
                    light_ambient: l.ambient,
                    ambient: l.ambient * material.ambient,
                    diffuse: l.intensity * material.diffuse,
                    specular: l.intensity * material.specular,
                }
            })
            .collect();
        BatchShader {
            lights,
            material: *material,
            model,
            shininess: Power::new(material.shininess.max(0.0)),
            view,
            colors,
            ambient_from_color: true,
        }
    }

    /// The shader with each point's colour in place of ρ_d only: ρ_a stays
    /// the material's (a texture that the scene keeps from the ambient term).
    #[must_use]
    pub fn keeping_ambient(mut self) -> BatchShader {
        self.ambient_from_color = false;
        self
    }

    /// Shades the first `batch.len` points into `batch.out`: for each, the
    /// value of [`shade`](crate::shade) with the point's normal and the
    /// camera's view vector (see [`Camera::view_vector_with`]).
    pub fn shade(&self, batch: &mut Batch) {
        let len = batch.len.min(BATCH);
        for at in (0..len).step_by(LANES) {
            let p = V3::load(&batch.point, at);
            let (m, ok) = V3::load(&batch.normal, at).try_normalize();
            let m = V3::select(ok, m, V3::splat(Vec3::ZERO));
            let v = match self.view {
                View::Eye { eye, fallback } => {
                    let (v, ok) = V3::splat(eye).sub(p).try_normalize();
                    V3::select(ok, v, V3::splat(fallback))
                }
                View::Fixed(v) => V3::splat(v),
            };
            let color = self.colors.then(|| V3::load(&batch.color, at));
            let out = self.sum(p, m, v, color, &batch.visible, at);
            out.store(&mut batch.out, at);
        }
    }

    /// `shade_unit_visible` over all lights for eight points (lanes `at..`
    /// of `visible`).
    fn sum(
        &self,
        p: V3,
        m: V3,
        v: V3,
        color: Option<V3>,
        visible: &[[f32; BATCH]],
        at: usize,
    ) -> V3 {
        let zero = V3::splat(Vec3::ZERO);
        let mut sum = zero;
        for (k, l) in self.lights.iter().enumerate() {
            let seen = visible.get(k).map(|vis| {
                f32x8::from(<[f32; LANES]>::try_from(&vis[at..at + LANES]).unwrap_or([1.0; LANES]))
            });
            // The source vector, the effective intensity, and where the light
            // reaches (`None`: nowhere).
            let direct = match l.kind {
                Kind::Directional(Some(s)) => Some((V3::splat(s), V3::splat(l.intensity), None)),
                Kind::Directional(None) => None,
                Kind::Point(position) => {
                    let to = V3::splat(position).sub(p);
                    let d = to.dot(to).sqrt();
                    let (s, ok) = finite_normalize(to.div(d));
                    let i = V3::splat(l.intensity).scale(attenuation(&l.attenuation, d));
                    Some((s, i, Some(ok)))
                }
                Kind::Spot(position, Some(axis), cos_cutoff, fade) => {
                    let to = V3::splat(position).sub(p);
                    let d = to.dot(to).sqrt();
                    let (s, ok) = finite_normalize(to.div(d));
                    let cos_beta = s.neg().dot(V3::splat(axis));
                    // NaN (no source vector) fails the test too.
                    let inside = cos_beta.simd_ge(f32x8::splat(cos_cutoff));
                    let fade = fade.apply(cos_beta.max(f32x8::ZERO));
                    let i = V3::splat(l.intensity)
                        .scale(attenuation(&l.attenuation, d))
                        .scale(fade);
                    Some((s, i, Some(ok & inside)))
                }
                Kind::Spot(_, None, _, _) => None,
            };
            let ambient = match color {
                Some(c) if self.ambient_from_color => V3::splat(l.light_ambient).mul(c),
                _ => V3::splat(l.ambient),
            };
            let Some((s, intensity, reach)) = direct else {
                sum = sum.add(ambient);
                continue;
            };
            let sm = s.dot(m);
            let sm3 = V3 {
                x: sm,
                y: sm,
                z: sm,
            };
            let (kd, ks) = match (color, reach) {
                (None, None) => (V3::splat(l.diffuse), V3::splat(l.specular)),
                (Some(c), _) => (
                    intensity.mul(c),
                    intensity.mul(V3::splat(self.material.specular)),
                ),
                (None, Some(_)) => (
                    intensity.mul(V3::splat(self.material.diffuse)),
                    intensity.mul(V3::splat(self.material.specular)),
                ),
            };
            let mut diffuse = kd.mul(sm3).max(zero);
            let cos = match self.model {
                SpecularModel::Phong => {
                    let two_sm = f32x8::splat(2.0) * sm;
                    let r = s.neg().add(m.scale(two_sm));
                    r.dot(v)
                }
                SpecularModel::BlinnPhong => {
                    let (h, ok) = s.add(v).try_normalize();
                    ok.select(h.dot(m), f32x8::ZERO)
                }
            };
            let lit = sm.simd_gt(f32x8::ZERO) & cos.simd_gt(f32x8::ZERO);
            let power = self.shininess.apply(cos.min(f32x8::ONE));
            let mut specular = V3::select(lit, ks.scale(power).max(zero), zero);
            if let Some(seen) = seen {
                diffuse = diffuse.scale(seen);
                specular = specular.scale(seen);
            }
            let terms = ambient.add(diffuse).add(specular);
            sum = match reach {
                None => sum.add(terms),
                Some(reach) => sum.add(V3::select(reach, terms, ambient)),
            };
        }
        sum.max(zero).min(V3::splat(Vec3::ONE))
    }
}

/// `Attenuation::factor`, per lane.
fn attenuation(a: &Attenuation, d: f32x8) -> f32x8 {
    let den =
        f32x8::splat(a.constant) + f32x8::splat(a.linear) * d + f32x8::splat(a.quadratic) * d * d;
    let ok = den.simd_gt(f32x8::ZERO) & den.is_finite();
    ok.select(f32x8::ONE / den, f32x8::ZERO)
}

/// `try_normalize_finite` of the model: `None` for infinities and NaN too.
fn finite_normalize(v: V3) -> (V3, f32x8) {
    let (u, ok) = v.try_normalize();
    (u, ok & v.is_finite())
}
