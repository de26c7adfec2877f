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
    // The drawn splats, nearest first (ties by index: a stable sort).
    let mut order: Vec<u32> = (0..projected.len() as u32)
        .into_par_iter()
        .filter(|&i| {
            let (x0, x1, y0, y1) = rect(&projected[i as usize], grid);
            projected[i as usize].radius > 0 && x1 > x0 && y1 > y0
        })
        .collect();
    order.par_sort_by(|&a, &b| {
        projected[a as usize]
            .depth
            .total_cmp(&projected[b as usize].depth)
    });
    // Each chunk of the order lists its splats by tile (counted, then
    // written in order); a tile's list is then its entries in every chunk,
    // chunk after chunk: the global depth order.
    let lists: Vec<TileLists> = order
        .par_chunks(LIST_CHUNK)
        .map(|chunk| {
            let mut start = vec![0u32; tiles + 1];
            for &i in chunk {
                let (x0, x1, y0, y1) = rect(&projected[i as usize], grid);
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
                let (x0, x1, y0, y1) = rect(&projected[i as usize], grid);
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
    let mut colors = Vec::with_capacity(((x1 - x0) * (y1 - y0)) as usize);
    let mut left = Vec::with_capacity(colors.capacity());
    for y in y0..y1 {
        for x in x0..x1 {
            let pixel = Vec2::new(x as f32, y as f32);
            let (mut c, mut t) = (Vec3::ZERO, 1.0f32);
            let list = lists
                .iter()
                .flat_map(|l| &l.splats[l.start[tile] as usize..l.start[tile + 1] as usize]);
            for &i in list {
                let p = &projected[i as usize];
                let d = p.mean - pixel;
                let power =
                    -0.5 * (p.conic.x * d.x * d.x + p.conic.z * d.y * d.y) - p.conic.y * d.x * d.y;
                if power > 0.0 {
                    continue;
                }
                let alpha = (p.opacity * power.exp()).min(0.99);
                if alpha < 1.0 / 255.0 {
                    continue;
                }
                let next = t * (1.0 - alpha);
                if next < 0.0001 {
                    break;
                }
                c += p.color * (alpha * t);
                t = next;
            }
            colors.push(c + t * background);
            left.push(t);
        }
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

fn ms(t: Instant) -> f64 {
    t.elapsed().as_secs_f64() * 1000.0
}
