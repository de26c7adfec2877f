//! The renderer against an independent reference written here: a slow,
//! plain transcription of the reference forward pass
//! (diff-gaussian-rasterization's `forward.cu` and `auxiliary.h`) in f64,
//! from the file's raw values (log scales, logit opacities, a quaternion
//! w x y z of any length, f_rest channel-major), with none of the library's
//! code. Scenes go through a PLY file, so reading is checked with drawing.

use glam::Vec3;
use meshlight_shading::{Camera, Projection};
use meshlight_splat::{Gaussians, render};

/// One splat as a file stores it.
#[derive(Clone)]
struct Raw {
    pos: [f64; 3],
    log_scale: [f64; 3],
    logit: f64,
    /// w, x, y, z.
    rot: [f64; 4],
    /// The DC term per channel.
    dc: [f64; 3],
    /// f_rest_0.. (channel-major: channel c's coefficient j + 1 at c (k-1) + j).
    rest: Vec<f64>,
}

/// A PLY (ascii) of the splats, with `nx ny nz` as zeros as 3DGS writes them.
fn ply(splats: &[Raw]) -> Vec<u8> {
    let rows: Vec<Vec<f64>> = splats
        .iter()
        .map(|g| {
            let mut v: Vec<f64> = g.pos.to_vec();
            v.extend([0.0; 3]);
            v.extend(g.dc);
            v.extend(&g.rest);
            v.push(g.logit);
            v.extend(g.log_scale);
            v.extend(g.rot);
            v
        })
        .collect();
    meshlight_testkit::gaussian_ply(splats[0].rest.len(), true, &rows)
}

fn gaussians(splats: &[Raw]) -> Gaussians {
    let data = meshlight_ply::read(&ply(splats), &meshlight_ply::ReadOptions::new()).expect("ply");
    Gaussians::from_ply(data).expect("a splat scene")
}

// The reference's constants, written out again.
const C0: f64 = 0.28209479177387814;
const C1: f64 = 0.4886025119029199;
const C2: [f64; 5] = [
    1.0925484305920792,
    -1.0925484305920792,
    0.31539156525252005,
    -1.0925484305920792,
    0.5462742152960396,
];
const C3: [f64; 7] = [
    -0.5900435899266435,
    2.890611442640554,
    -0.4570457994644658,
    0.3731763325901154,
    -0.4570457994644658,
    1.445305721320277,
    -0.5900435899266435,
];

type V3 = [f64; 3];
fn sub(a: V3, b: V3) -> V3 {
    [a[0] - b[0], a[1] - b[1], a[2] - b[2]]
}
fn dot(a: V3, b: V3) -> f64 {
    a[0] * b[0] + a[1] * b[1] + a[2] * b[2]
}
fn cross(a: V3, b: V3) -> V3 {
    [
        a[1] * b[2] - a[2] * b[1],
        a[2] * b[0] - a[0] * b[2],
        a[0] * b[1] - a[1] * b[0],
    ]
}
fn unit(a: V3) -> V3 {
    let l = dot(a, a).sqrt();
    [a[0] / l, a[1] / l, a[2] / l]
}

/// The camera the tests use: perspective (vertical field of view in
/// degrees) or orthographic (view height), looking at `target`.
#[derive(Clone, Copy)]
struct Cam {
    eye: V3,
    target: V3,
    up: V3,
    fov_or_height: f64,
    ortho: bool,
}

impl Cam {
    fn ours(&self) -> Camera {
        let v = |a: V3| Vec3::new(a[0] as f32, a[1] as f32, a[2] as f32);
        Camera {
            eye: v(self.eye),
            target: v(self.target),
            up: v(self.up),
            projection: if self.ortho {
                Projection::Orthographic {
                    height: self.fov_or_height as f32,
                }
            } else {
                Projection::Perspective {
                    fov_y_degrees: self.fov_or_height as f32,
                }
            },
            near: 0.01,
            far: 100.0,
        }
    }
}

