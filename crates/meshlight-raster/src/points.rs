//! Point clouds: every point a round, depth-tested splat, lit by the
//! lecture's equation at the point with its normal (the same
//! [`BatchShader`] as meshes), or drawn unlit in its colour when it has no
//! normal.
//!
//! 1. **Project** (all cores, 64 points at a time as arrays the compiler
//!    vectorizes): each point to sample coordinates, its depth in [0, 1] and
//!    its splat radius in samples. Points behind the eye, outside the depth
//!    range or off screen are dropped.
//! 2. **Visibility** (same pass): every sample holds one 64-bit key, the
//!    depth above and the point index below (`key_of`), and keeps the
//!    smallest key of the splats that cover its centre: the nearest, and at
//!    equal depths the lower index. A minimum does not depend on the order
//!    points arrive in, so chunks draw straight into the shared buffer and
//!    the bytes are the same for any thread count. A splat of at most half a
//!    sample covers only the sample its centre falls in; those slots are
//!    prefetched a batch ahead, as a cloud in no particular order misses
//!    the cache at every point.
//! 3. **Shading and resolve** (one thread per row): each covered sample is
//!    shaded with its point's position, normal and colour, supersamples are
//!    averaged and encoded like a mesh's ([`encode_row`]). With eye-dome
//!    lighting on ([`RenderSettings::edl`]), each covered sample is first
//!    darkened from its neighbours' depths (the `edl` module).
//!
//! Measured on 10M points in random order at 1920x1080 (2 cores): binning
//! by bands of rows and rasterizing each band took 650 ms; one shared key
//! buffer, 260 ms; with the prefetch, 190 ms; with the vectorized
//! projection, 130 ms, of which most is waiting on memory.

use glam::{Vec3, Vec4Swizzles};
use meshlight_shading::{BATCH, Batch};
use rayon::prelude::*;
use std::sync::atomic::{AtomicU64, Ordering};

use crate::edl::{self, EDL_SCALE, Edl};
use crate::shade::{flush, unit_color};
use crate::{Image, RenderError, RenderSettings, Stats, encode_row};

/// What a point cloud gives the rasterizer, in object space
/// ([`RenderSettings::model`] takes it to world space).
#[derive(Debug, Clone, Copy)]
pub struct RasterPoints<'a> {
    /// Point positions (all finite).
    pub positions: &'a [Vec3],
    /// Unit normals: each point is lit with its own. Without them, points
    /// are drawn unlit in their colour.
    pub normals: Option<&'a [Vec3]>,
    /// Colours (RGBA bytes; `value / 255` replaces ρ_a and ρ_d, or is the
    /// colour of an unlit point).
    pub colors: Option<&'a [[u8; 4]]>,
}

/// How big a splat is.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum PointSize {
    /// Its diameter in output pixels, the same for every point.
    Pixels(f32),
    /// Its radius in world units: perspective-correct, near points are bigger.
    World(f32),
}

/// Points per parallel chunk.
const CHUNK: usize = 1 << 15;
/// Points projected together, as arrays the compiler can vectorize, and
/// whose slots are prefetched together.
const BATCH_POINTS: usize = 64;
/// Splats up to this radius in samples get their rows prefetched.
const PREFETCH_RADIUS: f32 = 8.0;
/// No point.
const NONE: u32 = u32::MAX;

/// A projected splat: its centre in sample coordinates and radius in samples.
#[derive(Clone, Copy, Debug)]
struct Splat {
    x: f32,
    y: f32,
    r: f32,
}

