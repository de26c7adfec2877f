//! Vertex transform, clipping, binning and the visibility pass.

use std::sync::atomic::{AtomicU32, Ordering};
use web_time::Instant;

use glam::{Mat4, Vec3, Vec4};
use rayon::prelude::*;
use wide::{f32x4, f32x8, i32x4};

/// Sub-pixel precision of the fixed-point grid that triangles are snapped to.
pub const SUBPIXEL_BITS: u32 = 8;
const SUB: i64 = 1 << SUBPIXEL_BITS;
const HALF: i64 = SUB / 2;

/// Marks a bin entry whose triangle must be clipped before it is rasterized.
pub(crate) const CLIPPED: u32 = 1 << 31;
/// Marks a triangle seen from behind (clockwise in NDC), in bins and in the ids.
pub(crate) const BACK: u32 = 1 << 30;
/// The triangle number in a bin entry or id.
pub(crate) const ID_MASK: u32 = BACK - 1;
/// No triangle covers the sample.
pub(crate) const EMPTY: u32 = u32::MAX;
/// Rows per band: the unit of parallel rasterization.
const BAND: u32 = 32;
/// Triangles per binning chunk (fixed, so bins do not depend on the thread count).
const CHUNK: usize = 1 << 14;
/// The guard band, in NDC units: triangles within `|x|, |y| <= GUARD * w` are
/// rasterized directly; bigger ones are clipped to it first.
const GUARD: f32 = 4.0;

/// Which triangle each sample sees, and the transform to clip space.
#[derive(Debug, Clone)]
pub struct Visibility {
    /// Samples per row.
    pub width: u32,
    /// Rows of samples.
    pub height: u32,
    /// Per sample (row-major, top row first): the visible triangle, with bit 30
    /// set when it is seen from behind, or `u32::MAX` for none.
    pub ids: Vec<u32>,
    /// Per sample: its depth in [0, 1] (1 where empty).
    pub depth: Vec<f32>,
    /// Object space to clip space: a vertex's clip-space position is
    /// `mvp * p.extend(1)` (recomputed where needed rather than stored for
    /// every vertex).
    pub mvp: Mat4,
    /// How long the stages took.
    pub stats: Stats,
}

/// Where a render's time went, and how much work it did.
#[derive(Debug, Clone, Copy, Default, PartialEq)]
pub struct Stats {
    /// Transforming the vertices, ms.
    pub vertex_ms: f64,
    /// Triangle setup, clipping and binning, ms.
    pub bin_ms: f64,
    /// The visibility pass, ms.
    pub raster_ms: f64,
    /// Shading and resolving, ms.
    pub shade_ms: f64,
    /// Drawing the shadow maps, ms. Without a shadowed point light, a
    /// mesh's maps are drawn beside the vertex, binning and visibility
    /// stages, so this time overlaps theirs (each its own wall-clock time,
    /// the two sharing the cores).
    pub shadow_ms: f64,
    /// Bin entries (triangles that cover a pixel centre, once per band they touch).
    pub binned: usize,
}

fn ms(t: Instant) -> f64 {
    t.elapsed().as_secs_f64() * 1000.0
}

impl Visibility {
    /// The triangle seen at sample (x, y), if any.
    #[must_use]
    pub fn triangle_at(&self, x: u32, y: u32) -> Option<u32> {
        let id = self.ids[y as usize * self.width as usize + x as usize];
        (id != EMPTY).then_some(id & ID_MASK)
    }
}

/// A triangle snapped to the grid, ordered so its area is positive.
struct Setup {
    x: [i64; 3],
    y: [i64; 3],
    z: [f32; 3],
    area: i64,
}

/// A vertex in screen space: fixed-point x, y (y down) and NDC depth.
#[inline]
fn project(c: Vec4, w: f32, h: f32) -> (i64, i64, f32) {
    let inv = 1.0 / c.w;
    let (nx, ny, nz) = (c.x * inv, c.y * inv, c.z * inv);
    let sx = (nx * 0.5 + 0.5) * w;
    let sy = (0.5 - ny * 0.5) * h;
    (round(sx * SUB as f32), round(sy * SUB as f32), nz)
}

/// Rounds half away from zero, like `f32::round`, without a library call
/// (the guard band keeps values far inside the i64 range).
#[inline]
fn round(v: f32) -> i64 {
    (v + 0.5f32.copysign(v)) as i64
}

/// Whether a clip-space vertex can be rasterized without clipping.
#[inline]
fn inside(c: Vec4) -> bool {
    c.z >= 0.0 && c.w > 0.0 && c.x.abs() <= GUARD * c.w && c.y.abs() <= GUARD * c.w
}

/// Twice the signed screen area (y down): negative for counter-clockwise in NDC.
#[inline]
fn area2(x: &[i64; 3], y: &[i64; 3]) -> i64 {
    (x[1] - x[0]) * (y[2] - y[0]) - (y[1] - y[0]) * (x[2] - x[0])
}

/// A vertex snapped to the grid once, in the vertex stage: fixed-point x, y
/// (y down) and NDC depth. `x == OUTSIDE` marks a vertex that needs clipping.
#[derive(Clone, Copy, Default)]
pub(crate) struct ScreenVertex {
    x: i32,
    y: i32,
    z: f32,
}

const OUTSIDE: i32 = i32::MIN;

/// Which of the clipping planes a vertex that needs clipping lies beyond (a
/// bit each: behind the near plane, then the four sides of the guard band).
/// A triangle whose three vertices share a bit lies wholly beyond that
/// plane and draws nothing: it is dropped without clipping (a cube map face
/// sees half the mesh behind it).
#[inline]
fn outcode(c: Vec4) -> i32 {
    i32::from(c.z < 0.0 || c.w <= 0.0)
        | i32::from(c.x > GUARD * c.w) << 1
        | i32::from(c.x < -GUARD * c.w) << 2
        | i32::from(c.y > GUARD * c.w) << 3
        | i32::from(c.y < -GUARD * c.w) << 4
}

/// Whether a triangle's three vertices all need clipping and lie beyond
/// the same clipping plane (their [`outcode`]s share a bit): it draws
/// nothing and is dropped without clipping.
#[inline]
fn beyond_one_plane(sv: &[ScreenVertex; 3]) -> bool {
    sv.iter().all(|v| v.x == OUTSIDE) && sv[0].y & sv[1].y & sv[2].y != 0
}

#[inline]
fn screen_vertex(c: Vec4, w: f32, h: f32) -> ScreenVertex {
    if !inside(c) {
        return ScreenVertex {
            x: OUTSIDE,
            y: outcode(c),
            z: 0.0,
        };
    }
    let (x, y, z) = project(c, w, h);
    // The guard band keeps |x|, |y| below 2^25.
    ScreenVertex {
        x: x as i32,
        y: y as i32,
        z,
    }
}

/// `f` of each of three values, as `a.map(f)`, evaluated one by one. In the
/// per-triangle loops `[T; 3]::map` compiled to a call that assembled the
/// array on the stack and copied it out, the copy's load waiting on the
/// narrower stores before it (a failed store-to-load forward): 15% of a
/// directional shadow map's time on the 7.2M torus.
#[inline(always)]
pub(crate) fn each3<T: Copy, U>(a: [T; 3], mut f: impl FnMut(T) -> U) -> [U; 3] {
    [f(a[0]), f(a[1]), f(a[2])]
}

/// Triangle `t`'s three snapped vertices.
#[inline(always)]
fn gather(screen: &[ScreenVertex], t: &[u32; 3]) -> [ScreenVertex; 3] {
    each3(*t, |i| screen[i as usize])
}

