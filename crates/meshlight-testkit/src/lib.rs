//! What the workspace's tests share, written once: the PLY corpus
//! (`$MESHLIGHT_CORPUS`, else `../shared/corpus`, which must exist: a run
//! without it fails rather than skips), generated meshes and clouds with
//! their exact normals, and the comparison of two renderers' images.
//! A dev-dependency only; no library crate depends on it.
//!
//! ```
//! let t = meshlight_testkit::torus(8, 6, 0.35);
//! assert_eq!((t.positions.len(), t.triangles.len()), (48, 96));
//! let cloud = meshlight_testkit::sphere_cloud(100);
//! assert!(cloud.iter().all(|p| (p.length() - 1.0).abs() < 1e-5));
//! ```

use std::path::{Path, PathBuf};

use glam::Vec3;

/// The PLY corpus folder (`$MESHLIGHT_CORPUS`, else `../shared/corpus`
/// beside the checkout); it must exist.
///
/// # Panics
/// When it does not (see `.ci/run`).
#[must_use]
pub fn corpus_dir() -> PathBuf {
    let dir = std::env::var_os("MESHLIGHT_CORPUS").map_or_else(
        || Path::new(env!("CARGO_MANIFEST_DIR")).join("../../../shared/corpus"),
        PathBuf::from,
    );
    assert!(
        dir.join("MANIFEST.tsv").is_file(),
        "the PLY corpus is missing: expected {}/MANIFEST.tsv (set MESHLIGHT_CORPUS; see .ci/run)",
        dir.display()
    );
    dir
}

/// A file of the corpus, which must exist.
///
/// # Panics
/// When the corpus or the file is missing.
#[must_use]
pub fn corpus(file: &str) -> PathBuf {
    let path = corpus_dir().join(file);
    assert!(
        path.is_file(),
        "corpus file missing: {} (see .ci/run)",
        path.display()
    );
    path
}

/// A closed torus: its vertices, triangles and exact outward normals.
pub struct Torus {
    /// Vertex `i * nv + j` at ring angle `i` and tube angle `j`.
    pub positions: Vec<Vec3>,
    /// Two triangles per quad, counter-clockwise seen from outside.
    pub triangles: Vec<[u32; 3]>,
    /// The exact unit normal at each vertex.
    pub normals: Vec<Vec3>,
}

impl Torus {
    /// The triangles as one index buffer.
    #[must_use]
    pub fn indices(&self) -> Vec<u32> {
        self.triangles.iter().flatten().copied().collect()
    }
}

/// A torus around +z of major radius 1 and minor radius `minor`, of `nu`
/// by `nv` quads split into triangles, wound counter-clockwise seen from
/// outside.
#[must_use]
pub fn torus(nu: u32, nv: u32, minor: f32) -> Torus {
    let (mut positions, mut normals) = (Vec::new(), Vec::new());
    for i in 0..nu {
        let u = i as f32 / nu as f32 * std::f32::consts::TAU;
        for j in 0..nv {
            let v = j as f32 / nv as f32 * std::f32::consts::TAU;
            let dir = Vec3::new(u.cos() * v.cos(), u.sin() * v.cos(), v.sin());
            positions.push(Vec3::new(u.cos(), u.sin(), 0.0) + dir * minor);
            normals.push(dir);
        }
    }
    let at = |i: u32, j: u32| (i % nu) * nv + (j % nv);
    let mut triangles = Vec::new();
    for i in 0..nu {
        for j in 0..nv {
            let (a, b, c, d) = (at(i, j), at(i + 1, j), at(i + 1, j + 1), at(i, j + 1));
            triangles.push([a, b, c]);
            triangles.push([a, c, d]);
        }
    }
    Torus {
        positions,
        triangles,
        normals,
    }
}

/// The unit cube `[0, 1]^3` as six quads wound outwards (a closed
/// surface): vertex `i` at `(i >> 2 & 1, i >> 1 & 1, i & 1)`.
#[must_use]
pub fn unit_cube() -> (Vec<Vec3>, Vec<Vec<u32>>) {
    let p = (0..8)
        .map(|i: u32| Vec3::new((i >> 2 & 1) as f32, (i >> 1 & 1) as f32, (i & 1) as f32))
        .collect();
    let f = vec![
        vec![1, 3, 2, 0],
        vec![6, 7, 5, 4],
        vec![4, 5, 1, 0],
        vec![3, 7, 6, 2],
        vec![2, 6, 4, 0],
        vec![5, 7, 3, 1],
    ];
    (p, f)
}

/// `n` points spread evenly over the unit sphere (a Fibonacci lattice);
/// each point is its own exact normal.
#[must_use]
pub fn sphere_cloud(n: usize) -> Vec<Vec3> {
    let golden = std::f32::consts::PI * (3.0 - 5f32.sqrt());
    (0..n)
        .map(|i| {
            let y = 1.0 - 2.0 * (i as f32 + 0.5) / n as f32;
            let r = (1.0 - y * y).sqrt();
            let t = golden * i as f32;
            Vec3::new(r * t.cos(), y, r * t.sin())
        })
        .collect()
}

