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
//! new images, and commit them. A blessing run writes every image and then
//! fails, so that it can never pass as a check.

mod common;

use std::path::PathBuf;

use common::{corpus, mean_abs_diff, meshlight, read_png};

const MEAN: f64 = 0.5;
const MAX_PIXELS: usize = 8;

fn golden_dir() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("tests/golden")
}

fn check(name: &str, mesh: &str, args: &[&str]) {
    check_with_scene(name, mesh, None, args);
}

fn check_with_scene(name: &str, mesh: &str, scene: Option<&str>, args: &[&str]) {
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join(format!("{name}.png"));
    let input = corpus(mesh);
    let scene_file = dir.path().join("scene.toml");
    let mut all = vec![
        "render",
        input.to_str().unwrap(),
        "-o",
        out.to_str().unwrap(),
    ];
    if let Some(text) = scene {
        std::fs::write(&scene_file, text).unwrap();
        all.extend(["--scene", scene_file.to_str().unwrap()]);
    }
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
        panic!(
            "{name}: MESHLIGHT_BLESS is set, so {} was rewritten and nothing was checked; \
             look at it, commit it, and run again without MESHLIGHT_BLESS",
            golden.display()
        );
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

#[test]
fn bunny_point_and_spot_lights_phong_specular() {
    // A warm point light with attenuation to the upper right, a narrow blue
    // spot from the left with a cos^e falloff, a little ambient; Phong's
    // mirror-vector highlight (not the default Blinn-Phong).
    let scene = r#"
[render]
specular_model = "phong"

[[light]]
type = "point"
position = [1.6, 1.4, 1.8]
intensity = [1.0, 0.85, 0.6]
ambient = 0.15
attenuation = [1.0, 0.1, 0.02]

[[light]]
type = "spot"
position = [-2.0, 0.5, 1.5]
direction = [1.0, -0.2, -0.8]
cutoff = 25.0
exponent = 8.0
intensity = [0.3, 0.5, 1.0]
"#;
    check_with_scene(
        "bunny_point_spot_phong",
        "stanford/bun_zipper.ply",
        Some(scene),
        &["--size", "160x120"],
    );
}
