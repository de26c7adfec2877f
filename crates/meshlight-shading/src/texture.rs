//! Textures as the lecture's diffuse reflectance ρ_d: a texel, looked up at a
//! point's texture coordinates, takes the place of ρ_d (and of ρ_a, unless
//! the scene keeps the material's).
//!
//! A [`Texture`] keeps its image as 8-bit sRGB texels in a chain of mipmap
//! levels (each half the size of the one before, down to 1 by 1, every texel
//! the mean of the four below it in linear values), the same bytes that the
//! GPU path uploads. [`Texture::sample`] filters the way a GPU's trilinear
//! sampler does: texels decoded from sRGB to linear first, bilinear within a
//! level (texel centres at half-integers, coordinates repeating), and a
//! linear blend of the two levels around the level of detail
//! λ = log2 ρ, where ρ is the larger of the lengths of the coordinates'
//! derivatives along screen x and y, measured in texels of level 0
//! ([`Texture::lod`]).

use glam::{Vec2, Vec3, Vec4};
use std::sync::LazyLock;

/// One mipmap level: `width * height` sRGB-encoded RGBA texels, row `0`
/// at `v = 0`.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct Level {
    /// Width in texels.
    pub width: u32,
    /// Height in texels.
    pub height: u32,
    /// The texels, row by row from `v = 0`.
    pub texels: Vec<[u8; 4]>,
}

/// A texture image with its mipmaps, ready to sample.
#[derive(Debug, Clone, PartialEq)]
pub struct Texture {
    /// The file it came from, for messages.
    pub name: String,
    /// Level 0 (the image) first, then each half the size, down to 1 by 1.
    pub levels: Vec<Level>,
}

/// The textures of one mesh and which triangle uses which.
#[derive(Debug, Clone, PartialEq, Default)]
pub struct TextureSet {
    /// The textures.
    pub textures: Vec<Texture>,
    /// Per triangle, its texture's index, or [`TextureSet::NONE`] for an
    /// untextured triangle; `None`: every triangle uses `textures[0]`.
    pub per_triangle: Option<Vec<u32>>,
}

impl TextureSet {
    /// A triangle without a texture.
    pub const NONE: u32 = u32::MAX;

    /// The index of the texture triangle `t` uses, if any.
    #[inline]
    #[must_use]
    pub fn index_of(&self, t: usize) -> Option<u32> {
        if self.textures.is_empty() {
            return None;
        }
        match &self.per_triangle {
            None => Some(0),
            Some(p) => p
                .get(t)
                .copied()
                .filter(|&i| (i as usize) < self.textures.len()),
        }
    }

    /// The texture triangle `t` uses, if any.
    #[inline]
    #[must_use]
    pub fn of_triangle(&self, t: usize) -> Option<&Texture> {
        self.index_of(t).map(|i| &self.textures[i as usize])
    }
}

/// 8-bit sRGB to linear, per value.
static DECODE: LazyLock<[f32; 256]> = LazyLock::new(|| {
    let mut t = [0.0f32; 256];
    for (i, v) in t.iter_mut().enumerate() {
        *v = srgb_to_linear(i as f32 / 255.0);
    }
    t
});

/// The sRGB transfer function's inverse (IEC 61966-2-1).
#[must_use]
pub fn srgb_to_linear(c: f32) -> f32 {
    if c <= 0.04045 {
        c / 12.92
    } else {
        ((c + 0.055) / 1.055).powf(2.4)
    }
}

/// The sRGB transfer function (IEC 61966-2-1), for `c` in [0, 1].
#[must_use]
pub fn linear_to_srgb(c: f32) -> f32 {
    let c = c.clamp(0.0, 1.0);
    if c <= 0.003_130_8 {
        c * 12.92
    } else {
        1.055 * c.powf(1.0 / 2.4) - 0.055
    }
}

