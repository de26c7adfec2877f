//! The tile-based blend of the reference's `renderCUDA`, on the CPU: the
//! splats sorted by depth once, each listed in the 16 x 16 tiles its 3σ
//! square touches, then every tile blended front to back on its own core.
//! The lists keep the global depth order (ties by index), so the image is
//! the same on any number of threads.

use glam::{Vec2, Vec3};
use rayon::prelude::*;
use web_time::Instant;

use crate::Gaussians;
use crate::project::{Projected, Projection2, project};

/// A tile's side, in pixels (the reference's BLOCK_X and BLOCK_Y).
pub const TILE: u32 = 16;

/// Splats a listing chunk takes (fixed, so the lists do not depend on the
/// thread count).
const LIST_CHUNK: usize = 1 << 14;

/// What the renderer gives: colours blended over the background.
#[derive(Debug, Clone, PartialEq)]
pub struct SplatImage {
    /// Width, pixels.
    pub width: u32,
    /// Height, pixels.
    pub height: u32,
    /// RGB a pixel, row after row from the top, the splats' own values (not
    /// clamped).
    pub rgb: Vec<Vec3>,
    /// What was left of the transmittance at each pixel (1: no splat).
    pub transmittance: Vec<f32>,
}

/// Where the time went, milliseconds.
#[derive(Debug, Clone, Copy, Default, PartialEq)]
pub struct SplatTimings {
    /// Projection, covariances and SH colours.
    pub preprocess_ms: f64,
    /// The depth sort and the tiles' lists.
    pub sort_ms: f64,
    /// Blending the tiles.
    pub blend_ms: f64,
}

/// The tiles `[x0, x1) x [y0, y1)` that a splat's 3σ square touches (the
/// reference's `getRect`), clamped to the grid.
fn rect(p: &Projected, grid: (u32, u32)) -> (u32, u32, u32, u32) {
    let r = p.radius as f32;
    let t = TILE as f32;
    let lo = |v: f32, n: u32| (((v - r) / t) as i64).clamp(0, i64::from(n)) as u32;
    let hi = |v: f32, n: u32| (((v + r + t - 1.0) / t) as i64).clamp(0, i64::from(n)) as u32;
    (
        lo(p.mean.x, grid.0),
        hi(p.mean.x, grid.0),
        lo(p.mean.y, grid.1),
        hi(p.mean.y, grid.1),
    )
}

/// The box of pixels, `[x0, x1) x [y0, y1)` in image coordinates, outside
/// which a splat's alpha is under 1/255 (skipped by the blend): the
/// bounding box of the ellipse where `o exp(power)` reaches 1/255, a pixel
/// wider each way for rounding. `None` when it reaches nowhere.
fn alpha_box(p: &Projected) -> Option<(f32, f32, f32, f32)> {
    let q = 2.0 * (255.0 * p.opacity).ln();
    if q.is_nan() || q <= 0.0 {
        return None;
    }
    let (a, b, c) = (p.conic.x, p.conic.y, p.conic.z);
    let det = a * c - b * b;
    let (ex, ey) = ((q * c / det).sqrt() + 1.0, (q * a / det).sqrt() + 1.0);
    (ex.is_finite() && ey.is_finite()).then(|| {
        (
            (p.mean.x - ex).ceil(),
            (p.mean.x + ex).floor() + 1.0,
            (p.mean.y - ey).ceil(),
            (p.mean.y + ey).floor() + 1.0,
        )
    })
}

/// The tiles a splat is listed in: those of its 3σ square ([`rect`], the
/// reference's) that hold a pixel of its [`alpha_box`] (in the others it
/// adds nothing).
fn cover(p: &Projected, grid: (u32, u32)) -> (u32, u32, u32, u32) {
    let (x0, x1, y0, y1) = rect(p, grid);
    let Some((bx0, bx1, by0, by1)) = alpha_box(p) else {
        return (x0, x0, y0, y0);
    };
    let t = TILE as f32;
    let tiles = |lo: f32, hi: f32, a: u32, b: u32| {
        let first = ((lo / t).floor().max(a as f32) as u32).min(b);
        let end = ((hi / t).ceil().max(a as f32) as u32).min(b);
        (first, end.max(first))
    };
    let (cx0, cx1) = tiles(bx0, bx1, x0, x1);
    let (cy0, cy1) = tiles(by0, by1, y0, y1);
    (cx0, cx1, cy0, cy1)
}

