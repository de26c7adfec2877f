//! Estimated point-cloud normals against the exact ones.
//!
//! The accuracy test samples a smooth closed surface here (a torus with a
//! gentle bump, R = 1, r = 0.35 + 0.04 sin 13u sin 7v), with its exact
//! outward normals, without noise and with noise 0.002 along the normal: at
//! least 98% of the estimates must be within 10 degrees, sign included.
//!
//! The benchmark clouds of ../shared/bench/genmesh.py add a ripple,
//! 0.01 sin(97u + 53v), whose curvature radius is about 0.003: the exact
//! normal turns by a radian over 0.003 units, so no estimate from a
//! neighbourhood of points can follow it at any density a file holds (at 1M
//! points, 16 neighbours span 0.009). The agreement with genmesh's clouds
//! is checked on its `--smooth` ones, which leave the ripple out.

use std::process::Command;

use glam::Vec3;
use meshlight_mesh::{EstimateOptions, estimate_normals};

/// A cloud of `genmesh.py cloud` (an independent generator: numpy's
/// sampling of the same bumpy torus) with its exact normals; `smooth`
/// leaves out the ripple that no estimator can follow.
fn cloud(points: &str, noise: &str, smooth: bool) -> (Vec<Vec3>, Vec<Vec3>) {
    let genmesh = concat!(
        env!("CARGO_MANIFEST_DIR"),
        "/../../../shared/bench/genmesh.py"
    );
    assert!(
        std::path::Path::new(genmesh).is_file(),
        "missing {genmesh} (../shared beside the checkout)"
    );
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("cloud.ply");
    let status = Command::new("python3")
        .args([
            genmesh,
            "cloud",
            "--points",
            points,
            "--normals",
            "--noise",
            noise,
            "--seed",
            "7",
        ])
        .args(smooth.then_some("--smooth"))
        .arg("--out")
        .arg(&out)
        .stdout(std::process::Stdio::null())
        .status()
        .expect("python3 with numpy (.ci/run installs it)");
    assert!(status.success());
    let bytes = std::fs::read(&out).unwrap();
    let (_, ply, _) = meshlight_ply::read_mesh(&bytes, &meshlight_ply::ReadOptions::new()).unwrap();
    let p = ply.positions.iter().map(|p| Vec3::from_array(*p)).collect();
    let n = ply
        .normals
        .unwrap()
        .iter()
        .map(|n| Vec3::from_array(*n))
        .collect();
    (p, n)
}

fn share_within(estimated: &[Vec3], exact: &[Vec3], degrees: f32) -> f64 {
    let cos = degrees.to_radians().cos();
    let good = estimated
        .iter()
        .zip(exact)
        .filter(|(a, b)| a.dot(**b) >= cos)
        .count();
    good as f64 / exact.len() as f64
}

/// The smooth test surface at parameters (u, v).
fn torus(u: f64, v: f64) -> glam::DVec3 {
    let tube = 0.35 + 0.04 * (13.0 * u).sin() * (7.0 * v).sin();
    let ring = 1.0 + tube * v.cos();
    glam::DVec3::new(ring * u.cos(), ring * u.sin(), tube * v.sin())
}

/// `n` points spread evenly over the smooth torus (by rejection on the area
/// element), with exact outward normals, moved along them by a Gaussian of
/// standard deviation `noise`. A fixed xorshift generator: the same points
/// every run.
fn smooth_cloud(n: usize, noise: f64) -> (Vec<Vec3>, Vec<Vec3>) {
    let mut state = 0x9e37_79b9_7f4a_7c15u64;
    let mut uniform = move || {
        state ^= state << 13;
        state ^= state >> 7;
        state ^= state << 17;
        (state >> 11) as f64 / (1u64 << 53) as f64
    };
    let tau = std::f64::consts::TAU;
    let (mut points, mut normals) = (Vec::with_capacity(n), Vec::with_capacity(n));
    while points.len() < n {
        let (u, v) = (uniform() * tau, uniform() * tau);
        // |dp/du x dp/dv| is at most about (1.39) (0.40) here.
        let h = 1e-6;
        let du = (torus(u + h, v) - torus(u - h, v)) / (2.0 * h);
        let dv = (torus(u, v + h) - torus(u, v - h)) / (2.0 * h);
        let cross = du.cross(dv);
        if uniform() * 0.6 > cross.length() {
            continue;
        }
        let p = torus(u, v);
        let mut nrm = cross.normalize();
        let centre = glam::DVec3::new(u.cos(), u.sin(), 0.0);
        if nrm.dot(p - centre) < 0.0 {
            nrm = -nrm;
        }
        // Box-Muller.
        let g = (-2.0 * uniform().max(1e-300).ln()).sqrt() * (tau * uniform()).cos();
        points.push((p + nrm * noise * g).as_vec3());
        normals.push(nrm.as_vec3());
    }
    (points, normals)
}