/// An RGBA texel in linear values (alpha is stored linearly).
#[inline]
fn decode([r, g, b, a]: [u8; 4]) -> Vec4 {
    let d = &*DECODE;
    Vec4::new(
        d[r as usize],
        d[g as usize],
        d[b as usize],
        f32::from(a) / 255.0,
    )
}

/// Where each sRGB byte's rounding interval ends, in linear values: byte
/// `b` holds the linear values below `ENCODE[b]` and at or above
/// `ENCODE[b - 1]` (the sRGB value rounded to the nearest 1/255).
static ENCODE: LazyLock<[f32; 255]> = LazyLock::new(|| {
    let mut t = [0.0f32; 255];
    for (b, v) in t.iter_mut().enumerate() {
        *v = srgb_to_linear((b as f32 + 0.5) / 255.0);
    }
    t
});

/// A linear value in [0, 1] as the nearest sRGB byte (a binary search of
/// the byte boundaries: no power function per texel).
#[inline]
fn encode_channel(v: f32) -> u8 {
    ENCODE.partition_point(|&t| t <= v) as u8
}

/// A linear RGBA value back to 8-bit sRGB, rounded.
fn encode(c: Vec4) -> [u8; 4] {
    [
        encode_channel(c.x),
        encode_channel(c.y),
        encode_channel(c.z),
        (c.w.clamp(0.0, 1.0) * 255.0 + 0.5) as u8,
    ]
}

impl Level {
    /// The next smaller level: each side halved (odd sides round down, at
    /// least 1), each texel the linear mean of the 2 by 2 texels it covers
    /// (a side of 1 takes the same texel twice).
    fn halved(&self) -> Level {
        use rayon::prelude::*;
        let (w, h) = (self.width as usize, self.height as usize);
        let (nw, nh) = ((w / 2).max(1), (h / 2).max(1));
        let mut texels = vec![[0u8; 4]; nw * nh];
        // Rows on all cores (a 4K image's chain is 22M texels read).
        texels.par_chunks_mut(nw).enumerate().for_each(|(y, row)| {
            let (y0, y1) = ((2 * y).min(h - 1), (2 * y + 1).min(h - 1));
            for (x, out) in row.iter_mut().enumerate() {
                let (x0, x1) = ((2 * x).min(w - 1), (2 * x + 1).min(w - 1));
                let sum = decode(self.texels[y0 * w + x0])
                    + decode(self.texels[y0 * w + x1])
                    + decode(self.texels[y1 * w + x0])
                    + decode(self.texels[y1 * w + x1]);
                *out = encode(sum * 0.25);
            }
        });
        Level {
            width: nw as u32,
            height: nh as u32,
            texels,
        }
    }

    /// The texel at integer coordinates, repeating.
    #[inline]
    fn texel(&self, x: i64, y: i64) -> Vec4 {
        let x = x.rem_euclid(i64::from(self.width)) as usize;
        let y = y.rem_euclid(i64::from(self.height)) as usize;
        decode(self.texels[y * self.width as usize + x])
    }

    /// Bilinear filtering at `uv` (texel centres at half-integers).
    #[inline]
    fn bilinear(&self, uv: Vec2) -> Vec4 {
        let x = f64::from(uv.x) * f64::from(self.width) - 0.5;
        let y = f64::from(uv.y) * f64::from(self.height) - 0.5;
        if !(x.is_finite() && y.is_finite()) {
            return self.texel(0, 0);
        }
        let (x0, y0) = (x.floor(), y.floor());
        let (fx, fy) = ((x - x0) as f32, (y - y0) as f32);
        // Far outside [0, 1] the repeat is taken before the cast.
        let wrap = |v: f64, n: u32| (v.rem_euclid(f64::from(n))) as i64;
        let (x0, y0) = (wrap(x0, self.width), wrap(y0, self.height));
        let a = self.texel(x0, y0).lerp(self.texel(x0 + 1, y0), fx);
        let b = self.texel(x0, y0 + 1).lerp(self.texel(x0 + 1, y0 + 1), fx);
        a.lerp(b, fy)
    }
}