/// Renders the points. The result is the same for any thread count.
///
/// # Errors
/// [`RenderError`] for an empty or oversized image, attributes of another
/// length than the positions, or a splat size that is not a positive number.
pub fn render_points(
    points: &RasterPoints<'_>,
    settings: &RenderSettings,
    size: PointSize,
) -> Result<(Image, Stats), RenderError> {
    check(points, settings, size)?;
    let t = web_time::Instant::now();
    let s = settings.samples;
    let (sw, sh) = (settings.width * s, settings.height * s);
    let aspect = sw as f32 / sh as f32;
    // Model first, then view and projection: a scan far from the origin
    // (georeferenced, z = 1e9) keeps its precision through the fit's
    // translation, which a product of the two matrices would mix into the
    // view's rotation.
    let vp = settings.camera.view_projection(aspect);
    let model = settings.model;
    // A world radius r at clip w covers r * k / w samples vertically: k is
    // the projection's y scale times half the sample rows, times the model's
    // scale (the fit is uniform).
    let p11 = settings.camera.projection_matrix(aspect).y_axis.y;
    let model_scale = settings.model.x_axis.xyz().length();
    let projector = Projector {
        model: model.to_cols_array(),
        vp: vp.to_cols_array(),
        width: sw as f32,
        height: sh as f32,
        radius: match size {
            PointSize::Pixels(d) => Radius::Samples(0.5 * d * s as f32),
            PointSize::World(r) => Radius::OverW(r * model_scale * p11 * 0.5 * sh as f32),
        },
    };
    let vertex_ms = t.elapsed().as_secs_f64() * 1000.0;

    let t = web_time::Instant::now();
    // One visibility key per sample (see `key_of`): the smallest wins, which
    // does not depend on the order points arrive in, so chunks draw straight
    // into the shared buffer and the bytes are the same for any thread count.
    let keys: Vec<AtomicU64> = (0..sw as usize * sh as usize)
        .into_par_iter()
        .map(|_| AtomicU64::new(u64::MAX))
        .collect();
    let bin_ms = t.elapsed().as_secs_f64() * 1000.0;

    let t = web_time::Instant::now();
    let binned: usize = points
        .positions
        .par_chunks(CHUNK)
        .enumerate()
        .map_init(Box::<Projected>::default, |batch, (c, chunk)| {
            let mut drawn = 0;
            for (b, points) in chunk.chunks(BATCH_POINTS).enumerate() {
                let first = (c * CHUNK + b * BATCH_POINTS) as u32;
                drawn += draw_batch(&projector, points, first, &keys, sw, sh, batch);
            }
            drawn
        })
        .sum();
    let raster_ms = t.elapsed().as_secs_f64() * 1000.0;

    let t = web_time::Instant::now();
    let edl = settings
        .edl
        .map(|e| EdlFrame::new(&e, &keys, settings, sw, sh, aspect));
    let image = shade(points, settings, &keys, sw, edl.as_ref());
    Ok((
        image,
        Stats {
            vertex_ms,
            bin_ms,
            raster_ms,
            shade_ms: t.elapsed().as_secs_f64() * 1000.0,
            shadow_ms: 0.0,
            binned,
        },
    ))
}

/// The splat's radius in samples.
#[derive(Clone, Copy)]
enum Radius {
    /// The same for every point.
    Samples(f32),
    /// This over the point's clip w (a radius in world units).
    OverW(f32),
}

/// What projecting a point needs: the model and view-projection matrices
/// (column-major), applied one after the other like `transform_point3`
/// and `Mat4 * Vec4`, in the same order of operations.
struct Projector {
    model: [f32; 16],
    vp: [f32; 16],
    width: f32,
    height: f32,
    radius: Radius,
}

/// One batch of projected points, as arrays.
struct Projected {
    x: [f32; BATCH_POINTS],
    y: [f32; BATCH_POINTS],
    z: [f32; BATCH_POINTS],
    r: [f32; BATCH_POINTS],
    ok: [bool; BATCH_POINTS],
    /// Single-sample splats: key and sample, prefetched.
    small: [(u64, usize); BATCH_POINTS],
    /// Bigger splats: key and place in the batch.
    big: [(u64, u8); BATCH_POINTS],
}

impl Default for Projected {
    fn default() -> Self {
        Self {
            x: [0.0; BATCH_POINTS],
            y: [0.0; BATCH_POINTS],
            z: [0.0; BATCH_POINTS],
            r: [0.0; BATCH_POINTS],
            ok: [false; BATCH_POINTS],
            small: [(0, 0); BATCH_POINTS],
            big: [(0, 0); BATCH_POINTS],
        }
    }
}