/// Eye-dome lighting's depth step: one point at the centre of every pixel
/// of a `w` x `h` orthographic view one world unit per pixel, centred on
/// the origin and seen from +z (the eye at z = 5), the columns from `step`
/// on 5 units further back (view depths 5 and 10: a log2 ratio of 1).
#[must_use]
pub fn depth_step(w: u32, h: u32, step: u32) -> Vec<Vec3> {
    let mut positions = Vec::with_capacity((w * h) as usize);
    for y in 0..h {
        for x in 0..w {
            let z = if x < step { 0.0 } else { -5.0 };
            positions.push(Vec3::new(
                x as f32 + 0.5 - w as f32 / 2.0,
                h as f32 / 2.0 - y as f32 - 0.5,
                z,
            ));
        }
    }
    positions
}

/// `n` points spread at random (uniformly) through the unit ball around
/// the origin, the same ones for the same `seed` (xorshift32; not 0).
#[must_use]
pub fn ball_cloud(n: usize, seed: u32) -> Vec<Vec3> {
    let mut s = seed.max(1);
    let mut rnd = || {
        s ^= s << 13;
        s ^= s >> 17;
        s ^= s << 5;
        s as f32 / u32::MAX as f32 * 2.0 - 1.0
    };
    let mut out = Vec::with_capacity(n);
    while out.len() < n {
        let p = Vec3::new(rnd(), rnd(), rnd());
        if p.length() < 1.0 {
            out.push(p);
        }
    }
    out
}

/// Decodes an 8-bit RGB PNG: (width, height, pixel bytes).
///
/// # Panics
/// When the file is not one.
#[must_use]
pub fn read_png(path: &Path) -> (u32, u32, Vec<u8>) {
    let file = std::fs::File::open(path).unwrap_or_else(|e| panic!("{}: {e}", path.display()));
    let mut dec = png::Decoder::new(std::io::BufReader::new(file))
        .read_info()
        .expect("png header");
    let mut buf = vec![0; dec.output_buffer_size().expect("size")];
    let info = dec.next_frame(&mut buf).expect("png data");
    assert_eq!(info.color_type, png::ColorType::Rgb, "{}", path.display());
    buf.truncate(info.buffer_size());
    (info.width, info.height, buf)
}

/// The mean absolute difference of two byte buffers, in 1/255 units.
///
/// # Panics
/// When their lengths differ.
#[must_use]
pub fn mean_abs_diff(a: &[u8], b: &[u8]) -> f64 {
    assert_eq!(a.len(), b.len());
    let total: u64 = a
        .iter()
        .zip(b)
        .map(|(x, y)| u64::from(x.abs_diff(*y)))
        .sum();
    total as f64 / a.len().max(1) as f64
}

/// The largest absolute difference of two byte buffers.
///
/// # Panics
/// When their lengths differ.
#[must_use]
pub fn max_abs_diff(a: &[u8], b: &[u8]) -> u8 {
    assert_eq!(a.len(), b.len());
    a.iter()
        .zip(b)
        .map(|(x, y)| x.abs_diff(*y))
        .max()
        .unwrap_or(0)
}

/// A fixed xorshift64 stream of numbers in [0, 1), the same on every run
/// and machine (`seed` not zero).
pub fn uniform(seed: u64) -> impl FnMut() -> f64 {
    let mut state = seed;
    move || {
        state ^= state << 13;
        state ^= state >> 7;
        state ^= state << 17;
        (state >> 11) as f64 / (1u64 << 53) as f64
    }
}

/// An ascii PLY of a 3D Gaussian Splatting scene in the 3DGS layout: `x y
/// z nx ny nz f_dc_0..2 f_rest_0..(rest-1) opacity scale_0..2 rot_0..3`
/// (without `opacity` when `opacity` is false), a row of values a splat
/// (as many as the properties).
#[must_use]
pub fn gaussian_ply(rest: usize, opacity: bool, rows: &[Vec<f64>]) -> Vec<u8> {
    use std::fmt::Write as _;
    let mut names: Vec<String> = [
        "x", "y", "z", "nx", "ny", "nz", "f_dc_0", "f_dc_1", "f_dc_2",
    ]
    .map(String::from)
    .to_vec();
    names.extend((0..rest).map(|k| format!("f_rest_{k}")));
    if opacity {
        names.push("opacity".into());
    }
    names.extend(
        [
            "scale_0", "scale_1", "scale_2", "rot_0", "rot_1", "rot_2", "rot_3",
        ]
        .map(String::from),
    );
    let mut s = format!("ply\nformat ascii 1.0\nelement vertex {}\n", rows.len());
    for n in &names {
        let _ = writeln!(s, "property float {n}");
    }
    s.push_str("end_header\n");
    for row in rows {
        assert_eq!(row.len(), names.len(), "a value a property");
        let line: Vec<String> = row.iter().map(|v| format!("{}", *v as f32)).collect();
        let _ = writeln!(s, "{}", line.join(" "));
    }
    s.into_bytes()
}