#[test]
fn estimates_match_the_exact_normals_of_a_smooth_closed_surface() {
    for noise in [0.0, 0.002] {
        let (points, exact) = smooth_cloud(100_000, noise);
        let est = estimate_normals(&points, &EstimateOptions::default());
        assert_eq!(est.normals.len(), points.len());
        let share = share_within(&est.normals, &exact, 10.0);
        let flipped = est
            .normals
            .iter()
            .zip(&exact)
            .filter(|(a, b)| a.dot(**b) < 0.0)
            .count();
        assert!(
            share >= 0.98,
            "noise {noise}: {:.2}% within 10 degrees ({flipped} facing the wrong way)",
            share * 100.0
        );
        // Every normal is unit length.
        assert!(est.normals.iter().all(|n| (n.length() - 1.0).abs() < 1e-4));
    }
}

#[test]
fn genmesh_smooth_clouds_agree_with_their_exact_normals() {
    // genmesh.py's smooth torus (no ripple) with its own exact normals, at
    // 100K points: as on the torus above, 98% within 10 degrees, sign
    // included.
    for noise in ["0", "0.002"] {
        let (points, exact) = cloud("100K", noise, true);
        let est = estimate_normals(&points, &EstimateOptions::default());
        let share = share_within(&est.normals, &exact, 10.0);
        assert!(
            share >= 0.98,
            "genmesh smooth cloud, noise {noise}: {:.1}% within 10 degrees",
            share * 100.0
        );
    }
}

#[test]
fn a_viewpoint_decides_the_sign() {
    // A flat square scanned from above (z = +5): every normal must point up.
    let points: Vec<Vec3> = (0..4900)
        .map(|i| Vec3::new((i % 70) as f32 * 0.01, (i / 70) as f32 * 0.01, 0.0))
        .collect();
    let up = EstimateOptions {
        viewpoint: Some(Vec3::new(0.3, 0.3, 5.0)),
        ..EstimateOptions::default()
    };
    let est = estimate_normals(&points, &up);
    assert!(est.normals.iter().all(|n| (*n - Vec3::Z).length() < 1e-4));
    let down = EstimateOptions {
        viewpoint: Some(Vec3::new(0.3, 0.3, -5.0)),
        ..EstimateOptions::default()
    };
    let est = estimate_normals(&points, &down);
    assert!(est.normals.iter().all(|n| (*n + Vec3::Z).length() < 1e-4));
}

#[test]
fn the_same_normals_for_any_thread_count() {
    let (points, _) = cloud("30K", "0.002", false);
    let run = |threads| {
        rayon::ThreadPoolBuilder::new()
            .num_threads(threads)
            .build()
            .unwrap()
            .install(|| estimate_normals(&points, &EstimateOptions::default()).normals)
    };
    let one = run(1);
    assert_eq!(one, run(3));
}

/// A fixed xorshift: uniform in [0, 1), the same every run.
fn uniform(seed: u64) -> impl FnMut() -> f32 {
    let mut s = seed;
    move || {
        s ^= s << 13;
        s ^= s >> 7;
        s ^= s << 17;
        (s >> 40) as f32 / (1u64 << 24) as f32
    }
}

