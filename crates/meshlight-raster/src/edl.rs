//! Eye-dome lighting: depth cues for points drawn without normals.
//!
//! A cloud drawn unlit shows only its colours, with nothing to separate
//! near from far. Eye-dome lighting (Boucheny's thesis, as Potree and
//! CloudCompare use it) shades each covered sample from the depths around
//! it: a sample farther than its neighbours, on the far side of an edge or
//! in a hollow, darkens.
//!
//! For a covered sample p with view depth `d(p)` (the distance along the
//! view axis), and its eight neighbours `q_k` at `radius` samples in the
//! directions `k · 45°` (offsets rounded to whole samples):
//!
//! ```text
//! response(p) = (1/8) Σ_k max(0, log2 d(p) − log2 d(q_k))
//! shade(p)    = exp(−300 · strength · response(p))
//! ```
//!
//! A neighbour that no point covers, or that lies outside the image, adds
//! nothing. The colour of p is multiplied by `shade(p)` before the
//! supersamples are averaged and gamma applied. Depths are compared as
//! logarithms, so the look does not change with the model's distance.
//! The GPU's pass (meshlight-gpu's `edl.wgsl`) computes the same from its
//! depth buffer with the same offsets and the same depth conversion.

use glam::Mat4;

/// The shade's scale: `shade = exp(-EDL_SCALE * strength * response)`.
pub const EDL_SCALE: f32 = 300.0;

/// How eye-dome lighting shades a frame.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Edl {
    /// How dark a depth step gets (the `strength` of the module's formula).
    pub strength: f32,
    /// The neighbours' distance in output pixels (times the supersampling
    /// factor in samples).
    pub radius: f32,
}

impl Default for Edl {
    fn default() -> Self {
        Edl {
            strength: 1.0,
            radius: 1.4,
        }
    }
}

/// The eight neighbour offsets (x right, y down, in samples) for a radius
/// in samples: `radius · (cos, sin)` of `k · 45°`, rounded half away from
/// zero, at least one sample away.
#[must_use]
pub fn offsets(radius_samples: f32) -> [[i32; 2]; 8] {
    let r = if radius_samples.is_finite() {
        radius_samples.clamp(1.0, 64.0)
    } else {
        1.0
    };
    std::array::from_fn(|k| {
        let a = k as f32 * std::f32::consts::FRAC_PI_4;
        let (s, c) = a.sin_cos();
        [(r * c).round() as i32, (r * s).round() as i32]
    })
}

/// The terms of a projection that turn a depth-buffer value back into a
/// view depth: `[P22, P32, P23, P33]` (column-major `z_axis.z`, `w_axis.z`,
/// `z_axis.w`, `w_axis.w`), for perspective and orthographic alike.
#[must_use]
pub fn depth_terms(projection: &Mat4) -> [f32; 4] {
    [
        projection.z_axis.z,
        projection.w_axis.z,
        projection.z_axis.w,
        projection.w_axis.w,
    ]
}

/// `log2` of the view depth at depth-buffer value `z` (clip z over clip w):
/// from `z = (P22 zv + P32) / (P23 zv + P33)`, `zv = (P32 − z P33) / (z P23 − P22)`,
/// and the depth is `−zv` (the camera looks down −z).
#[inline]
#[must_use]
pub fn log_depth(z: f32, [p22, p32, p23, p33]: [f32; 4]) -> f32 {
    let zv = (p32 - z * p33) / (z * p23 - p22);
    (-zv).max(f32::MIN_POSITIVE).log2()
}

/// `shade(p)` for the sample at (x, y) of a `w` × `h` grid of log depths
/// (`f32::INFINITY` where nothing is drawn); `k` is `EDL_SCALE · strength`.
#[inline]
#[must_use]
pub fn shade_at(
    log_depths: &[f32],
    (w, h): (usize, usize),
    (x, y): (usize, usize),
    offsets: &[[i32; 2]; 8],
    k: f32,
) -> f32 {
    let c = log_depths[y * w + x];
    let mut sum = 0.0;
    for &[dx, dy] in offsets {
        let (nx, ny) = (x as i64 + i64::from(dx), y as i64 + i64::from(dy));
        if nx < 0 || ny < 0 || nx >= w as i64 || ny >= h as i64 {
            continue;
        }
        let q = log_depths[ny as usize * w + nx as usize];
        if q.is_finite() {
            sum += (c - q).max(0.0);
        }
    }
    (-k * sum / 8.0).exp()
}

#[cfg(test)]
mod tests {
    use super::*;
    use glam::Vec3;

    #[test]
    fn offsets_ring_the_sample() {
        let o = offsets(1.4);
        assert_eq!(
            o,
            [
                [1, 0],
                [1, 1],
                [0, 1],
                [-1, 1],
                [-1, 0],
                [-1, -1],
                [0, -1],
                [1, -1]
            ]
        );
        assert_eq!(offsets(3.0)[0], [3, 0]);
        assert_eq!(offsets(3.0)[1], [2, 2]);
        assert_eq!(offsets(0.2)[4], [-1, 0]);
    }

    #[test]
    fn depth_comes_back_from_either_projection() {
        for proj in [
            glam::camera::rh::proj::directx::perspective(0.8, 1.5, 0.1, 50.0),
            glam::camera::rh::proj::directx::orthographic(-2.0, 2.0, -1.0, 1.0, 0.5, 20.0),
        ] {
            for d in [0.7_f32, 3.0, 12.5] {
                let clip = proj * Vec3::new(0.1, -0.2, -d).extend(1.0);
                let back = log_depth(clip.z / clip.w, depth_terms(&proj)).exp2();
                assert!((back - d).abs() < 1e-3 * d, "{d} came back as {back}");
            }
        }
    }

    #[test]
    fn a_far_sample_beside_near_ones_darkens() {
        // 3 x 1: near, far, near; the far one sees two nearer neighbours
        // (left and right), the near ones none.
        let (near, far) = (1.0_f32.log2(), 2.0_f32.log2());
        let grid = [near, far, near];
        let o = offsets(1.0);
        let k = 0.5;
        let expect = (-k * 2.0 * (far - near) / 8.0).exp();
        assert!((shade_at(&grid, (3, 1), (1, 0), &o, k) - expect).abs() < 1e-6);
        assert_eq!(shade_at(&grid, (3, 1), (0, 0), &o, k), 1.0);
        // A background neighbour adds nothing.
        let grid = [f32::INFINITY, far, near];
        let expect = (-k * (far - near) / 8.0).exp();
        assert!((shade_at(&grid, (3, 1), (1, 0), &o, k) - expect).abs() < 1e-6);
    }
}