/// Snapped vertices, eight to an entry (the last one padded), so the vertex
/// stage writes them without filling the buffer first; read as one slice
/// (`as_flattened`).
pub(crate) type Screen = Vec<[ScreenVertex; LANES]>;

/// The vertices of one entry of [`Screen`].
const LANES: usize = 8;

/// Every vertex taken to clip space by `mvp` and snapped, on all cores,
/// into `screen` (its memory reused: a shadow map drawn after the image
/// takes the image's, already paged in), eight at a time in SIMD lanes as
/// [`screen_vertices8`] gives them.
fn screen_vertices_into(positions: &[Vec3], mvp: Mat4, w: f32, h: f32, screen: &mut Screen) {
    positions
        .par_chunks(LANES)
        .with_min_len(1 << 11)
        .map(|p| match <&[Vec3; LANES]>::try_from(p) {
            Ok(p) => screen_vertices8(p, &mvp, w, h),
            // The last few vertices, padded.
            Err(_) => std::array::from_fn(|i| {
                p.get(i).map_or_else(ScreenVertex::default, |p| {
                    screen_vertex(mvp * p.extend(1.0), w, h)
                })
            }),
        })
        .collect_into_vec(screen);
}

/// [`screen_vertex`] of eight vertices taken to clip space by `mvp`, bit for
/// bit: the same products and sums in the same order (glam's `Mat4 * Vec4`:
/// the columns times x, y and z, summed in that order, then the last
/// column, times w = 1), the same reciprocal, scaling and rounding (half
/// away from zero, then truncated; a snapped coordinate is far inside the
/// i32 range). A vertex that needs clipping, or whose coordinates are not
/// finite, is given by [`screen_vertex`] itself.
#[inline(always)]
fn screen_vertices8(p: &[Vec3; LANES], mvp: &Mat4, w: f32, h: f32) -> [ScreenVertex; LANES] {
    let splat = f32x8::splat;
    let (x, y, z) = (
        f32x8::from(p.map(|v| v.x)),
        f32x8::from(p.map(|v| v.y)),
        f32x8::from(p.map(|v| v.z)),
    );
    let row = |k: usize| {
        ((splat(mvp.x_axis[k]) * x + splat(mvp.y_axis[k]) * y) + splat(mvp.z_axis[k]) * z)
            + splat(mvp.w_axis[k])
    };
    let (cx, cy, cz, cw) = (row(0), row(1), row(2), row(3));
    let guard = splat(GUARD) * cw;
    let inside = cz.simd_ge(f32x8::ZERO)
        & cw.simd_gt(f32x8::ZERO)
        & cx.abs().simd_le(guard)
        & cy.abs().simd_le(guard);
    let inv = f32x8::ONE / cw;
    let (nx, ny, nz) = (cx * inv, cy * inv, cz * inv);
    let half = splat(0.5);
    let sx = (nx * half + half) * splat(w);
    let sy = (half - ny * half) * splat(h);
    // round(): v + 0.5 with v's sign, to be truncated. A lane whose value
    // is not finite (a vertex at infinity can pass the clip tests) goes to
    // the scalar path, whose casts saturate.
    let round = |v: f32x8| {
        let v = v * splat(SUB as f32);
        v + (half | (v & splat(-0.0)))
    };
    let (rx, ry) = (round(sx), round(sy));
    let limit = splat(2_147_483_520.0);
    let inside = inside & rx.abs().simd_lt(limit) & ry.abs().simd_lt(limit);
    let (sx, sy) = (
        rx.fast_trunc_int().to_array(),
        ry.fast_trunc_int().to_array(),
    );
    let (inside, nz) = (inside.to_bitmask(), nz.to_array());
    std::array::from_fn(|i| {
        if inside & (1 << i) != 0 {
            ScreenVertex {
                x: sx[i],
                y: sy[i],
                z: nz[i],
            }
        } else {
            screen_vertex(*mvp * p[i].extend(1.0), w, h)
        }
    })
}

/// [`setup`] from vertices snapped in the vertex stage (all inside).
#[inline]
fn setup_snapped(v: [ScreenVertex; 3]) -> Option<(Setup, bool)> {
    orient(
        v.map(|v| i64::from(v.x)),
        v.map(|v| i64::from(v.y)),
        v.map(|v| v.z),
    )
}

/// Snaps three clip-space vertices; `None` for zero area. `front` is whether
/// they are counter-clockwise in NDC (y up).
#[inline]
fn setup(c: [Vec4; 3], w: f32, h: f32) -> Option<(Setup, bool)> {
    let p = c.map(|c| project(c, w, h));
    orient(p.map(|p| p.0), p.map(|p| p.1), p.map(|p| p.2))
}

/// Orders snapped vertices so the area is positive (swapping the last two of
/// a counter-clockwise triangle, which is the front); `None` for zero area.
#[inline]
fn orient(mut x: [i64; 3], mut y: [i64; 3], mut z: [f32; 3]) -> Option<(Setup, bool)> {
    let a = area2(&x, &y);
    if a == 0 {
        return None;
    }
    let front = a < 0;
    if front {
        x.swap(1, 2);
        y.swap(1, 2);
        z.swap(1, 2);
    }
    Some((
        Setup {
            x,
            y,
            z,
            area: a.abs(),
        },
        front,
    ))
}

/// The pixel rows and columns whose centres the snapped box covers, clamped to
/// the image; `None` when there are none.
#[inline]
fn pixel_box(x: &[i64], y: &[i64], w: u32, h: u32) -> Option<(u32, u32, u32, u32)> {
    let (x0, x1, y0, y1) = match (x, y) {
        // A triangle: two comparisons per bound (the loop from i64::MAX
        // below takes three).
        (&[a, b, c], &[d, e, f]) => (
            a.min(b).min(c),
            a.max(b).max(c),
            d.min(e).min(f),
            d.max(e).max(f),
        ),
        _ => {
            let (mut x0, mut x1, mut y0, mut y1) = (i64::MAX, i64::MIN, i64::MAX, i64::MIN);
            for (&xi, &yi) in x.iter().zip(y) {
                x0 = x0.min(xi);
                x1 = x1.max(xi);
                y0 = y0.min(yi);
                y1 = y1.max(yi);
            }
            (x0, x1, y0, y1)
        }
    };
    // Pixel i's centre is at i * SUB + HALF.
    let first = |v: i64| (v - HALF + SUB - 1).div_euclid(SUB);
    let last = |v: i64| (v - HALF).div_euclid(SUB);
    let (px0, px1) = (first(x0).max(0), last(x1).min(i64::from(w) - 1));
    let (py0, py1) = (first(y0).max(0), last(y1).min(i64::from(h) - 1));
    (px0 <= px1 && py0 <= py1).then_some((px0 as u32, px1 as u32, py0 as u32, py1 as u32))
}

/// The 2D-homogeneous determinant of a triangle's (x, y, w): positive when it
/// is counter-clockwise in NDC, valid even with vertices behind the eye.
#[inline]
pub(crate) fn facing_det(c: [Vec4; 3]) -> f64 {
    let v = c.map(|c| glam::DVec3::new(f64::from(c.x), f64::from(c.y), f64::from(c.w)));
    v[0].dot(v[1].cross(v[2]))
}