/// Projects a batch of points (first index `first`) and depth-tests their
/// splats into `keys`; returns how many were in view.
fn draw_batch(
    pr: &Projector,
    points: &[Vec3],
    first: u32,
    keys: &[AtomicU64],
    sw: u32,
    sh: u32,
    out: &mut Projected,
) -> usize {
    let m = &pr.model;
    let v = &pr.vp;
    // Straight-line arithmetic over arrays, without branches: a point
    // behind the eye, outside the depth range or off screen is masked.
    for (j, p) in points.iter().enumerate() {
        let wx = m[0] * p.x + m[4] * p.y + m[8] * p.z + m[12];
        let wy = m[1] * p.x + m[5] * p.y + m[9] * p.z + m[13];
        let wz = m[2] * p.x + m[6] * p.y + m[10] * p.z + m[14];
        let cx = v[0] * wx + v[4] * wy + v[8] * wz + v[12];
        let cy = v[1] * wx + v[5] * wy + v[9] * wz + v[13];
        let cz = v[2] * wx + v[6] * wy + v[10] * wz + v[14];
        let cw = v[3] * wx + v[7] * wy + v[11] * wz + v[15];
        let inv = 1.0 / cw;
        let x = (cx * inv + 1.0) * 0.5 * pr.width;
        let y = (1.0 - cy * inv) * 0.5 * pr.height;
        let r = match pr.radius {
            Radius::Samples(r) => r,
            Radius::OverW(k) => k / cw,
        };
        out.x[j] = x;
        out.y[j] = y;
        out.z[j] = cz * inv;
        out.r[j] = r;
        out.ok[j] = (cw > 0.0)
            & (cz >= 0.0)
            & (cz <= cw)
            & (x + r >= 0.0)
            & (y + r >= 0.0)
            & (x - r <= pr.width)
            & (y - r <= pr.height)
            & r.is_finite();
    }
    let mut drawn = 0;
    let (mut small, mut big) = (0, 0);
    for j in 0..points.len() {
        if !out.ok[j] {
            continue;
        }
        drawn += 1;
        let key = key_of(out.z[j], first + j as u32);
        let (x, y, r) = (out.x[j], out.y[j], out.r[j]);
        if r <= 0.5 {
            // It covers the one sample its centre falls in, if any.
            if x >= 0.0 && x < pr.width && y >= 0.0 && y < pr.height {
                let at = y as usize * sw as usize + x as usize;
                prefetch(&keys[at]);
                out.small[small] = (key, at);
                small += 1;
            }
            continue;
        }
        // A bigger splat: its rows' cache lines around the centre column
        // (a line holds eight samples) are asked for now, when it is small
        // enough for that to be most of its footprint.
        if r <= PREFETCH_RADIUS
            && let Some((lo, hi)) = rows(&Splat { x, y, r }, sh)
        {
            let col = (x.max(0.0) as usize).min(sw as usize - 1);
            for row in lo..=hi {
                prefetch(&keys[row as usize * sw as usize + col]);
            }
        }
        out.big[big] = (key, j as u8);
        big += 1;
    }
    for &(key, at) in &out.small[..small] {
        depth_test(&keys[at], key);
    }
    for &(key, j) in &out.big[..big] {
        let j = usize::from(j);
        let sp = Splat {
            x: out.x[j],
            y: out.y[j],
            r: out.r[j],
        };
        let Some((lo, hi)) = rows(&sp, sh) else {
            continue;
        };
        for y in lo..=hi {
            let (x0, x1) = columns(&sp, y, sw);
            let row = y as usize * sw as usize;
            for slot in &keys[row + x0 as usize..row + x1 as usize] {
                depth_test(slot, key);
            }
        }
    }
    drawn
}

/// A splat's visibility key: its depth above, its point index below, so
/// the smallest key is the nearest splat and, at equal depths, the lower
/// index. Depths are in [0, 1], where the bits of an `f32` order like its
/// value.
#[inline]
fn key_of(z: f32, i: u32) -> u64 {
    let z = if z > 0.0 { z.to_bits() } else { 0 };
    (u64::from(z) << 32) | u64::from(i)
}

/// Keeps the smaller key. A plain load first: most splats of a dense cloud
/// are hidden, and they never lock the cache line.
#[inline]
fn depth_test(slot: &AtomicU64, key: u64) {
    if key < slot.load(Ordering::Relaxed) {
        slot.fetch_min(key, Ordering::Relaxed);
    }
}