/// Draws `g` as `camera` sees it on a `width` x `height` image over
/// `background`.
#[must_use]
pub fn render(
    g: &Gaussians,
    camera: &meshlight_shading::Camera,
    width: u32,
    height: u32,
    background: Vec3,
) -> (SplatImage, SplatTimings) {
    let mut timings = SplatTimings::default();
    let t = Instant::now();
    let proj = Projection2::new(camera, width, height);
    let projected = project(g, &proj);
    timings.preprocess_ms = ms(t);

    let t = Instant::now();
    let grid = (width.div_ceil(TILE), height.div_ceil(TILE));
    let tiles = (grid.0 * grid.1) as usize;
    // The drawn splats, nearest first, ties by index: one integer each,
    // the depth's bits in an order that sorts like the value (total order),
    // above the index.
    let mut keyed: Vec<u64> = (0..projected.len() as u32)
        .into_par_iter()
        .filter(|&i| {
            let (x0, x1, y0, y1) = cover(&projected[i as usize], grid);
            projected[i as usize].radius > 0 && x1 > x0 && y1 > y0
        })
        .map(|i| (u64::from(ordered_bits(projected[i as usize].depth)) << 32) | u64::from(i))
        .collect();
    keyed.par_sort_unstable();
    let order: Vec<u32> = keyed.par_iter().map(|&k| k as u32).collect();
    drop(keyed);
    // Each chunk of the order lists its splats by tile (counted, then
    // written in order); a tile's list is then its entries in every chunk,
    // chunk after chunk: the global depth order.
    let lists: Vec<TileLists> = order
        .par_chunks(LIST_CHUNK)
        .map(|chunk| {
            let mut start = vec![0u32; tiles + 1];
            for &i in chunk {
                let (x0, x1, y0, y1) = cover(&projected[i as usize], grid);
                for y in y0..y1 {
                    for x in x0..x1 {
                        start[(y * grid.0 + x) as usize + 1] += 1;
                    }
                }
            }
            for tile in 0..tiles {
                start[tile + 1] += start[tile];
            }
            let mut at = start.clone();
            let mut splats = vec![0u32; start[tiles] as usize];
            for &i in chunk {
                let (x0, x1, y0, y1) = cover(&projected[i as usize], grid);
                for y in y0..y1 {
                    for x in x0..x1 {
                        let tile = (y * grid.0 + x) as usize;
                        splats[at[tile] as usize] = i;
                        at[tile] += 1;
                    }
                }
            }
            TileLists { start, splats }
        })
        .collect();
    timings.sort_ms = ms(t);

    let t = Instant::now();
    let (w, h) = (width as usize, height as usize);
    let mut rgb = vec![background; w * h];
    let mut transmittance = vec![1.0f32; w * h];
    let blended: Vec<(Vec<Vec3>, Vec<f32>)> = (0..tiles)
        .into_par_iter()
        .map(|tile| blend_tile(&projected, &lists, tile, grid, (width, height), background))
        .collect();
    for (tile, (c, tr)) in blended.into_iter().enumerate() {
        let (tx, ty) = (tile as u32 % grid.0, tile as u32 / grid.0);
        let (x0, y0) = ((tx * TILE) as usize, (ty * TILE) as usize);
        let tw = (w - x0).min(TILE as usize);
        for (row, (cs, ts)) in c.chunks_exact(tw).zip(tr.chunks_exact(tw)).enumerate() {
            let start = (y0 + row) * w + x0;
            rgb[start..start + tw].copy_from_slice(cs);
            transmittance[start..start + tw].copy_from_slice(ts);
        }
    }
    timings.blend_ms = ms(t);
    (
        SplatImage {
            width,
            height,
            rgb,
            transmittance,
        },
        timings,
    )
}

/// One tile's pixels (row after row, the tile's width clipped to the
/// image's), blended front to back from its list.
fn blend_tile(
    projected: &[Projected],
    lists: &[TileLists],
    tile: usize,
    grid: (u32, u32),
    size: (u32, u32),
    background: Vec3,
) -> (Vec<Vec3>, Vec<f32>) {
    let (tx, ty) = (tile as u32 % grid.0, tile as u32 / grid.0);
    let (x0, y0) = (tx * TILE, ty * TILE);
    let (x1, y1) = ((x0 + TILE).min(size.0), (y0 + TILE).min(size.1));
    let tw = (x1 - x0) as usize;
    let n = tw * (y1 - y0) as usize;
    // Splat by splat over the tile's pixels, each pixel with its own colour,
    // transmittance and whether it is done: per pixel, the same sums in the
    // same order as a loop over the list for each pixel.
    let mut colors = vec![Vec3::ZERO; n];
    let mut left = vec![1.0f32; n];
    let mut done = vec![false; n];
    let mut open = n;
    let list = lists
        .iter()
        .flat_map(|l| &l.splats[l.start[tile] as usize..l.start[tile + 1] as usize]);
    for &i in list {
        let p = &projected[i as usize];
        // Only inside its alpha box can a pixel take anything.
        let Some((bx0, bx1, by0, by1)) = alpha_box(p) else {
            continue;
        };
        let (a, b, c) = (p.conic.x, p.conic.y, p.conic.z);
        let clip = |v: f32, lo: u32, hi: u32| (v.max(lo as f32) as u32).min(hi);
        let (bx0, bx1) = (clip(bx0, x0, x1), clip(bx1, x0, x1));
        let (by0, by1) = (clip(by0, y0, y1), clip(by1, y0, y1));
        for y in by0..by1 {
            let row = (y - y0) as usize * tw;
            for x in bx0..bx1 {
                let k = row + (x - x0) as usize;
                if done[k] {
                    continue;
                }
                let d = p.mean - Vec2::new(x as f32, y as f32);
                let power = -0.5 * (a * d.x * d.x + c * d.y * d.y) - b * d.x * d.y;
                if power > 0.0 {
                    continue;
                }
                let alpha = (p.opacity * power.exp()).min(0.99);
                if alpha < 1.0 / 255.0 {
                    continue;
                }
                let t = left[k];
                let next = t * (1.0 - alpha);
                if next < 0.0001 {
                    done[k] = true;
                    open -= 1;
                    continue;
                }
                colors[k] += p.color * (alpha * t);
                left[k] = next;
            }
        }
        if open == 0 {
            break;
        }
    }
    for (c, t) in colors.iter_mut().zip(&left) {
        *c += *t * background;
    }
    (colors, left)
}