/// Clips a triangle to the near plane and the guard band (Sutherland-Hodgman
/// in clip space). Returns the convex polygon's vertex count (0 when nothing
/// is left).
fn clip_polygon(c: [Vec4; 3], out: &mut [Vec4; 9]) -> usize {
    let planes: [fn(Vec4) -> f32; 5] = [
        |v| v.z,
        |v| GUARD * v.w - v.x,
        |v| GUARD * v.w + v.x,
        |v| GUARD * v.w - v.y,
        |v| GUARD * v.w + v.y,
    ];
    let mut buf = [Vec4::ZERO; 9];
    out[..3].copy_from_slice(&c);
    let mut n = 3;
    for plane in planes {
        let mut m = 0;
        for i in 0..n {
            let (a, b) = (out[i], out[(i + 1) % n]);
            let (da, db) = (plane(a), plane(b));
            if da >= 0.0 {
                buf[m] = a;
                m += 1;
            }
            if (da >= 0.0) != (db >= 0.0) {
                let t = da / (da - db);
                buf[m] = a + (b - a) * t;
                m += 1;
            }
        }
        out[..m].copy_from_slice(&buf[..m]);
        n = m;
        if n < 3 {
            return 0;
        }
    }
    n
}

/// A snapped triangle's edge functions over the samples it may cover in a
/// band: what [`raster_triangle`] and [`depth_triangle`] step through.
struct EdgeSetup {
    /// The samples' box (columns, then rows of the image, within the band).
    px0: u32,
    px1: u32,
    py0: u32,
    py1: u32,
    /// Per edge: the change per grid unit to the right and down, the value
    /// at the box's first sample (with the bias), and the bias.
    a: [i64; 3],
    b: [i64; 3],
    row: [i64; 3],
    bias: [i64; 3],
    /// The depth weights: vertex 0 is opposite edge 1, vertex 1 opposite
    /// edge 2, vertex 2 opposite edge 0 (each over the area).
    z: [f32; 3],
}

/// The samples of `s` in rows `band.0..band.1` (columns `px0..=px1`, rows
/// `py0..=py1`); `None` when its box holds no sample centre there.
#[inline(always)]
fn sample_box(s: &Setup, w: u32, h: u32, band: (u32, u32)) -> Option<(u32, u32, u32, u32)> {
    let (px0, px1, py0, py1) = pixel_box(&s.x, &s.y, w, h)?;
    let (py0, py1) = (py0.max(band.0), py1.min(band.1 - 1));
    (py0 <= py1).then_some((px0, px1, py0, py1))
}

/// Whether edge `k` of `s` (from vertex `k` to the next) is a top or a left
/// edge, whose samples belong to the triangle (the fill rule).
#[inline(always)]
fn top_left(s: &Setup, k: usize) -> bool {
    let j = if k == 2 { 0 } else { k + 1 };
    let (dx, dy) = (s.x[j] - s.x[k], s.y[j] - s.y[k]);
    (dy == 0 && dx > 0) || dy < 0
}

/// A triangle whose box holds one sample centre, `(px, py)`: its depth there
/// when it covers it, `None` otherwise. The same edge functions, fill rule
/// and depth arithmetic as the loop of [`raster_triangle`], so the same
/// result, without setting up the steps (most triangles of a big mesh have
/// such a box). The fill rule is only asked about an edge through the
/// sample, which is rare.
#[inline(always)]
fn one_sample(s: &Setup, px: u32, py: u32) -> Option<f32> {
    covered(s, edge_values(s, px, py))
}

/// The three edge functions of `s` at sample `(px, py)`'s centre, without
/// the fill rule's bias.
#[inline(always)]
fn edge_values(s: &Setup, px: u32, py: u32) -> [i64; 3] {
    let (sx, sy) = (i64::from(px) * SUB + HALF, i64::from(py) * SUB + HALF);
    let mut u = [0i64; 3];
    for (k, u) in u.iter_mut().enumerate() {
        let j = if k == 2 { 0 } else { k + 1 };
        *u = (s.y[k] - s.y[j]) * (sx - s.x[k]) + (s.x[j] - s.x[k]) * (sy - s.y[k]);
    }
    u
}

/// The depth of `s` at a sample whose edge functions are `u`, when the
/// sample is the triangle's (inside, or on a top or left edge).
#[inline(always)]
fn covered(s: &Setup, u: [i64; 3]) -> Option<f32> {
    if (u[0] | u[1] | u[2]) < 0 {
        return None;
    }
    if (u[0] == 0 && !top_left(s, 0))
        || (u[1] == 0 && !top_left(s, 1))
        || (u[2] == 0 && !top_left(s, 2))
    {
        return None;
    }
    let inv_area = 1.0 / s.area as f32;
    let (z0, z1, z2) = (s.z[0] * inv_area, s.z[1] * inv_area, s.z[2] * inv_area);
    Some(u[1] as f32 * z0 + u[2] as f32 * z1 + u[0] as f32 * z2)
}

/// A triangle whose box holds two sample centres, `(px0, py0)` and the next
/// one to the right (`wide`) or below: its depth at each, as
/// [`one_sample`]'s, the second sample's edge functions one step on from
/// the first's.
#[inline(always)]
fn two_samples(s: &Setup, px: u32, py: u32, wide: bool) -> [Option<f32>; 2] {
    let u = edge_values(s, px, py);
    let mut v = u;
    for (k, v) in v.iter_mut().enumerate() {
        let j = if k == 2 { 0 } else { k + 1 };
        *v += if wide {
            (s.y[k] - s.y[j]) * SUB
        } else {
            (s.x[j] - s.x[k]) * SUB
        };
    }
    [covered(s, u), covered(s, v)]
}

/// Whether a sample box `(px0, px1, py0, py1)` holds two samples side by
/// side or one above the other: `Some(wide)`.
#[inline(always)]
fn pair(bx: (u32, u32, u32, u32)) -> Option<bool> {
    match (bx.1 - bx.0, bx.3 - bx.2) {
        (1, 0) => Some(true),
        (0, 1) => Some(false),
        _ => None,
    }
}

/// Draws `s` when its sample box `bx` holds one sample, or two side by side
/// or one above the other, through `land(offset, depth)` with the offset
/// from the box's first sample (`row` apart from one row to the next), and
/// says whether it did; a bigger box is left to the loop.
#[inline(always)]
fn few_samples(
    s: &Setup,
    bx: (u32, u32, u32, u32),
    row: usize,
    mut land: impl FnMut(usize, f32),
) -> bool {
    if bx.0 == bx.1 && bx.2 == bx.3 {
        if let Some(z) = one_sample(s, bx.0, bx.2) {
            land(0, z);
        }
        return true;
    }
    let Some(wide) = pair(bx) else {
        return false;
    };
    let [a, b] = two_samples(s, bx.0, bx.2, wide);
    if let Some(z) = a {
        land(0, z);
    }
    if let Some(z) = b {
        land(if wide { 1 } else { row }, z);
    }
    true
}

/// The edge functions of `s` over its sample box `(px0, px1, py0, py1)`.
// Inlined into both rasterizers: most triangles of a big mesh cover a
// sample or two, and returning the set-up by value cost as much as
// computing it.
#[inline(always)]
fn edge_setup(s: &Setup, (px0, px1, py0, py1): (u32, u32, u32, u32)) -> EdgeSetup {
    // Edge k runs from vertex k to vertex k+1; E >= 0 inside. On an edge, a
    // sample belongs to the triangle only for a top or left edge (bias 0);
    // other edges need E > 0 (bias -1).
    let mut a = [0i64; 3];
    let mut b = [0i64; 3];
    let mut row = [0i64; 3];
    let mut bias = [0i64; 3];
    let (sx0, sy0) = (i64::from(px0) * SUB + HALF, i64::from(py0) * SUB + HALF);
    for k in 0..3 {
        let j = (k + 1) % 3;
        let (dx, dy) = (s.x[j] - s.x[k], s.y[j] - s.y[k]);
        a[k] = -dy;
        b[k] = dx;
        bias[k] = if top_left(s, k) { 0 } else { -1 };
        row[k] = a[k] * (sx0 - s.x[k]) + b[k] * (sy0 - s.y[k]) + bias[k];
    }
    let inv_area = 1.0 / s.area as f32;
    EdgeSetup {
        px0,
        px1,
        py0,
        py1,
        a,
        b,
        row,
        bias,
        z: [s.z[0] * inv_area, s.z[1] * inv_area, s.z[2] * inv_area],
    }
}