/// Asks for a slot's cache line ahead of its depth test. The one `unsafe`
/// of the rasterizer (see its measurement in the module's notes).
#[inline]
#[allow(unsafe_code)]
fn prefetch<T>(slot: &T) {
    #[cfg(target_arch = "x86_64")]
    // SAFETY: SSE is part of the x86-64 baseline, and a prefetch is a hint
    // that never faults or reads into the program; the address comes from a
    // live reference anyway.
    unsafe {
        std::arch::x86_64::_mm_prefetch::<{ std::arch::x86_64::_MM_HINT_T0 }>(
            std::ptr::from_ref(slot).cast(),
        );
    }
    #[cfg(not(target_arch = "x86_64"))]
    let _ = slot;
}

/// `x.floor()` without a libm call (the default x86-64 target has no
/// rounding instruction), for |x| below 2^31.
#[inline]
fn floor(x: f32) -> f32 {
    let t = x as i32 as f32;
    if t > x { t - 1.0 } else { t }
}

/// `x.ceil()`, as [`floor`].
#[inline]
fn ceil(x: f32) -> f32 {
    let t = x as i32 as f32;
    if t < x { t + 1.0 } else { t }
}

/// The sample rows whose centres a splat covers (inclusive), if any: those
/// within its radius, and always the row its centre falls in.
fn rows(sp: &Splat, sh: u32) -> Option<(u32, u32)> {
    let mut lo = ceil(sp.y - sp.r - 0.5);
    let mut hi = floor(sp.y + sp.r - 0.5);
    if sp.y >= 0.0 && sp.y < sh as f32 {
        lo = lo.min(floor(sp.y));
        hi = hi.max(floor(sp.y));
    }
    let (lo, hi) = (lo.max(0.0), hi.min(sh as f32 - 1.0));
    (lo <= hi).then_some((lo as u32, hi as u32))
}

/// The columns `[x0, x1)` of row `y` whose centres the splat covers.
fn columns(sp: &Splat, y: u32, sw: u32) -> (u32, u32) {
    let dy = y as f32 + 0.5 - sp.y;
    let half = (sp.r * sp.r - dy * dy).max(0.0).sqrt();
    let mut x0 = ceil(sp.x - half - 0.5).max(0.0);
    let mut x1 = floor(sp.x + half - 0.5).min(sw as f32 - 1.0) + 1.0;
    // The sample the centre falls in is always covered: a splat smaller than
    // a sample still shows.
    if y as f32 == floor(sp.y) && sp.x >= 0.0 && sp.x < sw as f32 {
        let own = floor(sp.x);
        x0 = x0.min(own);
        x1 = x1.max(own + 1.0);
    }
    if x1 <= x0 {
        return (0, 0);
    }
    (x0 as u32, x1 as u32)
}

/// Eye-dome lighting's inputs for one frame: every sample's log depth
/// (infinite where no point is drawn), the neighbour offsets and the scale.
struct EdlFrame {
    log_depths: Vec<f32>,
    size: (usize, usize),
    offsets: [[i32; 2]; 8],
    k: f32,
}

impl EdlFrame {
    fn new(
        e: &Edl,
        keys: &[AtomicU64],
        settings: &RenderSettings,
        sw: u32,
        sh: u32,
        aspect: f32,
    ) -> EdlFrame {
        let terms = edl::depth_terms(&settings.camera.projection_matrix(aspect));
        let log_depths = keys
            .par_iter()
            .map(|k| {
                let key = k.load(Ordering::Relaxed);
                if key as u32 == NONE {
                    f32::INFINITY
                } else {
                    edl::log_depth(f32::from_bits((key >> 32) as u32), terms)
                }
            })
            .collect();
        EdlFrame {
            log_depths,
            size: (sw as usize, sh as usize),
            offsets: edl::offsets(e.radius * settings.samples as f32),
            k: EDL_SCALE * e.strength,
        }
    }

    /// Darkens the covered samples of sample row `y`.
    fn apply(&self, y: usize, samples: &mut [Vec3]) {
        let row = &self.log_depths[y * self.size.0..][..self.size.0];
        for (x, (c, d)) in samples.iter_mut().zip(row).enumerate() {
            if d.is_finite() {
                *c *= edl::shade_at(&self.log_depths, self.size, (x, y), &self.offsets, self.k);
            }
        }
    }
}