/// The reference's colour from SH (`computeColorFromSH`): coefficients
/// `sh[k][c]`.
fn sh_color(sh: &[[f64; 3]], deg: usize, dir: V3) -> V3 {
    let [x, y, z] = dir;
    let mut out = [0.0; 3];
    for c in 0..3 {
        let s = |k: usize| sh[k][c];
        let mut r = C0 * s(0);
        if deg > 0 {
            r = r - C1 * y * s(1) + C1 * z * s(2) - C1 * x * s(3);
            if deg > 1 {
                let (xx, yy, zz, xy, yz, xz) = (x * x, y * y, z * z, x * y, y * z, x * z);
                r = r
                    + C2[0] * xy * s(4)
                    + C2[1] * yz * s(5)
                    + C2[2] * (2.0 * zz - xx - yy) * s(6)
                    + C2[3] * xz * s(7)
                    + C2[4] * (xx - yy) * s(8);
                if deg > 2 {
                    r = r
                        + C3[0] * y * (3.0 * xx - yy) * s(9)
                        + C3[1] * xy * z * s(10)
                        + C3[2] * y * (4.0 * zz - xx - yy) * s(11)
                        + C3[3] * z * (2.0 * zz - 3.0 * xx - 3.0 * yy) * s(12)
                        + C3[4] * x * (4.0 * zz - xx - yy) * s(13)
                        + C3[5] * z * (xx - yy) * s(14)
                        + C3[6] * x * (xx - 3.0 * yy) * s(15);
                }
            }
        }
        out[c] = (r + 0.5).max(0.0);
    }
    out
}

/// A splat after the reference's preprocessing.
struct Pre {
    xy: [f64; 2],
    conic: V3,
    rect: [i64; 4],
    depth: f64,
    opacity: f64,
    color: V3,
}

/// The reference's preprocessing of one splat (`preprocessCUDA`), or
/// `None` where it returns early.
fn preprocess(g: &Raw, cam: &Cam, w: usize, h: usize) -> Option<Pre> {
    let f = unit(sub(cam.target, cam.eye));
    let right = unit(cross(f, cam.up));
    let down = cross(f, right);
    let rel = sub(g.pos, cam.eye);
    let t = [dot(rel, right), dot(rel, down), dot(rel, f)];
    if t[2] <= 0.01 {
        return None;
    }
    // Focal lengths in pixels (square pixels).
    let (fx, fy) = if cam.ortho {
        (h as f64 / cam.fov_or_height, h as f64 / cam.fov_or_height)
    } else {
        let fy = h as f64 / (2.0 * (cam.fov_or_height.to_radians() / 2.0).tan());
        (fy, fy)
    };
    // computeCov3D: rotation from the normalised quaternion (r = w).
    let [qr, qx, qy, qz] = g.rot;
    let n = (qr * qr + qx * qx + qy * qy + qz * qz).sqrt();
    let (r, x, y, z) = (qr / n, qx / n, qy / n, qz / n);
    let rm = [
        [
            1.0 - 2.0 * (y * y + z * z),
            2.0 * (x * y - r * z),
            2.0 * (x * z + r * y),
        ],
        [
            2.0 * (x * y + r * z),
            1.0 - 2.0 * (x * x + z * z),
            2.0 * (y * z - r * x),
        ],
        [
            2.0 * (x * z - r * y),
            2.0 * (y * z + r * x),
            1.0 - 2.0 * (x * x + y * y),
        ],
    ];
    let s = g.log_scale.map(f64::exp);
    // Sigma = R S S^T R^T.
    let mut sigma = [[0.0; 3]; 3];
    for i in 0..3 {
        for j in 0..3 {
            sigma[i][j] = (0..3).map(|k| rm[i][k] * s[k] * s[k] * rm[j][k]).sum();
        }
    }
    // computeCov2D: J W Sigma W^T J^T, the direction clamped to 1.3 x the view.
    let (j0, j1) = if cam.ortho {
        ([fx, 0.0, 0.0], [0.0, fy, 0.0])
    } else {
        let limx = 1.3 * (w as f64 / 2.0) / fx;
        let limy = 1.3 * (h as f64 / 2.0) / fy;
        let tx = (t[0] / t[2]).clamp(-limx, limx) * t[2];
        let ty = (t[1] / t[2]).clamp(-limy, limy) * t[2];
        (
            [fx / t[2], 0.0, -fx * tx / (t[2] * t[2])],
            [0.0, fy / t[2], -fy * ty / (t[2] * t[2])],
        )
    };
    let wm = [right, down, f];
    // Rows of T = J W.
    let row = |j: V3| -> V3 { [0, 1, 2].map(|c| (0..3).map(|k| j[k] * wm[k][c]).sum()) };
    let (a0, a1) = (row(j0), row(j1));
    let q = |u: V3, v: V3| -> f64 {
        (0..3)
            .map(|i| (0..3).map(|j| u[i] * sigma[i][j] * v[j]).sum::<f64>())
            .sum()
    };
    let (ca, cb, cc) = (q(a0, a0) + 0.3, q(a0, a1), q(a1, a1) + 0.3);
    let det = ca * cc - cb * cb;
    if det == 0.0 {
        return None;
    }
    let conic = [cc / det, -cb / det, ca / det];
    let mid = 0.5 * (ca + cc);
    let l1 = mid + (mid * mid - det).max(0.1).sqrt();
    let l2 = mid - (mid * mid - det).max(0.1).sqrt();
    let radius = (3.0 * l1.max(l2).sqrt()).ceil();
    let xy = if cam.ortho {
        [
            (w as f64 - 1.0) / 2.0 + fx * t[0],
            (h as f64 - 1.0) / 2.0 + fy * t[1],
        ]
    } else {
        [
            (w as f64 - 1.0) / 2.0 + fx * t[0] / t[2],
            (h as f64 - 1.0) / 2.0 + fy * t[1] / t[2],
        ]
    };
    // getRect over 16 x 16 tiles.
    let (gx, gy) = (w.div_ceil(16) as i64, h.div_ceil(16) as i64);
    let rect = [
        (((xy[0] - radius) / 16.0) as i64).clamp(0, gx),
        (((xy[1] - radius) / 16.0) as i64).clamp(0, gy),
        (((xy[0] + radius + 15.0) / 16.0) as i64).clamp(0, gx),
        (((xy[1] + radius + 15.0) / 16.0) as i64).clamp(0, gy),
    ];
    if (rect[2] - rect[0]) * (rect[3] - rect[1]) == 0 {
        return None;
    }
    let k = g.rest.len() / 3 + 1;
    let deg = [1, 4, 9, 16]
        .iter()
        .position(|&c| c == k)
        .expect("a degree");
    let mut sh = vec![[0.0; 3]; k];
    sh[0] = g.dc;
    for (i, v) in g.rest.iter().enumerate() {
        sh[i % (k - 1) + 1][i / (k - 1)] = *v;
    }
    Some(Pre {
        xy,
        conic,
        rect,
        depth: t[2],
        opacity: 1.0 / (1.0 + (-g.logit).exp()),
        color: sh_color(&sh, deg, unit(sub(g.pos, cam.eye))),
    })
}