/// [`raster_triangle`] for a depth map alone: the same samples and the same
/// depths, into a buffer shared by every thread, each sample keeping the
/// least depth by an atomic minimum on its bits (a depth in [0, 1] orders as
/// its bits do; a negative, above-1 or NaN depth has bits above 1's, so it
/// never lands).
#[inline(always)]
fn depth_triangle(s: &Setup, w: u32, h: u32, depth: &[AtomicU32], fast: bool) {
    let Some(bx) = sample_box(s, w, h, (0, h)) else {
        return;
    };
    let lower = |i: usize, z: f32| {
        let (bits, slot) = (z.to_bits(), &depth[i]);
        // Most samples are already nearer: a load is cheaper than the
        // read-modify-write.
        if bits < slot.load(Ordering::Relaxed) {
            slot.fetch_min(bits, Ordering::Relaxed);
        }
    };
    let first = bx.2 as usize * w as usize + bx.0 as usize;
    if fast && few_samples(s, bx, w as usize, |i, z| lower(first + i, z)) {
        return;
    }
    let t = edge_setup(s, bx);
    let [z0, z1, z2] = t.z;
    let mut row = t.row;
    let wu = w as usize;
    for py in t.py0..=t.py1 {
        let mut e = row;
        let base = py as usize * wu;
        for px in t.px0..=t.px1 {
            if (e[0] | e[1] | e[2]) >= 0 {
                let z = (e[1] - t.bias[1]) as f32 * z0
                    + (e[2] - t.bias[2]) as f32 * z1
                    + (e[0] - t.bias[0]) as f32 * z2;
                lower(base + px as usize, z);
            }
            for (e, a) in e.iter_mut().zip(t.a) {
                *e += a * SUB;
            }
        }
        for (r, b) in row.iter_mut().zip(t.b) {
            *r += b * SUB;
        }
    }
}

/// Rasterizes one snapped triangle into a band (rows `y0..y1` of the image,
/// stored from row `y0`), writing `id` where it is strictly nearer. When
/// `fast` (the tests turn it off to compare), a box of one sample goes
/// through [`one_sample`] and small triangles through [`lanes`]. Inlined
/// into the band loop, as the depth pass's [`depth_triangle`] is.
#[allow(clippy::too_many_arguments)]
#[inline(always)]
fn raster_triangle(
    s: &Setup,
    id: u32,
    w: u32,
    h: u32,
    band: (u32, u32),
    ids: &mut [u32],
    depth: &mut [f32],
    fast: bool,
) {
    let Some(bx) = sample_box(s, w, h, band) else {
        return;
    };
    let wu = w as usize;
    let first = (bx.2 - band.0) as usize * wu + bx.0 as usize;
    let mut land = |i: usize, z: f32| {
        if (z >= 0.0) & (z < depth[i]) {
            depth[i] = z;
            ids[i] = id;
        }
    };
    if fast && few_samples(s, bx, wu, |i, z| land(first + i, z)) {
        return;
    }
    let EdgeSetup {
        px0,
        px1,
        py0,
        py1,
        a,
        b,
        mut row,
        bias,
        z: [z0, z1, z2],
    } = edge_setup(s, bx);
    if fast && takes_lanes(s, px0, px1) {
        let edges = Edges {
            a: a.map(|v| v as i32),
            row: row.map(|v| v as i32),
            b: b.map(|v| v as i32),
            bias: bias.map(|v| v as i32),
            z: [z0, z1, z2],
        };
        lanes(
            &edges,
            id,
            wu,
            (px0, px1),
            (py0 - band.0, py1 - band.0),
            ids,
            depth,
        );
        return;
    }
    for py in py0..=py1 {
        let mut e = row;
        let base = (py - band.0) as usize * wu;
        for px in px0..=px1 {
            // One branch for the three tests (tiny triangles make it a coin
            // toss). The depth buffer starts at 1 and only goes down, so
            // `z < depth` also keeps z <= 1.
            let z = (e[1] - bias[1]) as f32 * z0
                + (e[2] - bias[2]) as f32 * z1
                + (e[0] - bias[0]) as f32 * z2;
            let i = base + px as usize;
            if ((e[0] | e[1] | e[2]) >= 0) & (z >= 0.0) & (z < depth[i]) {
                depth[i] = z;
                ids[i] = id;
            }
            for k in 0..3 {
                e[k] += a[k] * SUB;
            }
        }
        for k in 0..3 {
            row[k] += b[k] * SUB;
        }
    }
}

/// The least width of a sample box, less one, that [`lanes`] rasterizes:
/// for a box a sample or two wide (most triangles of a big mesh) the
/// scalar loop is cheaper than setting up the lanes.
const LANES_FROM: u32 = 2;

/// Whether [`raster_triangle`] gives `s`, whose sample box spans columns
/// `px0..=px1`, to [`lanes`]: a box at least `LANES_FROM + 1` samples wide,
/// of a triangle at most [`SMALL`] across.
#[inline]
fn takes_lanes(s: &Setup, px0: u32, px1: u32) -> bool {
    let extent = |v: &[i64; 3]| v[0].max(v[1]).max(v[2]) - v[0].min(v[1]).min(v[2]);
    px1 - px0 >= LANES_FROM && extent(&s.x) <= SMALL && extent(&s.y) <= SMALL
}

/// The largest side, in grid units, of a triangle that [`lanes`] rasterizes:
/// its edge functions stay far inside the i32 range (|a|, |b| and the
/// distances from the vertices are at most 2^14 + 4 pixels).
const SMALL: i64 = 64 * SUB;

/// A small triangle's edge functions in i32, for [`lanes`].
struct Edges {
    /// Per edge: the change per grid unit to the right and down (one sample
    /// is `SUB` units), the value at the box's first sample (with the bias),
    /// and the bias.
    a: [i32; 3],
    b: [i32; 3],
    row: [i32; 3],
    bias: [i32; 3],
    /// The depth weights, by edge order as in [`raster_triangle`].
    z: [f32; 3],
}