impl Texture {
    /// A texture from `width * height` RGBA texels (row by row from the top
    /// of the image), with its mipmaps. `v_up`: `v = 0` is the image's
    /// bottom row (OBJ, PLY, OFF), so the rows are stored bottom first;
    /// otherwise (glTF) `v = 0` is the top row. `None` when `rgba` does not
    /// hold the texels or a side is 0.
    #[must_use]
    pub fn new(name: &str, width: u32, height: u32, rgba: &[u8], v_up: bool) -> Option<Texture> {
        let n = (width as usize).checked_mul(height as usize)?;
        if n == 0 || rgba.len() != n.checked_mul(4)? {
            return None;
        }
        let row = width as usize * 4;
        let mut texels: Vec<[u8; 4]> = Vec::with_capacity(n);
        for y in 0..height as usize {
            let src = if v_up { height as usize - 1 - y } else { y };
            texels.extend(
                rgba[src * row..(src + 1) * row]
                    .chunks_exact(4)
                    .map(|c| [c[0], c[1], c[2], c[3]]),
            );
        }
        let mut levels = vec![Level {
            width,
            height,
            texels,
        }];
        while let Some(last) = levels.last()
            && (last.width > 1 || last.height > 1)
        {
            let next = last.halved();
            levels.push(next);
        }
        Some(Texture {
            name: name.to_owned(),
            levels,
        })
    }

    /// Level 0's size in texels.
    #[must_use]
    pub fn size(&self) -> Vec2 {
        Vec2::new(self.levels[0].width as f32, self.levels[0].height as f32)
    }

    /// The level of detail for coordinates whose derivatives along one
    /// pixel (or sample) of screen x and y are `dx` and `dy`: log2 of the
    /// larger of their lengths in level-0 texels (the formula of the OpenGL
    /// and Vulkan specifications), `-inf` for no change at all.
    #[must_use]
    pub fn lod(&self, dx: Vec2, dy: Vec2) -> f32 {
        let s = self.size();
        let rho = (dx * s).length().max((dy * s).length());
        rho.log2()
    }

