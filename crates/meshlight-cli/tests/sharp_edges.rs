//! Small traps a new user hits: options that did nothing, an option that
//! always failed, a script that waited forever.

mod common;

use common::{meshlight, read_png};

/// One triangle in the z = 0 plane whose file normals are wrong (+x).
const WRONG_NORMALS: &str = "ply\nformat ascii 1.0\nelement vertex 3\nproperty float x\nproperty float y\nproperty float z\nproperty float nx\nproperty float ny\nproperty float nz\nelement face 1\nproperty list uchar int vertex_indices\nend_header\n0 0 0 1 0 0\n1 0 0 1 0 0\n0 1 0 1 0 0\n3 0 1 2\n";

/// The nx ny nz of every vertex of an ascii PLY with x y z nx ny nz.
fn normals_of(text: &str) -> Vec<[f32; 3]> {
    let body = text.split("end_header\n").nth(1).expect("a header");
    let count: usize = text
        .lines()
        .find_map(|l| l.strip_prefix("element vertex "))
        .expect("vertex element")
        .trim()
        .parse()
        .unwrap();
    body.lines()
        .take(count)
        .map(|l| {
            let v: Vec<f32> = l.split_whitespace().map(|x| x.parse().unwrap()).collect();
            [v[3], v[4], v[5]]
        })
        .collect()
}

#[test]
fn convert_weighting_and_crease_recompute_normals_as_render_does() {
    let dir = tempfile::tempdir().unwrap();
    let input = dir.path().join("wrong.ply");
    std::fs::write(&input, WRONG_NORMALS).unwrap();
    let out = dir.path().join("out.ply");
    let (i, o) = (input.to_str().unwrap(), out.to_str().unwrap());
    // Nothing asked: the file's normals are kept.
    let run = meshlight(&["convert", i, o, "--triangulate", "--format", "ascii"]);
    assert!(
        run.status.success(),
        "{}",
        String::from_utf8_lossy(&run.stderr)
    );
    let kept = normals_of(&std::fs::read_to_string(&out).unwrap());
    assert!(kept.iter().all(|n| *n == [1.0, 0.0, 0.0]), "{kept:?}");
    for flags in [["--weighting", "angle"], ["--crease", "30"]] {
        let run = meshlight(&[&["convert", i, o, "--format", "ascii"][..], &flags].concat());
        assert!(
            run.status.success(),
            "{}",
            String::from_utf8_lossy(&run.stderr)
        );
        let n = normals_of(&std::fs::read_to_string(&out).unwrap());
        assert_eq!(n.len(), 3);
        for v in n {
            assert!(
                v[0].abs() < 1e-6 && v[1].abs() < 1e-6 && (v[2] - 1.0).abs() < 1e-6,
                "{flags:?}: {v:?}"
            );
        }
    }
}

#[test]
fn render_normals_none_lights_each_face_with_its_own() {
    let dir = tempfile::tempdir().unwrap();
    let (none, flat) = (dir.path().join("none.png"), dir.path().join("flat.png"));
    let cube = ["render", "--example", "cube", "--size", "60x45"];
    let run = meshlight(
        &[
            &cube[..],
            &["-o", none.to_str().unwrap(), "--normals", "none"],
        ]
        .concat(),
    );
    assert!(
        run.status.success(),
        "{}",
        String::from_utf8_lossy(&run.stderr)
    );
    let run = meshlight(
        &[
            &cube[..],
            &["-o", flat.to_str().unwrap(), "--shading", "flat"],
        ]
        .concat(),
    );
    assert!(run.status.success());
    assert_eq!(read_png(&none), read_png(&flat));
    // Asking for interpolation with nothing to interpolate is a usage error.
    let run = meshlight(
        &[
            &cube[..],
            &[
                "-o",
                none.to_str().unwrap(),
                "--normals",
                "none",
                "--shading",
                "phong",
            ],
        ]
        .concat(),
    );
    assert_eq!(run.status.code(), Some(2));
    assert!(String::from_utf8_lossy(&run.stderr).contains("--shading flat"));
}

#[test]
fn a_screenshot_script_without_a_mesh_fails_at_once() {
    let dir = tempfile::tempdir().unwrap();
    let shot = dir.path().join("shot.png");
    // No display is needed: it fails before opening a window.
    let run = std::process::Command::new(env!("CARGO_BIN_EXE_meshlight"))
        .args(["view", "--screenshot-after", "3", shot.to_str().unwrap()])
        .env_remove("DISPLAY")
        .env_remove("WAYLAND_DISPLAY")
        .output()
        .unwrap();
    assert_eq!(
        run.status.code(),
        Some(2),
        "{}",
        String::from_utf8_lossy(&run.stderr)
    );
    assert!(String::from_utf8_lossy(&run.stderr).contains("--screenshot-after"));
    assert!(!shot.exists());
}