/// [`raster_triangle`]'s loop for a small triangle, four samples of a row at
/// a time (SIMD lanes): the same edge functions (exact integers), the same
/// depth arithmetic and the same strict test, so the same result.
fn lanes(
    t: &Edges,
    id: u32,
    w: usize,
    (px0, px1): (u32, u32),
    (r0, r1): (u32, u32),
    ids: &mut [u32],
    depth: &mut [f32],
) {
    let step = |k: usize| i32x4::splat(t.a[k] * SUB as i32);
    let (sx, by) = ([step(0), step(1), step(2)], t.b.map(|b| b * SUB as i32));
    // Four samples on, once per triangle (an i32 lane multiply is slow on SSE2).
    let sx4 = sx.map(|s| s * i32x4::splat(4));
    let offsets = i32x4::from([0, 1, 2, 3]);
    let first = |k: usize| i32x4::splat(t.row[k]) + offsets * sx[k];
    let mut row = [first(0), first(1), first(2)];
    let bias = t.bias.map(i32x4::splat);
    let z = t.z.map(f32x4::splat);
    let id4 = i32x4::splat(id as i32);
    let len = ids.len();
    for r in r0..=r1 {
        let mut e = row;
        let base = r as usize * w;
        let mut x = px0 as usize;
        while x <= px1 as usize {
            let i = base + x;
            // Lanes past the box's right side are outside the triangle, or
            // outside the image (the box is clamped to it): masked off.
            let inside = (e[0] | e[1] | e[2]).simd_gt(i32x4::splat(-1))
                & offsets.simd_lt(i32x4::splat((px1 as usize - x) as i32 + 1));
            let zs = f32x4::from_i32x4(e[1] - bias[1]) * z[0]
                + f32x4::from_i32x4(e[2] - bias[2]) * z[1]
                + f32x4::from_i32x4(e[0] - bias[0]) * z[2];
            if i + 4 <= len {
                let d = f32x4::from(<[f32; 4]>::try_from(&depth[i..i + 4]).unwrap_or_default());
                let old: [u32; 4] = ids[i..i + 4].try_into().unwrap_or_default();
                let win: i32x4 = bytemuck::cast(zs.simd_ge(f32x4::ZERO) & zs.simd_lt(d));
                let win = win & inside;
                let nd: f32x4 = bytemuck::cast(
                    win.select(bytemuck::cast(zs), bytemuck::cast::<f32x4, i32x4>(d)),
                );
                let ni = win.select(id4, bytemuck::cast(old));
                depth[i..i + 4].copy_from_slice(&nd.to_array());
                ids[i..i + 4].copy_from_slice(&bytemuck::cast::<i32x4, [u32; 4]>(ni));
            } else {
                // The band's last samples: lane by lane.
                let (inside, zs) = (inside.to_array(), zs.to_array());
                for j in 0..len - i {
                    if inside[j] != 0 && zs[j] >= 0.0 && zs[j] < depth[i + j] {
                        depth[i + j] = zs[j];
                        ids[i + j] = id;
                    }
                }
            }
            for k in 0..3 {
                e[k] += sx4[k];
            }
            x += 4;
        }
        for k in 0..3 {
            row[k] += i32x4::splat(by[k]);
        }
    }
}

/// Runs the vertex, binning and visibility stages for a `w` × `h` sample grid.
#[must_use]
pub fn visibility(
    positions: &[Vec3],
    indices: &[u32],
    mvp: Mat4,
    w: u32,
    h: u32,
    cull: bool,
) -> Visibility {
    visibility_into(positions, indices, mvp, w, h, cull, &mut Vec::new())
}

/// [`visibility`], its snapped vertices left in `screen` for a later pass
/// to reuse.
pub(crate) fn visibility_into(
    positions: &[Vec3],
    indices: &[u32],
    mvp: Mat4,
    w: u32,
    h: u32,
    cull: bool,
    screen: &mut Screen,
) -> Visibility {
    let t0 = Instant::now();
    let (wf, hf) = (w as f32, h as f32);
    screen_vertices_into(positions, mvp, wf, hf, screen);
    let screen = screen.as_flattened();
    let bands = h.div_ceil(BAND) as usize;
    let tris: &[[u32; 3]] = as_triangles(indices);
    // Clip space again for the few triangles that need clipping.
    let corners = |t: &[u32; 3]| each3(*t, |i| mvp * positions[i as usize].extend(1.0));
    let snapped = |t: &[u32; 3]| gather(screen, t);

    let vertex_ms = ms(t0);
    let t0 = Instant::now();
    // Setup and binning, per fixed chunk of triangles.
    let bins: Vec<Vec<Vec<u32>>> = tris
        .par_chunks(CHUNK)
        .enumerate()
        .map(|(k, chunk)| {
            let mut bins: Vec<Vec<u32>> = vec![Vec::new(); bands];
            let mut poly = [Vec4::ZERO; 9];
            for (i, t) in chunk.iter().enumerate() {
                let id = (k * CHUNK + i) as u32;
                let sv = snapped(t);
                let (py0, py1, flags) = if sv.iter().all(|v| v.x != OUTSIDE) {
                    let Some((s, front)) = setup_snapped(sv) else {
                        continue;
                    };
                    if cull && !front {
                        continue;
                    }
                    match pixel_box(&s.x, &s.y, w, h) {
                        Some((_, _, y0, y1)) => (y0, y1, if front { 0 } else { BACK }),
                        None => continue,
                    }
                } else {
                    if beyond_one_plane(&sv) {
                        continue;
                    }
                    let c = corners(t);
                    let front = facing_det(c) > 0.0;
                    if cull && !front {
                        continue;
                    }
                    let n = clip_polygon(c, &mut poly);
                    if n == 0 {
                        continue;
                    }
                    let mut xs = [0i64; 9];
                    let mut ys = [0i64; 9];
                    for j in 0..n {
                        let (x, y, _) = project(poly[j], wf, hf);
                        xs[j] = x;
                        ys[j] = y;
                    }
                    match pixel_box(&xs[..n], &ys[..n], w, h) {
                        Some((_, _, y0, y1)) => (y0, y1, CLIPPED | if front { 0 } else { BACK }),
                        None => continue,
                    }
                };
                let entry = id | flags;
                for band in (py0 / BAND)..=(py1 / BAND) {
                    bins[band as usize].push(entry);
                }
            }
            bins
        })
        .collect();

    let bin_ms = ms(t0);
    let binned = bins.iter().flatten().map(Vec::len).sum();
    let t0 = Instant::now();
    let n = w as usize * h as usize;
    // Zeroed by the allocator (untouched pages), then filled band by band on
    // the band's own thread, so the page faults are spread over the cores.
    let mut ids = vec![0u32; n];
    let mut depth = vec![0f32; n];
    let rows = BAND as usize * w as usize;
    ids.par_chunks_mut(rows)
        .zip(depth.par_chunks_mut(rows))
        .enumerate()
        .for_each(|(band, (ids, depth))| {
            ids.fill(EMPTY);
            depth.fill(1.0);
            let y0 = band as u32 * BAND;
            let span = (y0, (y0 + BAND).min(h));
            let mut poly = [Vec4::ZERO; 9];
            for chunk in &bins {
                for &entry in &chunk[band] {
                    let id = entry & !CLIPPED;
                    let t = &tris[(id & ID_MASK) as usize];
                    if entry & CLIPPED == 0 {
                        if let Some((s, _)) = setup_snapped(snapped(t)) {
                            raster_triangle(&s, id, w, h, span, ids, depth, true);
                        }
                        continue;
                    }
                    let c = corners(t);
                    let m = clip_polygon(c, &mut poly);
                    for j in 1..m.saturating_sub(1) {
                        if let Some((s, _)) = setup([poly[0], poly[j], poly[j + 1]], wf, hf) {
                            raster_triangle(&s, id, w, h, span, ids, depth, true);
                        }
                    }
                }
            }
        });
    let raster_ms = ms(t0);
    Visibility {
        width: w,
        height: h,
        ids,
        depth,
        mvp,
        stats: Stats {
            vertex_ms,
            bin_ms,
            raster_ms,
            shade_ms: 0.0,
            shadow_ms: 0.0,
            binned,
        },
    }
}

/// The depth buffer of [`visibility`] alone, bit for bit (each sample's
/// least depth in [0, 1] over the triangles that cover it, 1 where none
/// does), for a shadow map. The least depth does not depend on the order the
/// triangles come in, so there are no bins and no triangle ids: chunks of
/// triangles are set up, clipped and culled exactly as for [`visibility`]
/// and drawn straight into one shared buffer (an atomic minimum per sample), on all
/// cores.
#[must_use]
pub fn depth_map(
    positions: &[Vec3],
    indices: &[u32],
    mvp: Mat4,
    w: u32,
    h: u32,
    cull: bool,
) -> Vec<f32> {
    to_depths(depth_bits(
        positions,
        indices,
        mvp,
        w,
        h,
        cull,
        &mut Vec::new(),
    ))
}