/// Compares two 8-bit RGB images of the same scene drawn by two renderers
/// (the window or the GPU against the CPU rasterizer), as the GPU crate's
/// `cpu_vs_gpu` does: (mean absolute difference over the pixels that either
/// image covers, in 1/255 units; the largest channel difference away from
/// edges). The background is the colour of `b`'s top-left pixel. A pixel is
/// an edge when a pixel of its 3x3 neighbourhood is background in either
/// image, or, with `sharp_faces` (flat faces, creases), differs from it by
/// more than 16/255 in either image: there the two renderers may take the
/// pixel from different triangles.
///
/// # Panics
/// When the sizes differ or neither image covers a pixel.
#[must_use]
pub fn compare_covered(
    a: &(u32, u32, Vec<u8>),
    b: &(u32, u32, Vec<u8>),
    sharp_faces: bool,
) -> (f64, u8) {
    assert_eq!((a.0, a.1), (b.0, b.1), "image sizes");
    let (w, h) = (i64::from(a.0), i64::from(a.1));
    let px = |img: &(u32, u32, Vec<u8>), x: i64, y: i64| -> [u8; 3] {
        let i = 3 * (y * w + x) as usize;
        [img.2[i], img.2[i + 1], img.2[i + 2]]
    };
    let background = px(b, 0, 0);
    let far = |p: [u8; 3], q: [u8; 3]| (0..3).map(|k| p[k].abs_diff(q[k])).max().unwrap_or(0);
    let (mut total, mut covered, mut worst) = (0u64, 0u64, 0u8);
    for y in 0..h {
        for x in 0..w {
            let (p, q) = (px(a, x, y), px(b, x, y));
            if p == background && q == background {
                continue;
            }
            covered += 3;
            total += (0..3).map(|k| u64::from(p[k].abs_diff(q[k]))).sum::<u64>();
            let edge = (-1..=1).any(|dy| {
                (-1..=1).any(|dx| {
                    let (nx, ny) = (x + dx, y + dy);
                    if nx < 0 || ny < 0 || nx >= w || ny >= h {
                        return true;
                    }
                    let (np, nq) = (px(a, nx, ny), px(b, nx, ny));
                    np == background
                        || nq == background
                        || (sharp_faces && (far(np, p) > 16 || far(nq, q) > 16))
                })
            });
            if !edge {
                worst = worst.max(far(p, q));
            }
        }
    }
    assert!(covered > 0, "neither image covers any pixel");
    (total as f64 / covered as f64, worst)
}

/// Asserts that `a` shows what the reference `b` shows: a mean difference
/// over covered pixels of at most 1/255 and at most 8/255 anywhere away
/// from edges (see [`compare_covered`]).
///
/// # Panics
/// When they differ more.
pub fn assert_same_picture(
    what: &str,
    a: &(u32, u32, Vec<u8>),
    b: &(u32, u32, Vec<u8>),
    sharp_faces: bool,
) {
    let (mean, worst) = compare_covered(a, b, sharp_faces);
    assert!(
        mean <= 1.0 && worst <= 8,
        "{what}: mean difference {mean:.3}/255 over covered pixels, {worst}/255 at most away from edges"
    );
}

/// The fuzz tests' numbers: xorshift64*, a fixed stream, so that a
/// failure is reproducible.
pub struct Rng(pub u64);

impl Rng {
    /// The next number.
    pub fn next_u64(&mut self) -> u64 {
        self.0 ^= self.0 >> 12;
        self.0 ^= self.0 << 25;
        self.0 ^= self.0 >> 27;
        self.0.wrapping_mul(0x2545_f491_4f6c_dd1d)
    }

    /// A number in `0..n` (0 for `n` = 0).
    pub fn below(&mut self, n: usize) -> usize {
        (self.next_u64() % n.max(1) as u64) as usize
    }
}

/// A byte-level mutant of `seed`: bytes flipped, set to a digit or a
/// separator, a run deleted, repeated or taken from another input.
#[must_use]
pub fn mutant(rng: &mut Rng, seed: &[u8], other: &[u8]) -> Vec<u8> {
    let mut b = seed.to_vec();
    for _ in 0..1 + rng.below(4) {
        if b.is_empty() {
            b.extend_from_slice(other);
            continue;
        }
        let at = rng.below(b.len());
        match rng.below(6) {
            0 => b[at] ^= 1 << rng.below(8),
            1 => b[at] = b"0123456789 -.\n"[rng.below(14)],
            2 => {
                let end = (at + 1 + rng.below(16)).min(b.len());
                b.drain(at..end);
            }
            3 => {
                let end = (at + 1 + rng.below(32)).min(b.len());
                let run = b[at..end].to_vec();
                b.splice(at..at, run);
            }
            4 if !other.is_empty() => {
                let from = rng.below(other.len());
                let end = (from + 1 + rng.below(64)).min(other.len());
                b.splice(at..at, other[from..end].iter().copied());
            }
            _ => b[at] = rng.next_u64() as u8,
        }
    }
    b
}
