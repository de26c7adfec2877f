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
//! points, 16 neighbours span 0.009). `genmesh_cloud_agreement` prints the
//! share there without asserting it.

use std::process::Command;

use glam::Vec3;
use meshlight_mesh::{EstimateOptions, estimate_normals};

fn cloud(points: &str, noise: &str) -> (Vec<Vec3>, Vec<Vec3>) {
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
            "--out",
        ])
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
fn genmesh_cloud_agreement() {
    // Printed, not asserted (see the top of this file).
    for noise in ["0", "0.002"] {
        let (points, exact) = cloud("100K", noise);
        let est = estimate_normals(&points, &EstimateOptions::default());
        let axis = est
            .normals
            .iter()
            .zip(&exact)
            .filter(|(a, b)| a.dot(**b).abs() >= 10f32.to_radians().cos())
            .count() as f64
            / exact.len() as f64;
        eprintln!(
            "genmesh cloud 100K noise {noise}: {:.1}% within 10 degrees with sign, {:.1}% as an axis",
            100.0 * share_within(&est.normals, &exact, 10.0),
            100.0 * axis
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
    let (points, _) = cloud("30K", "0.002");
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
