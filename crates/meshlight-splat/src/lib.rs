//! # meshlight-splat
//!
//! 3D Gaussian Splatting scenes, the PLY files that graphdeco-inria's
//! gaussian-splatting, nerfstudio's splatfacto, Brush, Postshot and others
//! write: one vertex element with `x y z`, `f_dc_0..2`, `f_rest_*`,
//! `opacity`, `scale_0..2` and `rot_0..3` (the file's `nx ny nz` are
//! ignored).
//!
//! ```text
//! PlyData ─ Gaussians::from_ply ─► Gaussians (activated: exp scales, sigmoid
//!                                  opacities, unit quaternions, SH by splat)
//! Gaussians + Camera ─ project ─► Projected (2-D mean, conic, radius, depth, colour)
//! Projected ─ render ─► linear RGB, front-to-back in depth order, tile by tile
//! ```
//!
//! Everything follows the reference forward pass
//! (graphdeco-inria/diff-gaussian-rasterization, `forward.cu` and
//! `auxiliary.h`): f_rest is channel-major, rot_0 is w, Σ = R S Sᵀ Rᵀ, the
//! EWA projection with the perspective Jacobian (its terms left out for an
//! orthographic view) and 0.3 added to the 2-D covariance's diagonal, a 3σ
//! extent over 16 x 16 tiles, α = min(0.99, o·exp(-½ dᵀ Σ₂⁻¹ d)), splats
//! under 1/255 skipped, a pixel done when its transmittance would fall
//! under 1e-4, and the background behind what is left.
//!
//! PlayCanvas's compressed PLY (a `chunk` element and packed `uint`s a
//! splat) is decoded as splat-transform reads it ([`compressed`]) into the
//! same columns, then activated as above.

pub mod compressed;
mod project;
mod render;
pub mod sh;

use glam::{Quat, Vec3};
use meshlight_ply::{Column, ElementDef, PlyData, PropertyData};

pub use project::{Projected, Projection2, covariance, project};
pub use render::{SplatImage, SplatTimings, TILE, depth_order, render};

/// Why a vertex element is not a splat scene that can be drawn.
#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
pub enum SplatError {
    /// The file has no splat scene at all.
    #[error("no element 'vertex' with f_dc_0..2, opacity, scale_0..2 and rot_0..3")]
    NotGaussians,
    /// The f_rest properties do not make an SH degree.
    #[error(
        "element 'vertex' has {0} f_rest properties: a splat scene has 0, 9, 24 or 45 (SH degree 0 to 3)"
    )]
    RestCount(usize),
    /// A property is a list, not one value a splat.
    #[error("element 'vertex' property '{0}' is a list, not one value a splat")]
    List(String),
    /// A compressed (PlayCanvas) scene whose layout is broken.
    #[error("compressed splat scene: {0}")]
    Compressed(String),
}

/// The properties every splat scene has (besides f_rest), in this order.
const REQUIRED: [&str; 14] = [
    "x", "y", "z", "f_dc_0", "f_dc_1", "f_dc_2", "opacity", "scale_0", "scale_1", "scale_2",
    "rot_0", "rot_1", "rot_2", "rot_3",
];

/// Whether an element declares a splat scene: `vertex` with f_dc_0..2,
/// opacity, scale_0..2 and rot_0..3 (and x y z).
#[must_use]
pub fn is_gaussians(def: &ElementDef) -> bool {
    def.name == "vertex" && REQUIRED.iter().all(|n| def.property_index(n).is_some())
}

/// Whether a header's elements declare a splat scene, plain
/// ([`is_gaussians`]) or compressed ([`compressed::is_compressed`]).
#[must_use]
pub fn is_splat_scene(elements: &[ElementDef]) -> bool {
    elements.iter().any(is_gaussians) || compressed::is_compressed(elements)
}

/// How many `f_rest_k` properties an element has (`f_rest_0` up to the
/// first gap).
#[must_use]
pub fn rest_count(def: &ElementDef) -> usize {
    (0..)
        .take_while(|k| def.property_index(&format!("f_rest_{k}")).is_some())
        .count()
}

/// The SH degree that `rest` f_rest values a splat give (0, 9, 24 or 45).
#[must_use]
pub fn degree_of_rest(rest: usize) -> Option<u32> {
    (0..=3).find(|&d| 3 * (sh::coefficients(d) - 1) == rest)
}

/// A splat scene, its values activated as the reference's Python side
/// hands them to the rasterizer.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct Gaussians {
    /// The splats' centres.
    pub means: Vec<Vec3>,
    /// The axes' standard deviations: `exp(scale_k)`.
    pub scales: Vec<Vec3>,
    /// Unit rotations (`rot_0` is w; the file's quaternion normalised; one
    /// of no length is the identity).
    pub rotations: Vec<Quat>,
    /// Opacities: `sigmoid(opacity)`.
    pub opacities: Vec<f32>,
    /// The SH degree, 0 to 3.
    pub sh_degree: u32,
    /// SH coefficients as the file's columns, one value a splat:
    /// `sh[c * k + j]` is channel c's coefficient j (j = 0 is f_dc_c, j > 0
    /// is f_rest_{c (k - 1) + j - 1}), `k = coefficients(sh_degree)`. The
    /// file's float columns are moved here, not copied.
    pub sh: Vec<Vec<f32>>,
}

impl Gaussians {
    /// How many splats.
    #[must_use]
    pub fn len(&self) -> usize {
        self.means.len()
    }

    /// Whether there are none.
    #[must_use]
    pub fn is_empty(&self) -> bool {
        self.means.is_empty()
    }

    /// Coefficients a splat (per channel).
    #[must_use]
    pub fn coefficients(&self) -> usize {
        sh::coefficients(self.sh_degree)
    }