/// One chunk of the depth order, its splats listed tile after tile.
struct TileLists {
    /// Where each tile's splats begin in `splats` (one more for the end).
    start: Vec<u32>,
    /// The chunk's splats, by tile, in depth order within each.
    splats: Vec<u32>,
}

/// The splats in front of the camera (past its near plane, finite), nearest
/// first, ties by index: the order a GPU draws them in, one after another
/// (the same order every tile of [`render`] blends in). Sorted on all
/// cores, by 64-bit keys of (depth, index).
#[must_use]
pub fn depth_order(g: &Gaussians, proj: &Projection2) -> Vec<u32> {
    let mut keys: Vec<u64> = g
        .means
        .par_iter()
        .enumerate()
        .with_min_len(1 << 14)
        .filter_map(|(i, &m)| {
            let z = (proj.rotation * m + proj.offset).z;
            (z.is_finite() && z > proj.near).then(|| (u64::from(ordered_bits(z)) << 32) | i as u64)
        })
        .collect();
    keys.par_sort_unstable();
    keys.into_par_iter().map(|k| k as u32).collect()
}

/// A float's bits as an integer that orders like the float (negative
/// values below positive ones).
fn ordered_bits(v: f32) -> u32 {
    let b = v.to_bits();
    if b >> 31 == 1 { !b } else { b | 1 << 31 }
}

fn ms(t: Instant) -> f64 {
    t.elapsed().as_secs_f64() * 1000.0
}

#[cfg(test)]
mod tests {
    use super::{alpha_box, ordered_bits};
    use crate::Projected;
    use glam::{Vec2, Vec3};

    /// Every pixel whose alpha reaches 1/255 lies in the splat's alpha box
    /// (the blend and the tile lists skip everything outside it), for
    /// random ellipses.
    #[test]
    fn the_alpha_box_holds_every_pixel_that_takes_anything() {
        let mut uniform = meshlight_testkit::uniform(0x9e37_79b9_7f4a_7c15);
        let mut next = move || uniform() as f32;
        for _ in 0..300 {
            // A covariance from two axes and an angle, dilated as the reference does.
            let (sa, sb, th) = (0.2 + 12.0 * next(), 0.2 + 12.0 * next(), 6.3 * next());
            let (c, s) = (th.cos(), th.sin());
            let cov = [
                c * c * sa * sa + s * s * sb * sb + 0.3,
                c * s * (sa * sa - sb * sb),
                s * s * sa * sa + c * c * sb * sb + 0.3,
            ];
            let det = cov[0] * cov[2] - cov[1] * cov[1];
            let p = Projected {
                mean: Vec2::new(40.0 * next(), 40.0 * next()),
                conic: Vec3::new(cov[2] / det, -cov[1] / det, cov[0] / det),
                radius: 1,
                depth: 1.0,
                opacity: next(),
                color: Vec3::ONE,
            };
            let Some((x0, x1, y0, y1)) = alpha_box(&p) else {
                assert!(p.opacity * 255.0 <= 1.0);
                continue;
            };
            let (mut inside, mut taken) = (0, 0);
            for y in -40..80 {
                for x in -40..80 {
                    let d = p.mean - Vec2::new(x as f32, y as f32);
                    let power = -0.5 * (p.conic.x * d.x * d.x + p.conic.z * d.y * d.y)
                        - p.conic.y * d.x * d.y;
                    let alpha = (p.opacity * power.exp()).min(0.99);
                    let (xf, yf) = (x as f32, y as f32);
                    let boxed = xf >= x0 && xf < x1 && yf >= y0 && yf < y1;
                    if alpha >= 1.0 / 255.0 {
                        assert!(boxed, "pixel ({x}, {y}) outside {x0}..{x1} x {y0}..{y1}");
                        taken += 1;
                    }
                    inside += usize::from(boxed);
                }
            }
            assert!(inside >= taken);
        }
    }

    #[test]
    fn ordered_bits_sort_like_the_floats() {
        let v = [-3.5f32, -1.0, -0.0, 0.0, 1e-30, 0.5, 2.0, 1e30];
        for w in v.windows(2) {
            assert!(
                ordered_bits(w[0]) <= ordered_bits(w[1]),
                "{} {}",
                w[0],
                w[1]
            );
        }
        assert!(ordered_bits(-1.0) < ordered_bits(0.5));
    }
}