/// Depths from their bits.
fn to_depths(bits: Vec<AtomicU32>) -> Vec<f32> {
    bits.into_par_iter()
        .with_min_len(1 << 16)
        .map(|d| f32::from_bits(d.into_inner()))
        .collect()
}

/// [`depth_map`] as each depth's bits, without the pass that turns them
/// into floats: a shadow map reads them where it looks (a relaxed atomic
/// load is a plain load).
pub(crate) fn depth_bits(
    positions: &[Vec3],
    indices: &[u32],
    mvp: Mat4,
    w: u32,
    h: u32,
    cull: bool,
    screen: &mut Screen,
) -> Vec<AtomicU32> {
    let target = DepthTarget::new(mvp, w, h);
    screen_vertices_into(positions, mvp, target.wf, target.hf, screen);
    let screen = screen.as_flattened();
    as_triangles(indices).par_chunks(CHUNK).for_each(|chunk| {
        let mut poly = [Vec4::ZERO; 9];
        for t in chunk {
            target.draw(positions, t, gather(screen, t), cull, &mut poly);
        }
    });
    target.depth
}

/// The six faces of a cube map ([`depth_bits`] for each of `faces`, their
/// world-to-clip matrices, bit for bit) in one pass over the triangles
/// instead of six: a triangle whose three vertices lie in the same face's
/// cone (`face_of` of their direction from `eye`, in world space, `model`
/// taking the positions there) is drawn into that face alone, for a
/// triangle inside one 90-degree cone covers no sample centre of another
/// (those lie strictly inside their own cones); any other triangle is drawn
/// into all six, each clipping it as usual. A face not `seen` is left
/// empty (no triangle of the casters can reach it: see
/// `ShadowFrame::cube_faces_seeing`).
#[allow(clippy::too_many_arguments)]
pub(crate) fn cube_depth_maps(
    positions: &[Vec3],
    indices: &[u32],
    model: Mat4,
    eye: Vec3,
    faces: &[Mat4; 6],
    face_of: impl Fn(Vec3) -> usize + Sync,
    size: u32,
    cull: bool,
    seen: [bool; 6],
    screen: &mut Screen,
) -> Vec<Vec<AtomicU32>> {
    // A face that sees no caster gets no map (nothing is drawn into it).
    let targets: Vec<DepthTarget> = faces
        .iter()
        .zip(seen)
        .map(|(&vp, seen)| {
            let side = if seen { size } else { 0 };
            DepthTarget::new(vp * model, side, side)
        })
        .collect();
    // Each vertex's face, and its snapped position in that face's map: a
    // triangle within one face (nearly all of them) reads its vertices from
    // here, as the single map's vertex stage gives them.
    // Eight neighbours in one face (most of them) are snapped together in
    // lanes, as the single map's vertex stage does.
    let mut face: Vec<[u8; LANES]> = Vec::new();
    positions
        .par_chunks(LANES)
        .with_min_len(1 << 11)
        .map(|p| {
            let mut f = [0u8; LANES];
            for (f, p) in f.iter_mut().zip(p) {
                *f = face_of(model.transform_point3(*p) - eye) as u8;
            }
            let one = &targets[usize::from(f[0])];
            let sv = match <&[Vec3; LANES]>::try_from(p) {
                Ok(p) if f.iter().all(|&g| g == f[0]) => {
                    screen_vertices8(p, &one.mvp, one.wf, one.hf)
                }
                _ => std::array::from_fn(|i| {
                    let t = &targets[usize::from(f[i])];
                    p.get(i).map_or_else(ScreenVertex::default, |p| {
                        screen_vertex(t.mvp * p.extend(1.0), t.wf, t.hf)
                    })
                }),
            };
            (f, sv)
        })
        .unzip_into_vecs(&mut face, screen);
    let (face, screen) = (face.as_flattened(), screen.as_flattened());
    as_triangles(indices).par_chunks(CHUNK).for_each(|chunk| {
        let mut poly = [Vec4::ZERO; 9];
        for t in chunk {
            let [a, b, c] = each3(*t, |i| face[i as usize]);
            if a == b && b == c {
                let sv = gather(screen, t);
                targets[usize::from(a)].draw(positions, t, sv, cull, &mut poly);
                continue;
            }
            for target in targets.iter().filter(|t| !t.depth.is_empty()) {
                let (wf, hf) = (target.wf, target.hf);
                let sv = t
                    .map(|i| screen_vertex(target.mvp * positions[i as usize].extend(1.0), wf, hf));
                target.draw(positions, t, sv, cull, &mut poly);
            }
        }
    });
    targets.into_iter().map(|t| t.depth).collect()
}

/// A depth map being drawn by many threads at once.
struct DepthTarget {
    mvp: Mat4,
    w: u32,
    h: u32,
    wf: f32,
    hf: f32,
    /// Each sample's least depth so far, as bits (1 to start with).
    depth: Vec<AtomicU32>,
}

impl DepthTarget {
    fn new(mvp: Mat4, w: u32, h: u32) -> DepthTarget {
        let one = 1.0f32.to_bits();
        DepthTarget {
            mvp,
            w,
            h,
            wf: w as f32,
            hf: h as f32,
            depth: (0..w as usize * h as usize)
                .into_par_iter()
                .with_min_len(1 << 16)
                .map(|_| AtomicU32::new(one))
                .collect(),
        }
    }

    /// Draws triangle `t` (its vertices snapped as `sv`): culled, clipped
    /// and set up exactly as [`visibility`] bins and rasterizes it. Inlined
    /// into the triangle loops, and [`depth_triangle`] into it: most
    /// triangles of a big mesh cover a sample or none, and the calls cost
    /// as much as their set-up.
    #[inline(always)]
    fn draw(
        &self,
        positions: &[Vec3],
        t: &[u32; 3],
        sv: [ScreenVertex; 3],
        cull: bool,
        poly: &mut [Vec4; 9],
    ) {
        if sv.iter().all(|v| v.x != OUTSIDE) {
            if let Some((s, front)) = setup_snapped(sv)
                && (front || !cull)
            {
                depth_triangle(&s, self.w, self.h, &self.depth, true);
            }
            return;
        }
        if beyond_one_plane(&sv) {
            return;
        }
        self.draw_clipped(positions, t, cull, poly);
    }

    /// [`DepthTarget::draw`] for a triangle with a vertex that needs
    /// clipping (rare: kept out of the triangle loops).
    #[cold]
    #[inline(never)]
    fn draw_clipped(&self, positions: &[Vec3], t: &[u32; 3], cull: bool, poly: &mut [Vec4; 9]) {
        let c = each3(*t, |i| self.mvp * positions[i as usize].extend(1.0));
        if cull && facing_det(c) <= 0.0 {
            return;
        }
        let m = clip_polygon(c, poly);
        for j in 1..m.saturating_sub(1) {
            if let Some((s, _)) = setup([poly[0], poly[j], poly[j + 1]], self.wf, self.hf) {
                depth_triangle(&s, self.w, self.h, &self.depth, true);
            }
        }
    }
}

