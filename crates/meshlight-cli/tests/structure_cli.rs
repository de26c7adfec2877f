//! Strange mesh structure through every command: faces of 0 to 8
//! corners, repeated and out-of-range indices, NaN, infinite, huge and
//! tiny coordinates. Each command answers with a result (exit 0) or a
//! clear error (exit 1), never with a panic.

mod common;

use common::{meshlight, read_png};
use proptest::prelude::*;

/// An ascii PLY of these vertices and faces.
fn ply(vertices: &[[f32; 3]], faces: &[Vec<u32>]) -> String {
    let mut s = format!(
        "ply\nformat ascii 1.0\nelement vertex {}\nproperty float x\nproperty float y\nproperty float z\nelement face {}\nproperty list uchar int vertex_indices\nend_header\n",
        vertices.len(),
        faces.len()
    );
    for v in vertices {
        s.push_str(&format!("{:?} {:?} {:?}\n", v[0], v[1], v[2]));
    }
    for f in faces {
        s.push_str(&f.len().to_string());
        for i in f {
            s.push_str(&format!(" {i}"));
        }
        s.push('\n');
    }
    s
}

/// The lecture's cube (testdata), closed and wound outwards: its vertices
/// and faces.
fn cube() -> (Vec<[f32; 3]>, Vec<Vec<u32>>) {
    let path = concat!(
        env!("CARGO_MANIFEST_DIR"),
        "/../../testdata/ply/lecture_cube.ply"
    );
    let text = std::fs::read_to_string(path).unwrap();
    let body = text.split("end_header\n").nth(1).unwrap();
    let rows: Vec<Vec<f32>> = body
        .lines()
        .map(|l| l.split_whitespace().map(|x| x.parse().unwrap()).collect())
        .collect();
    let v = rows[..8].iter().map(|r| [r[0], r[1], r[2]]).collect();
    let f = rows[8..]
        .iter()
        .map(|r| r[1..].iter().map(|&i| i as u32).collect())
        .collect();
    (v, f)
}

/// Runs a command and checks it answered: exit 0 or 1, and no panic.
fn answers(args: &[&str]) -> std::process::Output {
    let out = meshlight(args);
    let err = String::from_utf8_lossy(&out.stderr);
    let code = out.status.code();
    assert!(
        matches!(code, Some(0 | 1)) && !err.contains("panicked") && !err.contains("internal error"),
        "{args:?}: exit {code:?}\n{err}"
    );
    out
}

#[test]
fn a_face_of_no_corners_is_dropped_by_every_command() {
    let dir = tempfile::tempdir().unwrap();
    let (v, f) = cube();
    let mut with = f.clone();
    with.insert(2, Vec::new());
    with.push(vec![3]);
    with.push(vec![6, 6]);
    let plain = dir.path().join("plain.ply");
    let odd = dir.path().join("odd.ply");
    std::fs::write(&plain, ply(&v, &f)).unwrap();
    std::fs::write(&odd, ply(&v, &with)).unwrap();
    let (p, o) = (plain.to_str().unwrap(), odd.to_str().unwrap());
    for args in [
        vec!["info", o],
        vec!["info", o, "--json"],
        vec!["convert", o, "-", "--format", "ascii", "--crease", "30"],
        vec!["convert", o, "-", "--format", "ascii", "--orient", "auto"],
    ] {
        let out = answers(&args);
        assert!(out.status.success(), "{args:?}");
    }
    // The closed cube stays closed: info says so, as for the plain cube.
    let closed = |path: &str| {
        let out = answers(&["info", path, "--json"]);
        let v: serde_json::Value = serde_json::from_slice(&out.stdout).unwrap();
        v["mesh"]["analysis"]["surface"].clone()
    };
    assert_eq!(closed(o)["closed"], true);
    assert_eq!(closed(o), closed(p));
    // And it renders as the cube without those faces, pixel for pixel, in
    // every shading mode.
    for shading in ["flat", "gouraud", "phong"] {
        let a = dir.path().join(format!("a-{shading}.png"));
        let b = dir.path().join(format!("b-{shading}.png"));
        for (input, out) in [(o, &a), (p, &b)] {
            let run = answers(&[
                "render",
                input,
                "-o",
                out.to_str().unwrap(),
                "--size",
                "64x48",
                "--shading",
                shading,
            ]);
            assert!(run.status.success());
        }
        assert_eq!(read_png(&a), read_png(&b), "{shading}");
    }
}