    /// Splat `i`'s SH coefficients, RGB triples, the DC term first (the
    /// first `coefficients()` of the array).
    #[must_use]
    pub fn sh_of(&self, i: usize) -> [Vec3; 16] {
        let k = self.coefficients();
        let mut out = [Vec3::ZERO; 16];
        for (j, o) in out.iter_mut().enumerate().take(k) {
            *o = Vec3::new(self.sh[j][i], self.sh[k + j][i], self.sh[2 * k + j][i]);
        }
        out
    }

    /// The splat scene of a PLY's vertex element, its columns moved in
    /// (each is let go of once read, so the scene never holds the file
    /// twice), or of a compressed (PlayCanvas) scene, decoded first
    /// ([`compressed::decompress`]).
    ///
    /// # Errors
    /// [`SplatError::NotGaussians`] when the element lacks a required
    /// property, [`SplatError::RestCount`] when its f_rest count makes no SH
    /// degree, [`SplatError::List`] for a list property,
    /// [`SplatError::Compressed`] for a broken compressed layout.
    pub fn from_ply(mut data: PlyData) -> Result<Gaussians, SplatError> {
        if compressed::is_compressed(&data.header.elements) {
            let mut d = compressed::decompress(data)?;
            let rest = d.columns.len() - 14;
            let sh_degree = degree_of_rest(rest).ok_or(SplatError::RestCount(rest))?;
            return Gaussians::activate(sh_degree, |name| {
                d.take(name).ok_or(SplatError::NotGaussians)
            });
        }
        let at = data
            .elements
            .iter()
            .position(|e| e.def.name == "vertex")
            .ok_or(SplatError::NotGaussians)?;
        let vertex = data.elements.swap_remove(at);
        drop(data);
        if !is_gaussians(&vertex.def) {
            return Err(SplatError::NotGaussians);
        }
        let rest = rest_count(&vertex.def);
        let sh_degree = degree_of_rest(rest).ok_or(SplatError::RestCount(rest))?;
        let def = vertex.def;
        let mut columns: Vec<Option<PropertyData>> =
            vertex.properties.into_iter().map(Some).collect();
        Gaussians::activate(sh_degree, |name| {
            let i = def.property_index(name).ok_or(SplatError::NotGaussians)?;
            match columns[i].take() {
                Some(PropertyData::Scalar(Column::F32(v))) => Ok(v),
                Some(PropertyData::Scalar(c)) => Ok(c.to_f32_vec()),
                Some(PropertyData::List(_)) => Err(SplatError::List(name.to_owned())),
                None => Err(SplatError::NotGaussians),
            }
        })
    }

    /// The scene of raw 3DGS columns by name (x, y, z, f_dc_*, f_rest_*,
    /// opacity, scale_*, rot_*: as a file stores them), `rest` of them
    /// f_rest: for columns held elsewhere (a Python mesh's arrays).
    ///
    /// # Errors
    /// [`SplatError::RestCount`] when `rest` makes no SH degree,
    /// [`SplatError::NotGaussians`] when `take` lacks a column.
    pub fn from_columns(
        rest: usize,
        mut take: impl FnMut(&str) -> Option<Vec<f32>>,
    ) -> Result<Gaussians, SplatError> {
        let sh_degree = degree_of_rest(rest).ok_or(SplatError::RestCount(rest))?;
        Gaussians::activate(sh_degree, |name| take(name).ok_or(SplatError::NotGaussians))
    }

    /// The scene of the raw 3DGS columns `take` hands out by name (each
    /// taken once and let go of once used).
    fn activate(
        sh_degree: u32,
        mut take: impl FnMut(&str) -> Result<Vec<f32>, SplatError>,
    ) -> Result<Gaussians, SplatError> {
        let mut vec3 = |names: [&str; 3], f: fn(f32) -> f32| -> Result<Vec<Vec3>, SplatError> {
            let [a, b, c] = [take(names[0])?, take(names[1])?, take(names[2])?];
            Ok(a.iter()
                .zip(&b)
                .zip(&c)
                .map(|((&x, &y), &z)| Vec3::new(f(x), f(y), f(z)))
                .collect())
        };
        let means = vec3(["x", "y", "z"], |v| v)?;
        let scales = vec3(["scale_0", "scale_1", "scale_2"], f32::exp)?;
        let n = means.len();
        let opacities = take("opacity")?.into_iter().map(sigmoid).collect();
        let [w, x, y, z] = [
            take("rot_0")?,
            take("rot_1")?,
            take("rot_2")?,
            take("rot_3")?,
        ];
        let rotations = (0..n).map(|i| unit_quat(w[i], x[i], y[i], z[i])).collect();
        drop((w, x, y, z));
        let k = sh::coefficients(sh_degree);
        let mut sh = Vec::with_capacity(3 * k);
        for c in 0..3 {
            sh.push(take(&format!("f_dc_{c}"))?);
            // Channel-major: channel c's coefficient j is f_rest_{c (k - 1) + j - 1}.
            for j in 1..k {
                sh.push(take(&format!("f_rest_{}", c * (k - 1) + j - 1))?);
            }
        }
        Ok(Gaussians {
            means,
            scales,
            rotations,
            opacities,
            sh_degree,
            sh,
        })
    }
}

/// The logistic function.
#[must_use]
pub fn sigmoid(x: f32) -> f32 {
    1.0 / (1.0 + (-x).exp())
}

/// The unit quaternion of (w, x, y, z); the identity when it has no length
/// (or is not finite).
#[must_use]
pub fn unit_quat(w: f32, x: f32, y: f32, z: f32) -> Quat {
    let q = Quat::from_xyzw(x, y, z, w);
    let len = q.length();
    if len > 0.0 && len.is_finite() {
        q / len
    } else {
        Quat::IDENTITY
    }
}
