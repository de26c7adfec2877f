//! Point clouds: every point a round, depth-tested splat, lit by the
//! lecture's equation at the point with its normal (the same
//! [`BatchShader`] as meshes), or drawn unlit in its colour when it has no
//! normal.
//!
//! 1. **Project** (all cores): each point to sample coordinates, its depth
//!    in [0, 1] and its splat radius in samples. Points behind the eye or
//!    outside the depth range are dropped.
//! 2. **Bin** (all cores): each chunk of points lists, per band of rows, the
//!    points whose splat reaches it; a band reads the chunks in order.
//! 3. **Visibility** (one thread per band): a sample takes the nearest splat
//!    that covers its centre; equal depths keep the lower point index. So the
//!    result does not depend on the order bands or chunks run in, and the
//!    bytes are the same for any thread count.
//! 4. **Shading and resolve** (one thread per row): each covered sample is
//!    shaded with its point's position, normal and colour, supersamples are
//!    averaged and encoded like a mesh's ([`encode_row`]).

use glam::{Vec3, Vec4Swizzles};
use meshlight_shading::{BATCH, Batch};
use rayon::prelude::*;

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

/// Rows of samples per band.
const BAND: u32 = 32;
/// Points per binning chunk.
const CHUNK: usize = 1 << 15;
/// No point.
const NONE: u32 = u32::MAX;

/// A projected point: its centre in sample coordinates, radius in samples, depth.
#[derive(Clone, Copy, Debug)]
struct Splat {
    x: f32,
    y: f32,
    r: f32,
    z: f32,
}

/// One chunk's binned splats: per band `b`, the entries
/// `flat[starts[b]..starts[b + 1]]` (point index and splat), in point order.
type ChunkBins = (Vec<u32>, Vec<(u32, Splat)>);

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
    let t = std::time::Instant::now();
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
    let radius = |w: f32| match size {
        PointSize::Pixels(d) => 0.5 * d * s as f32,
        PointSize::World(r) => r * model_scale * p11 * 0.5 * sh as f32 / w,
    };
    // Projecting is cheaper than storing: the binning pass projects each
    // point, and the band that draws it projects it again.
    let project = |p: Vec3| -> Option<Splat> {
        let c = vp * model.transform_point3(p).extend(1.0);
        if c.w <= 0.0 || c.z < 0.0 || c.z > c.w {
            return None;
        }
        let inv = 1.0 / c.w;
        let splat = Splat {
            x: (c.x * inv + 1.0) * 0.5 * sw as f32,
            y: (1.0 - c.y * inv) * 0.5 * sh as f32,
            r: radius(c.w),
            z: c.z * inv,
        };
        let inside = splat.x + splat.r >= 0.0
            && splat.y + splat.r >= 0.0
            && splat.x - splat.r <= sw as f32
            && splat.y - splat.r <= sh as f32;
        (inside && splat.r.is_finite()).then_some(splat)
    };
    let vertex_ms = t.elapsed().as_secs_f64() * 1000.0;

    let t = std::time::Instant::now();
    let bands = sh.div_ceil(BAND) as usize;
    // Each band's entries hold the projected splat itself, so a band reads
    // its points in one sweep instead of fetching positions from all over.
    // Per chunk: project once into a scratch list, count per band, then
    // place each entry in one flat buffer (no growing vectors).
    let bins: Vec<ChunkBins> = points
        .positions
        .par_chunks(CHUNK)
        .enumerate()
        .map_init(
            Vec::new,
            |scratch: &mut Vec<(u32, Splat, u32, u32)>, (c, chunk)| {
                scratch.clear();
                let mut starts = vec![0u32; bands + 1];
                for (k, p) in chunk.iter().enumerate() {
                    let Some(sp) = project(*p) else { continue };
                    let Some((lo, hi)) = rows(&sp, sh) else {
                        continue;
                    };
                    let (b0, b1) = (lo / BAND, hi / BAND);
                    for b in b0..=b1 {
                        starts[b as usize + 1] += 1;
                    }
                    scratch.push(((c * CHUNK + k) as u32, sp, b0, b1));
                }
                for b in 0..bands {
                    starts[b + 1] += starts[b];
                }
                let mut fill = starts.clone();
                let dummy = (
                    0,
                    Splat {
                        x: 0.0,
                        y: 0.0,
                        r: 0.0,
                        z: 0.0,
                    },
                );
                let mut flat = vec![dummy; starts[bands] as usize];
                for &(i, sp, b0, b1) in scratch.iter() {
                    for b in b0..=b1 {
                        flat[fill[b as usize] as usize] = (i, sp);
                        fill[b as usize] += 1;
                    }
                }
                (starts, flat)
            },
        )
        .collect();
    let binned = bins.iter().map(|b| b.1.len()).sum();
    let bin_ms = t.elapsed().as_secs_f64() * 1000.0;

    let t = std::time::Instant::now();
    let mut ids = vec![NONE; sw as usize * sh as usize];
    let mut depth = vec![f32::INFINITY; sw as usize * sh as usize];
    ids.par_chunks_mut(sw as usize * BAND as usize)
        .zip(depth.par_chunks_mut(sw as usize * BAND as usize))
        .enumerate()
        .for_each(|(b, (ids, depth))| {
            let y0 = b as u32 * BAND;
            let y1 = (y0 + BAND).min(sh);
            for chunk in &bins {
                let (starts, flat) = chunk;
                for &(i, sp) in &flat[starts[b] as usize..starts[b + 1] as usize] {
                    let Some((lo, hi)) = rows(&sp, sh) else {
                        continue;
                    };
                    let (lo, hi) = (lo.max(y0), hi.min(y1 - 1));
                    for y in lo..=hi {
                        let (x0, x1) = columns(&sp, y, sw);
                        let row = (y - y0) as usize * sw as usize;
                        for x in x0..x1 {
                            let k = row + x as usize;
                            if sp.z < depth[k] || (sp.z == depth[k] && i < ids[k]) {
                                depth[k] = sp.z;
                                ids[k] = i;
                            }
                        }
                    }
                }
            }
        });
    let raster_ms = t.elapsed().as_secs_f64() * 1000.0;

    let t = std::time::Instant::now();
    let image = shade(points, settings, &ids, sw);
    Ok((
        image,
        Stats {
            vertex_ms,
            bin_ms,
            raster_ms,
            shade_ms: t.elapsed().as_secs_f64() * 1000.0,
            binned,
        },
    ))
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

/// Shades every covered sample with its point and resolves the image.
fn shade(points: &RasterPoints<'_>, settings: &RenderSettings, ids: &[u32], sw: u32) -> Image {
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
                    let line = &ids[ys as usize * sw as usize..][..sw as usize];
                    batch.len = 0;
                    for (xs, &id) in line.iter().enumerate() {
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
    Ok(())
}