/// A square grid of `n` x `n` points `spacing` apart in the plane y = 0.
fn xz_grid(n: usize, spacing: f32) -> Vec<Vec3> {
    (0..n * n)
        .map(|i| Vec3::new((i % n) as f32 * spacing, 0.0, (i / n) as f32 * spacing))
        .collect()
}

#[test]
fn a_radius_just_under_the_spacing_finds_no_neighbour_and_just_over_finds_four() {
    // Points 0.5 apart: the nearest are at 0.5 (squared 0.25), the next at
    // 0.707. Within 0.49 there is nothing, so every point falls back to +z;
    // within 0.51 each has its 2 to 4 grid neighbours, which span the plane
    // y = 0: every normal is +-y. (A radius compared with the squared
    // distance unsquared, 0.25 < 0.49, would find them both times.)
    let points = xz_grid(20, 0.5);
    let with = |r: f32| {
        estimate_normals(
            &points,
            &EstimateOptions {
                radius: Some(r),
                ..EstimateOptions::default()
            },
        )
    };
    let under = with(0.49);
    assert_eq!(under.fallbacks, points.len());
    // The fallback is +z, turned to -z for the points the global sign
    // turns away from the centroid.
    assert!(under.normals.iter().all(|n| n.z.abs() == 1.0));
    let over = with(0.51);
    assert_eq!(over.fallbacks, 0);
    assert!(
        over.normals.iter().all(|n| n.y.abs() > 0.9999),
        "{:?}",
        over.normals.iter().find(|n| n.y.abs() <= 0.9999)
    );
    // Far past it (16 neighbours within 1.5 world units, the 4 x 4 block
    // around a point reaching 1.06): the same plane.
    let wide = with(1.5);
    assert_eq!(wide.fallbacks, 0);
    assert!(wide.normals.iter().all(|n| n.y.abs() > 0.9999));
}

/// `n` points spread uniformly over the surface of the cube [-1, 1]^3,
/// moved along the normal by up to +-`noise`, and each one's exact outward
/// normal (its face's).
fn cube_cloud(n: usize, noise: f32) -> (Vec<Vec3>, Vec<Vec3>) {
    let mut next = uniform(0x2545_f491_4f6c_dd1d);
    (0..n)
        .map(|i| {
            let face = i % 6;
            let (a, b) = (next() * 2.0 - 1.0, next() * 2.0 - 1.0);
            let s = if face < 3 { 1.0 } else { -1.0 };
            let h = s + (next() * 2.0 - 1.0) * noise;
            match face % 3 {
                0 => (Vec3::new(h, a, b), Vec3::X * s),
                1 => (Vec3::new(a, h, b), Vec3::Y * s),
                _ => (Vec3::new(a, b, h), Vec3::Z * s),
            }
        })
        .unzip()
}

#[test]
fn a_cube_surface_cloud_gets_outward_normals() {
    // Flat faces meeting at 90 degrees. With noise, the principal axes'
    // raw signs vary from point to point, so the spanning tree must weigh an
    // edge by 1 - |n_i . n_j|: a sign flip (n . n = -1) costs nothing, and
    // the propagation runs along each face before it crosses an edge.
    // Measured at 60,000 points: none inwards without noise or with noise
    // +-0.007 (a third of the spacing); with the weight's abs dropped, the
    // noisy cloud gets 3,374 inwards.
    for noise in [0.0, 0.007] {
        let (points, exact) = cube_cloud(60_000, noise);
        let est = estimate_normals(&points, &EstimateOptions::default());
        let inward = est
            .normals
            .iter()
            .zip(&exact)
            .filter(|(a, b)| a.dot(**b) <= 0.0)
            .count();
        assert!(
            inward * 100 <= points.len(),
            "noise {noise}: {inward} of {} normals face inwards",
            points.len()
        );
        // Away from the edges the plane is exact: a neighbourhood of 16
        // reaches about 0.045 here, so a band of that width beside each of
        // the 12 edges (about 9% of the area) mixes two faces. Measured:
        // 94.4% and 93.5% within 10 degrees.
        let within = share_within(&est.normals, &exact, 10.0);
        assert!(
            within >= 0.90,
            "noise {noise}: {:.1}% within 10 degrees",
            within * 100.0
        );
    }
}