    /// The linear RGB colour at `uv` for level of detail `lod`: bilinear in
    /// level 0 when `lod <= 0` (magnified), else trilinear between the two
    /// levels around it (the last level beyond the chain).
    #[must_use]
    pub fn sample(&self, uv: Vec2, lod: f32) -> Vec3 {
        let last = (self.levels.len() - 1) as f32;
        let lod = if lod.is_nan() {
            0.0
        } else {
            lod.clamp(0.0, last)
        };
        let l0 = lod.floor();
        let f = lod - l0;
        let a = self.levels[l0 as usize].bilinear(uv);
        let c = if f > 0.0 {
            a.lerp(self.levels[l0 as usize + 1].bilinear(uv), f)
        } else {
            a
        };
        c.truncate()
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn grey(v: u8) -> [u8; 4] {
        [v, v, v, 255]
    }

    #[test]
    fn the_byte_search_rounds_as_the_formula_does() {
        // Every byte's centre, and values just inside each boundary.
        for i in 0..=255u8 {
            let l = srgb_to_linear(f32::from(i) / 255.0);
            assert_eq!(encode_channel(l), i);
        }
        for k in 0..=10_000 {
            let v = k as f32 / 10_000.0;
            let want = (linear_to_srgb(v) * 255.0 + 0.5) as u8;
            let got = encode_channel(v);
            assert!(want.abs_diff(got) <= 1, "{v}: {got} where {want}");
            if ((linear_to_srgb(v) * 255.0).fract() - 0.5).abs() > 1e-3 {
                assert_eq!(got, want, "{v}");
            }
        }
        assert_eq!(encode_channel(-1.0), 0);
        assert_eq!(encode_channel(2.0), 255);
    }

    #[test]
    fn srgb_round_trip_is_exact_on_bytes() {
        for i in 0..=255u8 {
            let l = decode(grey(i));
            assert_eq!(encode(l), grey(i), "byte {i}");
        }
    }

    #[test]
    fn mip_levels_halve_down_to_one_texel_and_average_in_linear() {
        // 4 by 2: black and white columns alternate.
        let rgba: Vec<u8> = (0..8)
            .flat_map(|i| grey(if i % 2 == 0 { 0 } else { 255 }))
            .collect();
        let t = Texture::new("t", 4, 2, &rgba, false).unwrap();
        let sizes: Vec<(u32, u32)> = t.levels.iter().map(|l| (l.width, l.height)).collect();
        assert_eq!(sizes, vec![(4, 2), (2, 1), (1, 1)]);
        // The linear mean of 0 and 1 is 0.5: sRGB 188, not 128.
        let half = (linear_to_srgb(0.5) * 255.0 + 0.5) as u8;
        assert_eq!(half, 188);
        assert_eq!(t.levels[1].texels, vec![grey(half); 2]);
        assert_eq!(t.levels[2].texels, vec![grey(half)]);
    }

    #[test]
    fn v_up_stores_the_bottom_row_first() {
        // Top row red, bottom row blue.
        let rgba = [255, 0, 0, 255, 0, 0, 255, 255];
        let up = Texture::new("t", 1, 2, &rgba, true).unwrap();
        assert_eq!(up.levels[0].texels[0], [0, 0, 255, 255]);
        let down = Texture::new("t", 1, 2, &rgba, false).unwrap();
        assert_eq!(down.levels[0].texels[0], [255, 0, 0, 255]);
        // At v = 0.25 (the first row's centre) with v up: blue.
        assert_eq!(
            up.sample(Vec2::new(0.5, 0.25), 0.0),
            Vec3::new(0.0, 0.0, 1.0)
        );
    }

    #[test]
    fn bilinear_weights_by_hand_and_coordinates_repeat() {
        // 2 by 1: linear 0 and 1 (sRGB 0 and 255).
        let rgba = [0, 0, 0, 255, 255, 255, 255, 255];
        let t = Texture::new("t", 2, 1, &rgba, false).unwrap();
        // x = u * 2 - 0.5: u = 0.25 is texel 0's centre, 0.75 texel 1's,
        // 0.5 halfway; u = 0 is halfway between texel 1 (wrapped) and 0.
        let at = |u: f32| t.sample(Vec2::new(u, 0.5), 0.0).x;
        assert_eq!(at(0.25), 0.0);
        assert_eq!(at(0.75), 1.0);
        assert!((at(0.5) - 0.5).abs() < 1e-6);
        assert!((at(0.375) - 0.25).abs() < 1e-6);
        assert!((at(0.0) - 0.5).abs() < 1e-6);
        assert!((at(3.375) - at(0.375)).abs() < 1e-6);
        assert!((at(-0.625) - at(0.375)).abs() < 1e-6);
    }

    #[test]
    fn trilinear_blends_the_levels_around_the_lod() {
        let rgba: Vec<u8> = (0..4)
            .flat_map(|i| grey(if i % 2 == 0 { 0 } else { 255 }))
            .collect();
        let t = Texture::new("t", 2, 2, &rgba, false).unwrap();
        let uv = Vec2::new(0.25, 0.25);
        let fine = t.sample(uv, 0.0).x;
        let coarse = t.sample(uv, 1.0).x;
        assert_eq!(fine, 0.0);
        let mean = decode(t.levels[1].texels[0]).x;
        assert_eq!(coarse, mean);
        assert!((t.sample(uv, 0.25).x - 0.25 * mean).abs() < 1e-6);
        // Past the last level, the last level.
        assert_eq!(t.sample(uv, 9.0).x, mean);
        // A footprint of 4 texels along x is level 2 (clamped to 1 here).
        assert_eq!(t.lod(Vec2::new(2.0, 0.0), Vec2::ZERO), 2.0);
        assert_eq!(t.lod(Vec2::new(0.0, 0.25), Vec2::new(0.5, 0.0)), 0.0);
    }
}