/// The reference's image (`renderCUDA`), 8-bit, over `bg`.
fn reference(splats: &[Raw], cam: &Cam, w: usize, h: usize, bg: V3) -> Vec<u8> {
    let mut pre: Vec<Pre> = splats
        .iter()
        .filter_map(|g| preprocess(g, cam, w, h))
        .collect();
    pre.sort_by(|a, b| a.depth.total_cmp(&b.depth));
    let mut out = Vec::with_capacity(w * h * 3);
    for py in 0..h {
        for px in 0..w {
            let (tx, ty) = ((px / 16) as i64, (py / 16) as i64);
            let (mut c, mut t) = ([0.0; 3], 1.0);
            for p in &pre {
                if tx < p.rect[0] || tx >= p.rect[2] || ty < p.rect[1] || ty >= p.rect[3] {
                    continue;
                }
                let d = [p.xy[0] - px as f64, p.xy[1] - py as f64];
                let power = -0.5 * (p.conic[0] * d[0] * d[0] + p.conic[2] * d[1] * d[1])
                    - p.conic[1] * d[0] * d[1];
                if power > 0.0 {
                    continue;
                }
                let alpha = (p.opacity * power.exp()).min(0.99);
                if alpha < 1.0 / 255.0 {
                    continue;
                }
                let test_t = t * (1.0 - alpha);
                if test_t < 0.0001 {
                    break;
                }
                for (ck, pk) in c.iter_mut().zip(p.color) {
                    *ck += pk * alpha * t;
                }
                t = test_t;
            }
            for k in 0..3 {
                out.push(((c[k] + t * bg[k]).clamp(0.0, 1.0) * 255.0).round() as u8);
            }
        }
    }
    out
}

