//! The spherical-harmonics colour of a splat, with the reference's
//! constants (graphdeco-inria/diff-gaussian-rasterization, auxiliary.h and
//! forward.cu's `computeColorFromSH`).

use glam::Vec3;

/// The degree-0 constant.
pub const SH_C0: f32 = 0.282_094_8;
/// The degree-1 constant.
pub const SH_C1: f32 = 0.488_602_52;
/// The degree-2 constants.
pub const SH_C2: [f32; 5] = [
    1.092_548_5,
    -1.092_548_5,
    0.315_391_57,
    -1.092_548_5,
    0.546_274_2,
];
/// The degree-3 constants.
pub const SH_C3: [f32; 7] = [
    -0.590_043_6,
    2.890_611_4,
    -0.457_045_8,
    0.373_176_33,
    -0.457_045_8,
    1.445_305_7,
    -0.590_043_6,
];

/// Coefficients per channel for an SH degree (1, 4, 9 or 16).
#[must_use]
pub const fn coefficients(degree: u32) -> usize {
    ((degree + 1) * (degree + 1)) as usize
}

/// The colour of coefficients `sh` (`coefficients(degree)` RGB triples,
/// the DC term first) seen along the unit direction `dir` (from the camera
/// to the splat): the series, plus 0.5, clamped at 0.
#[must_use]
pub fn color(sh: &[Vec3], degree: u32, dir: Vec3) -> Vec3 {
    let mut c = SH_C0 * sh[0];
    if degree > 0 {
        let (x, y, z) = (dir.x, dir.y, dir.z);
        c = c - SH_C1 * y * sh[1] + SH_C1 * z * sh[2] - SH_C1 * x * sh[3];
        if degree > 1 {
            let (xx, yy, zz) = (x * x, y * y, z * z);
            let (xy, yz, xz) = (x * y, y * z, x * z);
            c = c
                + SH_C2[0] * xy * sh[4]
                + SH_C2[1] * yz * sh[5]
                + SH_C2[2] * (2.0 * zz - xx - yy) * sh[6]
                + SH_C2[3] * xz * sh[7]
                + SH_C2[4] * (xx - yy) * sh[8];
            if degree > 2 {
                c = c
                    + SH_C3[0] * y * (3.0 * xx - yy) * sh[9]
                    + SH_C3[1] * xy * z * sh[10]
                    + SH_C3[2] * y * (4.0 * zz - xx - yy) * sh[11]
                    + SH_C3[3] * z * (2.0 * zz - 3.0 * xx - 3.0 * yy) * sh[12]
                    + SH_C3[4] * x * (4.0 * zz - xx - yy) * sh[13]
                    + SH_C3[5] * z * (xx - yy) * sh[14]
                    + SH_C3[6] * x * (xx - 3.0 * yy) * sh[15];
            }
        }
    }
    (c + Vec3::splat(0.5)).max(Vec3::ZERO)
}
