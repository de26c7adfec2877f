//! Vertex normals on the Stanford bunny, with each weighting, against an
//! independent reference: `reference_normals.py`, plain numpy sums in
//! float64 (cross products; unit normals times corner angles; unit normals).
//! They must agree to within 1e-4.

mod common;

use std::process::Command;

use glam::Vec3;
use meshlight_mesh::{FALLBACK_NORMAL, NormalWeighting, PolyMesh, vertex_normals};

#[test]
fn bunny_area_normals_match_the_numpy_reference() {
    check("area", NormalWeighting::Area);
}

#[test]
fn bunny_angle_normals_match_the_numpy_reference() {
    check("angle", NormalWeighting::Angle);
}

#[test]
fn bunny_uniform_normals_match_the_numpy_reference() {
    check("uniform", NormalWeighting::Uniform);
}

fn check(name: &str, weighting: NormalWeighting) {
    let corpus = common::corpus_dir();
    let bunny = corpus.join("stanford/bun_zipper.ply");
    assert!(bunny.is_file(), "missing {} (see .ci/run)", bunny.display());
    let dir = std::env::temp_dir().join(format!("meshlight-ref-{name}-{}", std::process::id()));
    std::fs::create_dir_all(&dir).expect("temp dir");
    let out = dir.join("normals.txt");
    let script = concat!(env!("CARGO_MANIFEST_DIR"), "/tests/reference_normals.py");
    let status = Command::new("python3")
        .args([
            script,
            bunny.to_str().expect("utf-8"),
            out.to_str().expect("utf-8"),
            name,
        ])
        .status()
        .expect("python3 must be installed (with numpy; .ci/run installs it)");
    assert!(status.success(), "reference script failed");
    let reference: Vec<Vec3> = std::fs::read_to_string(&out)
        .expect("reference output")
        .lines()
        .map(|l| {
            let v: Vec<f32> = l
                .split_whitespace()
                .map(|x| x.parse().expect("float"))
                .collect();
            Vec3::new(v[0], v[1], v[2])
        })
        .collect();
    let _ = std::fs::remove_dir_all(&dir);

    let bytes = std::fs::read(&bunny).expect("bunny");
    let (_, ply, _) =
        meshlight_ply::read_mesh(&bytes, &meshlight_ply::ReadOptions::new()).expect("read");
    let mesh = PolyMesh::from_ply(ply).expect("mesh");
    let ours = vertex_normals(mesh.positions(), mesh.faces(), weighting);
    assert_eq!(ours.normals.len(), reference.len());
    let unused = reference.iter().filter(|r| **r == Vec3::ZERO).count();
    assert_eq!(
        ours.fallbacks, unused,
        "vertices with no faces take the fallback"
    );
    let mut worst = 0.0f32;
    for (i, (a, r)) in ours.normals.iter().zip(&reference).enumerate() {
        if *r == Vec3::ZERO {
            assert_eq!(*a, FALLBACK_NORMAL, "vertex {i}");
            continue;
        }
        worst = worst.max((*a - *r).abs().max_element());
    }
    assert!(
        worst <= 1e-4,
        "{name}: largest component difference {worst}"
    );
}