/// A coordinate: ordinary, huge, tiny, zero, or now and then NaN or infinite.
fn coordinate() -> impl Strategy<Value = f32> {
    prop_oneof![
        12 => -2.0f32..2.0,
        1 => prop_oneof![Just(3.0e38f32), Just(-3.0e38f32), Just(1.0e30f32)],
        1 => prop_oneof![Just(1.0e-38f32), Just(1.0e-45f32), Just(1.0e-20f32)],
        1 => Just(0.0f32),
        1 => prop_oneof![Just(f32::NAN), Just(f32::INFINITY), Just(f32::NEG_INFINITY)],
    ]
}

/// Vertices (after a closed cube or not) and faces of 0 to 8 corners,
/// some repeated, one index in 40 past the end.
fn mesh() -> impl Strategy<Value = (Vec<[f32; 3]>, Vec<Vec<u32>>)> {
    (
        any::<bool>(),
        prop::collection::vec([coordinate(), coordinate(), coordinate()], 0..10),
    )
        .prop_flat_map(|(core, extra)| {
            let (mut v, base) = if core {
                cube()
            } else {
                (Vec::new(), Vec::new())
            };
            v.extend(extra);
            let n = v.len() as u32;
            let corner = (0..n + 1, 0..40u8).prop_map(move |(i, r)| match r {
                0 => n + i,
                _ => i.min(n.saturating_sub(1)),
            });
            let faces = prop::collection::vec(prop::collection::vec(corner, 0..=8), 0..10);
            (Just(v), Just(base), faces)
        })
        .prop_map(|(v, mut base, extra)| {
            base.extend(extra);
            (v, base)
        })
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(40))]

    #[test]
    fn every_command_answers_strange_structure((v, f) in mesh()) {
        let dir = tempfile::tempdir().unwrap();
        let input = dir.path().join("m.ply");
        std::fs::write(&input, ply(&v, &f)).unwrap();
        let i = input.to_str().unwrap();
        let png = dir.path().join("m.png");
        let out = dir.path().join("out.ply");
        answers(&["info", i]);
        answers(&["render", i, "-o", png.to_str().unwrap(), "--size", "32x24"]);
        answers(&["render", i, "-o", png.to_str().unwrap(), "--size", "32x24", "--shading", "flat", "--crease", "0", "--shadows"]);
        answers(&["convert", i, out.to_str().unwrap(), "--orient", "auto", "--crease", "30"]);
    }
}

/// Faces, but none with three corners: `render` says there is nothing to
/// draw (exit 1, naming the file), on the CPU as on the GPU, rather than
/// writing an empty picture.
#[test]
fn a_mesh_of_only_degenerate_faces_is_nothing_to_draw() {
    let dir = tempfile::tempdir().unwrap();
    let (v, _) = cube();
    let input = dir.path().join("flat.ply");
    std::fs::write(
        &input,
        ply(&v, &[vec![], vec![1], vec![2, 3], vec![4, 4, 4]]),
    )
    .unwrap();
    let png = dir.path().join("x.png");
    for gpu in [false, true] {
        let mut args = vec![
            "render",
            input.to_str().unwrap(),
            "-o",
            png.to_str().unwrap(),
            "--size",
            "32x24",
        ];
        if gpu {
            args.push("--gpu");
        }
        let out = answers(&args);
        let err = String::from_utf8_lossy(&out.stderr);
        assert_eq!(out.status.code(), Some(1), "{err}");
        assert!(err.contains("flat.ply: nothing to draw"), "{err}");
        assert!(!png.exists());
    }
}