/// Ours, 8-bit.
fn ours(splats: &[Raw], cam: &Cam, w: usize, h: usize, bg: V3) -> Vec<u8> {
    let g = gaussians(splats);
    let bg = Vec3::new(bg[0] as f32, bg[1] as f32, bg[2] as f32);
    let (img, _) = render(&g, &cam.ours(), w as u32, h as u32, bg);
    img.rgb
        .iter()
        .flat_map(|c| c.to_array())
        .map(|v| (v.clamp(0.0, 1.0) * 255.0).round() as u8)
        .collect()
}

/// The largest and the mean difference, per channel value.
fn diff(a: &[u8], b: &[u8]) -> (u8, f64) {
    (
        meshlight_testkit::max_abs_diff(a, b),
        meshlight_testkit::mean_abs_diff(a, b),
    )
}

/// How many values differ from the background's.
fn covered(img: &[u8], bg: V3) -> usize {
    let b = bg.map(|v| (v * 255.0).round() as u8);
    img.chunks_exact(3).filter(|p| p != &b).count()
}

fn front() -> Cam {
    Cam {
        eye: [0.0, 0.0, 4.0],
        target: [0.0, 0.0, 0.0],
        up: [0.0, 1.0, 0.0],
        fov_or_height: 40.0,
        ortho: false,
    }
}

fn splat(pos: V3, sigma: V3, rot: [f64; 4], opacity: f64, dc: V3) -> Raw {
    Raw {
        pos,
        log_scale: sigma.map(f64::ln),
        logit: (opacity / (1.0 - opacity)).ln(),
        rot,
        dc,
        rest: Vec::new(),
    }
}

/// A rotated, anisotropic splat under a fixed camera: every pixel within
/// 2/255 of the reference.
#[test]
fn a_rotated_anisotropic_splat_matches_the_reference() {
    let (a, half) = (0.5f64, 0.25f64);
    // 30 degrees about an oblique axis.
    let axis = unit([1.0, 2.0, 0.5]);
    let rot = [
        (a / 2.0).cos(),
        axis[0] * half,
        axis[1] * half,
        axis[2] * half,
    ];
    let g = [splat(
        [0.1, -0.05, 0.2],
        [0.5, 0.12, 0.05],
        rot,
        0.9,
        [1.2, 0.3, -0.8],
    )];
    let bg = [0.1, 0.2, 0.3];
    for (cam, w, h) in [
        (front(), 96, 64),
        (
            Cam {
                ortho: true,
                fov_or_height: 3.0,
                ..front()
            },
            80,
            80,
        ),
    ] {
        let want = reference(&g, &cam, w, h, bg);
        let got = ours(&g, &cam, w, h, bg);
        assert!(covered(&want, bg) > 300, "the splat is in view");
        let (max, _) = diff(&want, &got);
        assert!(
            max <= 2,
            "largest difference {max}/255 (ortho {})",
            cam.ortho
        );
    }
}

/// Two overlapping splats at different depths: the nearer one is drawn
/// over the farther one, whichever comes first in the file.
#[test]
fn the_nearer_of_two_splats_is_in_front() {
    let id = [1.0, 0.0, 0.0, 0.0];
    let near = splat(
        [0.0, 0.0, 1.0],
        [0.3, 0.3, 0.3],
        id,
        0.95,
        [1.5, -1.5, -1.5],
    );
    let far = splat(
        [0.15, 0.0, -1.0],
        [0.5, 0.5, 0.5],
        id,
        0.95,
        [-1.5, -1.5, 1.5],
    );
    let bg = [0.0; 3];
    let (w, h) = (64, 48);
    for g in [[near.clone(), far.clone()], [far, near]] {
        let want = reference(&g, &front(), w, h, bg);
        let got = ours(&g, &front(), w, h, bg);
        assert!(diff(&want, &got).0 <= 2);
        // The centre pixel is the near splat's red.
        let c = ((h / 2) * w + w / 2) * 3;
        assert!(got[c] > 200 && got[c + 2] < 40, "{:?}", &got[c..c + 3]);
    }
}