/// Shades every covered sample with its point and resolves the image.
fn shade(
    points: &RasterPoints<'_>,
    settings: &RenderSettings,
    keys: &[AtomicU64],
    sw: u32,
    edl: Option<&EdlFrame>,
) -> Image {
    let (w, h, s) = (settings.width, settings.height, settings.samples);
    let use_colors = settings.vertex_colors && points.colors.is_some();
    let shader = crate::shade::batch_shader(settings, use_colors);
    let normal_matrix = settings.normal_matrix();
    let back = settings.camera.backward();
    let color_of = |i: usize| -> Vec3 {
        match points.colors.filter(|_| use_colors) {
            Some(c) => unit_color(c[i]),
            None => settings.material.diffuse,
        }
    };
    let inv_gamma = settings.inverse_gamma();
    let scale = 1.0 / (s * s) as f32;
    let mut rgba = vec![0u8; w as usize * h as usize * 4];
    rgba.par_chunks_mut(w as usize * 4)
        .enumerate()
        .for_each_init(
            || {
                (
                    vec![Vec3::ZERO; w as usize],
                    vec![Vec3::ZERO; sw as usize],
                    Box::new(Batch::default()),
                    [0u32; BATCH],
                )
            },
            |(acc, samples, batch, slots), (y, row)| {
                acc.fill(Vec3::ZERO);
                for sy in 0..s {
                    let ys = y as u32 * s + sy;
                    let line = &keys[ys as usize * sw as usize..][..sw as usize];
                    // The row's points are anywhere in the arrays: ask for
                    // their attributes before the loop that reads them.
                    for key in line {
                        let i = key.load(Ordering::Relaxed) as u32 as usize;
                        if i != NONE as usize {
                            if let Some(c) = points.colors.filter(|_| use_colors) {
                                prefetch(&c[i]);
                            }
                            if let Some(n) = points.normals {
                                prefetch(&n[i]);
                                prefetch(&points.positions[i]);
                            }
                        }
                    }
                    batch.len = 0;
                    for (xs, key) in line.iter().enumerate() {
                        let id = key.load(Ordering::Relaxed) as u32;
                        if id == NONE {
                            samples[xs] = settings.background;
                            continue;
                        }
                        let i = id as usize;
                        let Some(normals) = points.normals else {
                            samples[xs] = color_of(i).clamp(Vec3::ZERO, Vec3::ONE);
                            continue;
                        };
                        let p = settings.model.transform_point3(points.positions[i]);
                        let mut n = normal_matrix * normals[i];
                        if settings.two_sided
                            && n.dot(settings.camera.view_vector_with(p, back)) < 0.0
                        {
                            n = -n;
                        }
                        slots[batch.len] = xs as u32;
                        batch.push(p, n, color_of(i));
                        if batch.len == BATCH {
                            flush(&shader, batch, slots, samples, 0);
                        }
                    }
                    if batch.len > 0 {
                        flush(&shader, batch, slots, samples, 0);
                    }
                    if let Some(e) = edl {
                        e.apply(ys as usize, samples);
                    }
                    for (x, a) in acc.iter_mut().enumerate() {
                        for k in 0..s as usize {
                            *a += samples[x * s as usize + k];
                        }
                    }
                }
                encode_row(acc, scale, inv_gamma, row);
            },
        );
    Image {
        width: w,
        height: h,
        rgba,
    }
}

fn check(
    points: &RasterPoints<'_>,
    settings: &RenderSettings,
    size: PointSize,
) -> Result<(), RenderError> {
    settings.check_size()?;
    let n = points.positions.len();
    if n >= NONE as usize {
        return Err(RenderError::Mesh("too many points".into()));
    }
    for (what, len) in [
        ("normals", points.normals.map(<[_]>::len)),
        ("colors", points.colors.map(<[_]>::len)),
    ] {
        if let Some(len) = len
            && len != n
        {
            return Err(RenderError::Mesh(format!("{len} {what}, expected {n}")));
        }
    }
    let ok = match size {
        PointSize::Pixels(d) => d > 0.0 && d <= 1024.0,
        PointSize::World(r) => r > 0.0 && r.is_finite(),
    };
    if !ok {
        return Err(RenderError::Mesh(format!(
            "point size {size:?}: must be a positive number (pixels: at most 1024)"
        )));
    }
    if let Some(e) = settings.edl
        && !(e.strength > 0.0 && e.strength.is_finite() && e.radius > 0.0 && e.radius <= 64.0)
    {
        return Err(RenderError::Mesh(format!(
            "eye-dome lighting {e:?}: the strength must be a positive number, the radius 0 to 64 pixels"
        )));
    }
    Ok(())
}