#[test]
fn a_gpu_render_without_a_session_says_no_error() {
    let dir = tempfile::tempdir().unwrap();
    let png = dir.path().join("gpu.png");
    let run = std::process::Command::new(env!("CARGO_BIN_EXE_meshlight"))
        .args([
            "render",
            "--example",
            "cube",
            "--size",
            "40x30",
            "--gpu",
            "-o",
        ])
        .arg(&png)
        .env_remove("XDG_RUNTIME_DIR")
        .env_remove("WAYLAND_DISPLAY")
        .env_remove("NODEVICE_SELECT")
        .output()
        .unwrap();
    let err = String::from_utf8_lossy(&run.stderr);
    assert!(run.status.success(), "{err}");
    assert!(!err.contains("error"), "a successful render says: {err}");
    assert!(png.exists());
}

#[test]
fn info_json_lists_the_first_ten_places_of_a_repeated_warning() {
    let dir = tempfile::tempdir().unwrap();
    let file = dir.path().join("blank.ply");
    // Twelve blank body lines: six after each of the first two rows.
    let blanks = "\n".repeat(6);
    let text = format!(
        "ply\nformat ascii 1.0\nelement vertex 3\nproperty float x\nproperty float y\nproperty float z\nend_header\n0 0 0\n{blanks}1 0 0\n{blanks}0 1 0\n"
    );
    std::fs::write(&file, text).unwrap();
    let run = meshlight(&["info", "--json", file.to_str().unwrap()]);
    assert!(
        run.status.success(),
        "{}",
        String::from_utf8_lossy(&run.stderr)
    );
    let v: serde_json::Value = serde_json::from_slice(&run.stdout).unwrap();
    let w = &v["warnings"][0];
    assert_eq!(w["occurrences"], 12);
    let lines: Vec<u64> = w["places"]
        .as_array()
        .unwrap()
        .iter()
        .map(|p| p["line"].as_u64().unwrap())
        .collect();
    // Lines 9-14 after row 0 (line 8), 16-21 after row 1 (line 15): the first ten.
    assert_eq!(lines, [9, 10, 11, 12, 13, 14, 16, 17, 18, 19]);
}

/// `convert --orient auto` alone changes the winding and nothing else: a
/// file without normals gets none (a cube written with smooth normals
/// renders as a blob), and the vertices stay as they were.
#[test]
fn convert_orient_alone_changes_only_the_winding() {
    let dir = tempfile::tempdir().unwrap();
    let cube = std::fs::read_to_string(concat!(
        env!("CARGO_MANIFEST_DIR"),
        "/../../testdata/ply/lecture_cube.ply"
    ))
    .unwrap();
    // One face wound the other way: 4 1 5 6 2 -> 4 2 6 5 1.
    let flipped = cube.replace("4 1 5 6 2\n", "4 2 6 5 1\n");
    assert_ne!(flipped, cube);
    let input = dir.path().join("flipped.ply");
    std::fs::write(&input, &flipped).unwrap();
    let run = meshlight(&[
        "convert",
        input.to_str().unwrap(),
        "-",
        "--format",
        "ascii",
        "--orient",
        "auto",
    ]);
    assert!(
        run.status.success(),
        "{}",
        String::from_utf8_lossy(&run.stderr)
    );
    let out = String::from_utf8(run.stdout).unwrap();
    assert!(!out.contains("property float nx"), "{out}");
    let body = |t: &str| t.split("end_header\n").nth(1).unwrap().to_owned();
    let (got, want) = (body(&out), body(&cube));
    let (gv, wv): (Vec<&str>, Vec<&str>) = (got.lines().collect(), want.lines().collect());
    let numbers =
        |l: &str| -> Vec<f32> { l.split_whitespace().map(|x| x.parse().unwrap()).collect() };
    for (g, w) in gv[..8].iter().zip(&wv[..8]) {
        assert_eq!(numbers(g), numbers(w), "the vertices are as they were");
    }
    // The flipped face is turned back (any rotation of its corners).
    let face = |l: &str| -> Vec<u32> {
        l.split_whitespace()
            .skip(1)
            .map(|x| x.parse().unwrap())
            .collect()
    };
    let same_cycle = |a: &[u32], b: &[u32]| {
        (0..a.len()).any(|r| a.iter().cycle().skip(r).take(a.len()).eq(b.iter()))
    };
    for (g, w) in gv[8..].iter().zip(&wv[8..]) {
        assert!(same_cycle(&face(g), &face(w)), "{g} against {w}");
    }
}