/// SH colours of degrees 1 to 3 from two view directions.
#[test]
fn sh_colours_of_every_degree_match_from_two_sides() {
    let mut uniform = meshlight_testkit::uniform(7);
    let mut next = move || uniform() * 2.0 - 1.0;
    for degree in 1..=3usize {
        let k = (degree + 1) * (degree + 1);
        let rest: Vec<f64> = (0..3 * (k - 1)).map(|_| 0.6 * next()).collect();
        let g = [Raw {
            rest,
            ..splat(
                [0.0, 0.0, 0.0],
                [0.4, 0.3, 0.35],
                [1.0, 0.0, 0.0, 0.0],
                0.8,
                [0.4, -0.2, 0.1],
            )
        }];
        let side = Cam {
            eye: [3.0, 1.5, 2.0],
            ..front()
        };
        let mut centres = Vec::new();
        for cam in [front(), side] {
            let want = reference(&g, &cam, 48, 48, [0.0; 3]);
            let got = ours(&g, &cam, 48, 48, [0.0; 3]);
            let (max, _) = diff(&want, &got);
            assert!(max <= 2, "degree {degree}: {max}/255");
            centres.push(got[(24 * 48 + 24) * 3..][..3].to_vec());
        }
        // The two directions see different colours.
        assert!(
            diff(&centres[0], &centres[1]).0 >= 8,
            "degree {degree}: {centres:?}"
        );
    }
}

/// An elongated splat turned 90 degrees about z by a quaternion of length
/// 2: it lies along y, as the normalised rotation says.
#[test]
fn an_elongated_splat_turned_by_a_long_quaternion() {
    let s = std::f64::consts::FRAC_1_SQRT_2 * 2.0;
    let g = [splat(
        [0.0, 0.0, 0.0],
        [0.6, 0.05, 0.05],
        [s, 0.0, 0.0, s],
        0.9,
        [1.0, 1.0, 1.0],
    )];
    let (w, h) = (64, 64);
    let want = reference(&g, &front(), w, h, [0.0; 3]);
    let got = ours(&g, &front(), w, h, [0.0; 3]);
    assert!(diff(&want, &got).0 <= 2);
    // Lit along the column through the centre, dark along the row.
    let at = |x: usize, y: usize| got[(y * w + x) * 3];
    assert!(
        at(32, 20) > 80 && at(20, 32) < 5,
        "{} {}",
        at(32, 20),
        at(20, 32)
    );
}

/// A random scene of 5,000 splats with SH degree 3, small and large:
/// mean difference 1/255 or less, and the same bytes on one thread.
#[test]
fn a_random_scene_of_five_thousand_splats_matches() {
    let mut next = meshlight_testkit::uniform(0x2545_f491_4f6c_dd1d);
    let splats: Vec<Raw> = (0..5000)
        .map(|_| {
            // The splat's 60 values, drawn in one go.
            let mut v: Vec<f64> = (0..60).map(|_| next()).collect();
            let mut next = move || v.pop().expect("enough values");
            let r = |x: f64| x * 2.0 - 1.0;
            let pos = [r(next()) * 1.2, r(next()) * 0.9, r(next()) * 1.0];
            let size = 0.005 + 0.08 * next().powi(2);
            let sigma = [
                size * (0.3 + next()),
                size * (0.3 + next()),
                size * (0.3 + next()),
            ];
            let rot = [r(next()), r(next()), r(next()), r(next())];
            let dc = [r(next()) * 1.5, r(next()) * 1.5, r(next()) * 1.5];
            let rest = (0..45).map(|_| 0.3 * (next() * 2.0 - 1.0)).collect();
            Raw {
                rest,
                ..splat(pos, sigma, rot, 0.05 + 0.9 * next(), dc)
            }
        })
        .collect();
    let (w, h) = (160, 120);
    let bg = [0.2, 0.2, 0.2];
    let want = reference(&splats, &front(), w, h, bg);
    let got = ours(&splats, &front(), w, h, bg);
    let (max, mean) = diff(&want, &got);
    assert!(mean <= 1.0, "mean {mean}/255 (largest {max})");
    assert!(covered(&want, bg) > w * h / 2);
    let one = rayon::ThreadPoolBuilder::new()
        .num_threads(1)
        .build()
        .unwrap();
    assert_eq!(one.install(|| ours(&splats, &front(), w, h, bg)), got);
}