/// The index buffer as triangles (the length is checked by the caller).
fn as_triangles(indices: &[u32]) -> &[[u32; 3]] {
    let (tris, rest) = indices.as_chunks::<3>();
    debug_assert!(rest.is_empty());
    tris
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A small deterministic generator (xorshift).
    struct Rng(u64);

    impl Rng {
        fn below(&mut self, n: i64) -> i64 {
            self.0 ^= self.0 << 13;
            self.0 ^= self.0 >> 7;
            self.0 ^= self.0 << 17;
            (self.0 % n as u64) as i64
        }
    }

    /// Two images of the same triangles: one drawn by [`raster_triangle`]
    /// with its fast paths, one by its plain loop alone.
    struct FastAndLoop {
        w: u32,
        h: u32,
        ids: [Vec<u32>; 2],
        depth: [Vec<f32>; 2],
        /// The same by [`depth_triangle`], with and without its fast paths.
        map: [Vec<AtomicU32>; 2],
    }

    impl FastAndLoop {
        fn new(w: u32, h: u32) -> Self {
            let n = (w * h) as usize;
            FastAndLoop {
                w,
                h,
                ids: [vec![EMPTY; n], vec![EMPTY; n]],
                depth: [vec![1.0; n], vec![1.0; n]],
                map: [0, 1].map(|_| (0..n).map(|_| AtomicU32::new(1.0f32.to_bits())).collect()),
            }
        }

        fn draw(&mut self, s: &Setup, id: u32) {
            let (w, h) = (self.w, self.h);
            for (k, fast) in [true, false].into_iter().enumerate() {
                raster_triangle(
                    s,
                    id,
                    w,
                    h,
                    (0, h),
                    &mut self.ids[k],
                    &mut self.depth[k],
                    fast,
                );
                depth_triangle(s, w, h, &self.map[k], fast);
            }
        }

        /// The same ids, and the same depths bit for bit.
        fn assert_same(&self, case: usize) {
            assert_eq!(self.ids[0], self.ids[1], "case {case}");
            let bits = |d: &[f32]| d.iter().map(|d| d.to_bits()).collect::<Vec<_>>();
            assert_eq!(bits(&self.depth[0]), bits(&self.depth[1]), "case {case}");
            let map = |m: &[AtomicU32]| {
                m.iter()
                    .map(|d| d.load(Ordering::Relaxed))
                    .collect::<Vec<_>>()
            };
            assert_eq!(
                map(&self.map[0]),
                map(&self.map[1]),
                "case {case}: depth map"
            );
        }
    }

    #[test]
    fn small_triangles_in_lanes_match_the_scalar_loop() {
        // A 37-sample-wide band of 5 rows (so four-lane steps run past the
        // row and off the band's end), with triangles from a pixel across to
        // the largest that the lanes take, overlapping in depth.
        let (w, h) = (37u32, 5u32);
        let mut rng = Rng(0x9e37_79b9_7f4a_7c15);
        let mut lanes_seen = 0;
        for case in 0..400 {
            let mut both = FastAndLoop::new(w, h);
            for t in 0..12 {
                let size = [2 * SUB, 6 * SUB, SMALL][case % 3];
                let (cx, cy) = (rng.below(i64::from(w) * SUB), rng.below(i64::from(h) * SUB));
                let x = [0; 3].map(|_| cx + rng.below(size) - size / 2);
                let y = [0; 3].map(|_| cy + rng.below(size) - size / 2);
                let z = [0; 3].map(|_| rng.below(1000) as f32 / 900.0 - 0.05);
                let Some((s, _)) = orient(x, y, z) else {
                    continue;
                };
                if pixel_box(&s.x, &s.y, w, h).is_some_and(|(x0, x1, _, _)| takes_lanes(&s, x0, x1))
                {
                    lanes_seen += 1;
                }
                both.draw(&s, (case * 16 + t) as u32);
            }
            both.assert_same(case);
        }
        assert!(
            lanes_seen > 1500,
            "only {lanes_seen} triangles took the lanes"
        );
    }

    #[test]
    fn a_box_of_one_or_two_samples_matches_the_loop_on_edges_through_their_centres() {
        // Triangles a sample or two across with their vertices on a grid of
        // half samples, so their edges often run through a sample centre
        // and the fill rule decides: the one- and two-sample paths keep
        // exactly the loop's samples, ids and depths.
        let (w, h) = (9u32, 7u32);
        let mut rng = Rng(0x853c_49e6_748f_ea9b);
        let (mut single, mut on_edge) = (0, 0);
        let (mut pairs, mut pair_on_edge) = (0, 0);
        for case in 0..600 {
            let mut both = FastAndLoop::new(w, h);
            for t in 0..10 {
                let (cx, cy) = (rng.below(2 * i64::from(w)), rng.below(2 * i64::from(h)));
                let x = [0; 3].map(|_| (cx + rng.below(5) - 2) * HALF);
                let y = [0; 3].map(|_| (cy + rng.below(5) - 2) * HALF);
                let z = [0; 3].map(|_| rng.below(1000) as f32 / 900.0 - 0.05);
                let Some((s, _)) = orient(x, y, z) else {
                    continue;
                };
                if let Some(bx) = sample_box(&s, w, h, (0, h)) {
                    let e = edge_setup(&s, bx);
                    let through = usize::from((0..3).any(|k| e.row[k] == e.bias[k]));
                    if bx.0 == bx.1 && bx.2 == bx.3 {
                        single += 1;
                        on_edge += through;
                    } else if pair(bx).is_some() {
                        pairs += 1;
                        pair_on_edge += through;
                    }
                }
                both.draw(&s, (case * 16 + t) as u32);
            }
            both.assert_same(case);
        }
        assert!(
            single > 500 && on_edge > 200,
            "{single} one-sample boxes, {on_edge} on an edge"
        );
        assert!(
            pairs > 500 && pair_on_edge > 200,
            "{pairs} two-sample boxes, {pair_on_edge} with an edge through the first"
        );
    }

    #[test]
    fn the_depth_map_is_the_visibility_passs_depth_bit_for_bit() {
        // Triangles of every size, overlapping, some crossing the near
        // plane or the guard band (clipped), some wholly behind the eye,
        // both windings: culled or not, the same depth at every sample.
        let mut rng = Rng(0x2545_f491_4f6c_dd1d);
        let mut coord = |scale: i64| (rng.below(2 * scale + 1) - scale) as f32 / 100.0;
        let mut positions = Vec::new();
        for k in 0..3000 {
            let size = [3, 30, 300][k % 3];
            let centre = Vec3::new(coord(250), coord(250), coord(400) - 1.0);
            for _ in 0..3 {
                positions.push(centre + Vec3::new(coord(size), coord(size), coord(size)));
            }
        }
        let indices: Vec<u32> = (0..positions.len() as u32).collect();
        let proj = glam::camera::rh::proj::directx::perspective(1.2, 1.3, 0.5, 9.0);
        let view =
            glam::camera::rh::view::look_at_mat4(Vec3::new(0.0, 0.0, 3.0), Vec3::ZERO, Vec3::Y);
        let mvp = proj * view;
        for cull in [false, true] {
            let (w, h) = (97, 75);
            let v = visibility(&positions, &indices, mvp, w, h, cull);
            let d = depth_map(&positions, &indices, mvp, w, h, cull);
            let bits = |x: &[f32]| x.iter().map(|f| f.to_bits()).collect::<Vec<_>>();
            assert_eq!(bits(&d), bits(&v.depth), "cull {cull}");
            let covered = d.iter().filter(|&&z| z < 1.0).count();
            assert!(covered > 2000, "{covered} samples covered");
        }
    }

    #[test]
    fn the_depth_map_keeps_the_fill_rule_on_edges_through_sample_centres() {
        // A grid whose vertices lie on sample centres: its edges run through
        // samples, and the top-left rule gives each such sample to exactly
        // one triangle (no crack, no sample drawn twice to a different depth).
        let (w, h) = (61u32, 43u32);
        let at = |i: u32, j: u32| {
            Vec3::new(
                (i as f32 + 0.5) / w as f32 * 2.0 - 1.0,
                1.0 - (j as f32 + 0.5) / h as f32 * 2.0,
                0.3 + 0.004 * i as f32 + 0.002 * j as f32,
            )
        };
        let (nx, ny) = (15u32, 10u32);
        let positions: Vec<Vec3> = (0..=ny)
            .flat_map(|j| (0..=nx).map(move |i| at(4 * i, 4 * j)))
            .collect();
        let mut indices = Vec::new();
        for j in 0..ny {
            for i in 0..nx {
                let k = |i: u32, j: u32| j * (nx + 1) + i;
                let (a, b, c, d) = (k(i, j), k(i + 1, j), k(i, j + 1), k(i + 1, j + 1));
                indices.extend([a, c, d, a, d, b]);
            }
        }
        let v = visibility(&positions, &indices, Mat4::IDENTITY, w, h, false);
        let d = depth_map(&positions, &indices, Mat4::IDENTITY, w, h, false);
        let bits = |x: &[f32]| x.iter().map(|f| f.to_bits()).collect::<Vec<_>>();
        assert_eq!(bits(&d), bits(&v.depth));
        // Every sample the grid spans is covered.
        // (Its right and bottom sides belong to what lies beyond.)
        let inside = (0..40).flat_map(|y| (0..60).map(move |x| (x, y)));
        for (x, y) in inside {
            assert!(d[(y * w + x) as usize] < 1.0, "a crack at ({x}, {y})");
        }
    }

    #[test]
    fn the_vertex_stages_lanes_snap_as_the_scalar_vertex_does_bit_for_bit() {
        // Vertices in front of, behind and beside a perspective and an
        // orthographic frustum (so many need clipping), on the guard band's
        // edge, at zero of either sign, and not finite; a length that is not
        // a whole number of lanes or chunks.
        let mut rng = Rng(0x9e37_79b9_7f4a_7c15);
        let mut coord = |scale: i64| (rng.below(2 * scale + 1) - scale) as f32 / 997.0;
        let mut positions: Vec<Vec3> = (0..40_003)
            .map(|k| {
                let scale = [30, 3000, 30_000][k % 3];
                Vec3::new(coord(scale), coord(scale), coord(scale))
            })
            .collect();
        let odd = [
            0.0,
            -0.0,
            1.0,
            -1.0,
            f32::NAN,
            f32::INFINITY,
            f32::NEG_INFINITY,
        ];
        for &a in &odd {
            for &b in &odd {
                positions.push(Vec3::new(a, b, -2.0));
                positions.push(Vec3::new(b, -3.0, a));
            }
        }
        let view =
            glam::camera::rh::view::look_at_mat4(Vec3::new(0.4, 0.7, 3.0), Vec3::ZERO, Vec3::Y);
        let persp = glam::camera::rh::proj::directx::perspective(0.9, 1.6, 0.5, 20.0);
        let ortho = glam::camera::rh::proj::directx::orthographic(-2.0, 2.0, -1.5, 1.5, 0.5, 6.0);
        // On the guard band's edge of the orthographic frustum (x = 4 w).
        for k in 0..8 {
            let edge = (ortho * view)
                .inverse()
                .project_point3(Vec3::new(GUARD, 0.0, 0.5));
            positions.push(edge * (1.0 + k as f32 * f32::EPSILON));
        }
        for (mvp, w, h) in [
            (persp * view, 1920, 1080),
            (ortho * view, 2048, 2048),
            (persp * view, 7, 3),
        ] {
            let (wf, hf) = (w as f32, h as f32);
            let mut screen = Vec::new();
            screen_vertices_into(&positions, mvp, wf, hf, &mut screen);
            let screen = screen.as_flattened();
            assert_eq!(screen.len(), positions.len().next_multiple_of(LANES));
            let mut clipped = 0;
            for (i, (got, p)) in screen.iter().zip(&positions).enumerate() {
                let want = screen_vertex(mvp * p.extend(1.0), wf, hf);
                clipped += usize::from(want.x == OUTSIDE);
                assert_eq!(
                    (got.x, got.y, got.z.to_bits()),
                    (want.x, want.y, want.z.to_bits()),
                    "vertex {i} {p:?} in a {w}x{h} grid"
                );
            }
            // Both kinds were there to compare.
            assert!(
                clipped > 1000 && clipped + 1000 < positions.len(),
                "{clipped} clipped"
            );
        }
    }

    #[test]
    fn a_cube_maps_one_pass_draws_the_six_faces_depth_maps_bit_for_bit() {
        // Triangles all around a light, small and large (spanning faces),
        // some close enough to cross the near plane, both windings; and a
        // sphere around it.
        use crate::shadow::{CUBE, ShadowFrame};
        let face_of = ShadowFrame::face_of;
        let mut rng = Rng(0x0123_4567_89ab_cdef);
        let mut coord = |scale: i64| (rng.below(2 * scale + 1) - scale) as f32 / 100.0;
        let eye = Vec3::new(0.3, -0.2, 0.1);
        let mut positions = Vec::new();
        for k in 0..4000 {
            let size = [5, 40, 400][k % 3];
            let centre = Vec3::new(coord(300), coord(300), coord(300));
            for _ in 0..3 {
                positions.push(centre + Vec3::new(coord(size), coord(size), coord(size)));
            }
        }
        // Object space is world space scaled and moved.
        let model = Mat4::from_scale_rotation_translation(
            Vec3::splat(1.5),
            glam::Quat::from_rotation_y(0.4),
            Vec3::new(0.2, 0.0, -0.1),
        );
        let mut indices: Vec<u32> = (0..positions.len() as u32).collect();
        // A sphere around the light, its vertices ring by ring, so runs of
        // neighbours lie in one face (the vertex stage snaps those in lanes).
        let (rings, around) = (24u32, 48u32);
        let first = positions.len() as u32;
        let to_object = model.inverse();
        for i in 0..=rings {
            let lat = std::f32::consts::PI * i as f32 / rings as f32;
            for j in 0..around {
                let lon = std::f32::consts::TAU * j as f32 / around as f32;
                let d = Vec3::new(lat.sin() * lon.cos(), lat.cos(), lat.sin() * lon.sin());
                positions.push(to_object.transform_point3(eye + 0.8 * d));
            }
        }
        for i in 0..rings {
            for j in 0..around {
                let at = |i: u32, j: u32| first + i * around + j % around;
                let (a, b, c, d) = (at(i, j), at(i, j + 1), at(i + 1, j), at(i + 1, j + 1));
                indices.extend([a, c, b, b, c, d]);
            }
        }
        let proj = glam::camera::rh::proj::directx::perspective(
            std::f32::consts::FRAC_PI_2,
            1.0,
            0.05,
            12.0,
        );
        let faces: [Mat4; 6] =
            CUBE.map(|(dir, up)| proj * glam::camera::rh::view::look_to_mat4(eye, dir, up));
        for cull in [false, true] {
            let size = 64;
            let cube: Vec<Vec<f32>> = cube_depth_maps(
                &positions,
                &indices,
                model,
                eye,
                &faces,
                face_of,
                size,
                cull,
                [true; 6],
                &mut Vec::new(),
            )
            .into_iter()
            .map(to_depths)
            .collect();
            for (k, vp) in faces.iter().enumerate() {
                let one = depth_map(&positions, &indices, *vp * model, size, size, cull);
                let bits = |x: &[f32]| x.iter().map(|f| f.to_bits()).collect::<Vec<_>>();
                assert_eq!(bits(&cube[k]), bits(&one), "face {k}, cull {cull}");
                let covered = one.iter().filter(|&&z| z < 1.0).count();
                assert!(covered > 500, "face {k}: {covered} samples covered");
            }
        }
    }
}
