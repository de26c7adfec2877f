//! Golden images: a few corpus models rendered small, compared with PNGs kept
//! in `tests/golden/`.
//!
//! Tolerances: the renderer is deterministic, so on one machine the bytes are
//! identical. Across compilers and CPUs, `powf` and float contraction may move
//! a channel by a unit or two, and a silhouette pixel may go to the other
//! triangle. Each image therefore allows a mean absolute difference of at most
//! `MEAN` (in 1/255 units, over all channels) and at most `MAX_PIXELS` pixels
//! that differ by more than 8/255 in some channel.
//!
//! To regenerate after an intended change, run
//! `MESHLIGHT_BLESS=1 cargo test -p meshlight-cli --test golden`, look at the
//! new images, and commit them.

mod common;

use std::path::PathBuf;

use common::{corpus, mean_abs_diff, meshlight, read_png};

const MEAN: f64 = 0.5;
const MAX_PIXELS: usize = 8;

fn golden_dir() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("tests/golden")
}

fn check(name: &str, mesh: &str, args: &[&str]) {
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join(format!("{name}.png"));
    let input = corpus(mesh);
    let mut all = vec![
        "render",
        input.to_str().unwrap(),
        "-o",
        out.to_str().unwrap(),
    ];
    all.extend_from_slice(args);
    let run = meshlight(&all);
    assert!(
        run.status.success(),
        "{}",
        String::from_utf8_lossy(&run.stderr)
    );
    let golden = golden_dir().join(format!("{name}.png"));
    if std::env::var_os("MESHLIGHT_BLESS").is_some() {
        std::fs::copy(&out, &golden).unwrap();
        return;
    }
    let (a, b) = (read_png(&out), read_png(&golden));
    assert_eq!((a.0, a.1), (b.0, b.1), "{name}: size");
    let mean = mean_abs_diff(&a.2, &b.2);
    let bad =
        a.2.chunks(3)
            .zip(b.2.chunks(3))
            .filter(|(p, q)| p.iter().zip(q.iter()).any(|(x, y)| x.abs_diff(*y) > 8))
            .count();
    assert!(
        mean <= MEAN && bad <= MAX_PIXELS,
        "{name}: mean difference {mean:.3}/255, {bad} pixels off by more than 8/255"
    );
}

#[test]
fn bunny_phong() {
    check(
        "bunny_phong",
        "stanford/bun_zipper.ply",
        &["--size", "160x120"],
    );
}

#[test]
fn cow_flat_perspective() {
    check(
        "cow_flat",
        "burkardt/cow.ply",
        &["--size", "160x120", "--shading", "flat", "--azimuth", "-40"],
    );
}

#[test]
fn coloured_tree_gouraud() {
    check(
        "tree_gouraud",
        "blender/znoraka_c_autumntree_colors.ply",
        &[
            "--size",
            "160x120",
            "--shading",
            "gouraud",
            "--specular",
            "phong",
        ],
    );
}

#[test]
fn airplane_orthographic_supersampled() {
    check(
        "airplane_ortho",
        "burkardt/airplane.ply",
        &[
            "--size",
            "160x120",
            "--projection",
            "orthographic",
            "--samples",
            "3",
            "--elevation",
            "60",
            "--gamma",
            "2.2",
        ],
    );
}
