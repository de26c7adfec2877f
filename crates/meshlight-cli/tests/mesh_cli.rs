//! `convert` with the mesh pipeline, and `info`'s mesh checks, end to end.

mod common;

use std::path::PathBuf;
use std::process::Output;

use common::{corpus, meshlight};

use serde_json::Value;

fn info(path: &std::path::Path) -> Value {
    let out = meshlight(&["info", "--json", path.to_str().expect("utf-8")]);
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    serde_json::from_slice(&out.stdout).expect("json")
}

fn cube() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("../../testdata/ply/lecture_cube.ply")
}

fn convert(args: &[&str]) -> (Output, Value, tempfile::TempDir) {
    let dir = tempfile::tempdir().expect("tempdir");
    let out = dir.path().join("out.ply");
    let mut all = vec!["--timings", "json", "convert"];
    all.extend_from_slice(args);
    all.push(out.to_str().expect("utf-8"));
    let run = meshlight(&all);
    assert!(
        run.status.success(),
        "{}",
        String::from_utf8_lossy(&run.stderr)
    );
    let v = info(&out);
    (run, v, dir)
}

fn property_names(v: &Value, element: usize) -> Vec<String> {
    v["elements"][element]["properties"]
        .as_array()
        .expect("properties")
        .iter()
        .map(|p| p["name"].as_str().expect("name").to_owned())
        .collect()
}

#[test]
fn cube_flat_crease_and_smooth() {
    let c = cube();
    let c = c.to_str().expect("utf-8");
    // Flat: one normal per face, so 24 vertices, 12 triangles.
    let (run, v, _d) = convert(&[c, "--triangulate", "--normals", "flat"]);
    assert_eq!(v["mesh"]["vertices"], 24);
    assert_eq!(v["mesh"]["triangles"], 12);
    assert_eq!(v["mesh"]["face_sizes"], serde_json::json!({"3": 12}));
    assert_eq!(property_names(&v, 0), ["x", "y", "z", "nx", "ny", "nz"]);
    assert_eq!(
        v["mesh"]["analysis"]["normals_agreement"]["max_degrees"]
            .as_f64()
            .map(|d| d < 1e-3),
        Some(true)
    );
    let timings: Value = serde_json::from_str(
        String::from_utf8_lossy(&run.stderr)
            .lines()
            .last()
            .expect("timings"),
    )
    .expect("json");
    assert!(
        timings["tessellate_ms"].is_number() && timings["normals_ms"].is_number(),
        "{timings}"
    );
    // Crease 30 keeps the faces flat; crease 180 averages the corners.
    let (_, v, _d) = convert(&[c, "--triangulate", "--normals", "smooth", "--crease", "30"]);
    assert_eq!(v["mesh"]["vertices"], 24);
    let (_, v, _d) = convert(&[c, "--triangulate", "--normals", "smooth", "--crease", "180"]);
    assert_eq!(v["mesh"]["vertices"], 8);
    let (_, v, _d) = convert(&[
        c,
        "--normals",
        "smooth",
        "--weighting",
        "angle",
        "--format",
        "ascii",
    ]);
    assert_eq!(
        v["mesh"]["face_sizes"],
        serde_json::json!({"4": 6}),
        "polygons stay polygons without --triangulate"
    );
    assert_eq!(v["mesh"]["vertices"], 8);
}

#[test]
fn smooth_normals_written_for_the_bunny_agree_with_info() {
    let bunny = corpus("stanford/bun_zipper.ply");
    let (_, v, _d) = convert(&[
        bunny.to_str().expect("utf-8"),
        "--triangulate",
        "--normals",
        "smooth",
    ]);
    assert_eq!(v["mesh"]["vertices"], 35947);
    assert_eq!(v["mesh"]["faces"], 69451);
    assert_eq!(v["mesh"]["normals"], true);
    // info recomputes area-weighted normals and compares them with the file's own.
    let agree = &v["mesh"]["analysis"]["normals_agreement"];
    assert!(
        agree["max_degrees"].as_f64().expect("max") < 0.05,
        "{agree}"
    );
    assert_eq!(agree["flipped"], 0);
}

#[test]
fn degenerate_faces_are_reported_by_info_and_dropped_by_convert() {
    let dir = tempfile::tempdir().expect("tempdir");
    let src = dir.path().join("degenerate.ply");
    std::fs::write(
        &src,
        "ply\nformat ascii 1.0\nelement vertex 4\nproperty float x\nproperty float y\nproperty float z\n\
         element face 4\nproperty list uchar int vertex_indices\nend_header\n\
         0 0 0\n1 0 0\n0 1 0\n2 0 0\n3 0 1 2\n3 0 0 1\n3 0 1 3\n4 0 1 1 2\n",
    )
    .expect("write");
    let v = info(&src);
    assert_eq!(v["mesh"]["degenerate_faces"], 2);
    let t = &v["mesh"]["analysis"]["tessellation"];
    assert_eq!(
        (
            t["dropped_too_few_vertices"].as_u64(),
            t["dropped_zero_area"].as_u64()
        ),
        (Some(1), Some(1))
    );
    let out = dir.path().join("clean.ply");
    let run = meshlight(&[
        "convert",
        src.to_str().expect("utf-8"),
        out.to_str().expect("utf-8"),
        "--triangulate",
    ]);
    assert!(run.status.success());
    let note = String::from_utf8_lossy(&run.stderr);
    assert!(
        note.contains("4 faces -> 2 triangles; 2 degenerate faces dropped"),
        "{note}"
    );
    assert_eq!(info(&out)["mesh"]["triangles"], 2);
}

#[test]
fn files_with_their_own_normals_are_checked_and_kept() {
    let file = corpus("stanford/bun000_vcglib_meshed.ply");
    let v = info(&file);
    let agree = &v["mesh"]["analysis"]["normals_agreement"];
    assert!(
        agree["compared"].as_u64().expect("compared") > 40_000,
        "{agree}"
    );
    assert!(
        agree["mean_degrees"].as_f64().expect("mean") < 5.0,
        "{agree}"
    );
    let (_, kept, _d) = convert(&[file.to_str().expect("utf-8"), "--triangulate"]);
    // --normals keep (the default): the file's normals are written unchanged.
    assert_eq!(
        kept["mesh"]["analysis"]["normals_agreement"]["mean_degrees"],
        agree["mean_degrees"]
    );
    let (_, none, _d) = convert(&[file.to_str().expect("utf-8"), "--normals", "none"]);
    assert_eq!(none["mesh"]["normals"], false);
}

#[test]
fn bad_crease_angles_are_usage_errors() {
    let c = cube();
    let run = meshlight(&[
        "convert",
        c.to_str().expect("utf-8"),
        "/tmp/never.ply",
        "--crease",
        "200",
    ]);
    assert_eq!(run.status.code(), Some(1));
    assert!(String::from_utf8_lossy(&run.stderr).contains("--crease"));
    let run = meshlight(&[
        "convert",
        c.to_str().expect("utf-8"),
        "/tmp/never.ply",
        "--weighting",
        "volume",
    ]);
    assert_eq!(run.status.code(), Some(2));
}

/// Face colours survive the mesh pipeline: each triangle cut from a polygon
/// takes the polygon's colour, and a crease split keeps every face's. What the
/// pipeline does not write is named in a note, and it is not a failure.
#[test]
fn face_colours_are_kept_and_what_is_not_written_is_named() {
    let dir = tempfile::tempdir().expect("tempdir");
    let src = dir.path().join("coloured.ply");
    std::fs::write(
        &src,
        "ply\nformat ascii 1.0\nelement vertex 5\nproperty float x\nproperty float y\n\
         property float z\nproperty float confidence\nelement face 2\n\
         property list uchar int vertex_indices\nproperty uchar red\nproperty uchar green\n\
         property uchar blue\nproperty int flags\nelement camera 1\nproperty float f\nend_header\n\
         0 0 0 1\n1 0 0 1\n1 1 0 1\n0 1 0 1\n0.5 0.5 1 1\n\
         4 0 1 2 3 10 20 30 7\n3 0 1 4 200 100 50 8\n1.5\n",
    )
    .expect("write");
    let read_faces = |path: &std::path::Path| -> Vec<(usize, [u64; 3])> {
        let text = std::fs::read_to_string(path).expect("read");
        let body = text.split("end_header\n").nth(1).expect("body");
        body.lines()
            .filter(|l| l.split_whitespace().count() >= 7)
            .map(|l| {
                let f: Vec<u64> = l
                    .split_whitespace()
                    .map(|x| x.parse().expect("int"))
                    .collect();
                let k = f[0] as usize;
                (k, [f[k + 1], f[k + 2], f[k + 3]])
            })
            .collect()
    };
    for args in [
        vec!["--triangulate"],
        vec!["--triangulate", "--crease", "30"],
        vec!["--crease", "30"],
    ] {
        let out = dir.path().join("out.ply");
        let mut all = vec!["convert", src.to_str().expect("utf-8")];
        all.extend(&args);
        all.extend(["--format", "ascii", out.to_str().expect("utf-8")]);
        let run = meshlight(&all);
        let stderr = String::from_utf8_lossy(&run.stderr);
        assert!(run.status.success(), "{args:?}: {stderr}");
        assert!(
            stderr.contains("not written: vertex.confidence, face.flags, element camera (1 row)"),
            "{args:?}: {stderr}"
        );
        let faces = read_faces(&out);
        let want: Vec<(usize, [u64; 3])> = if args.contains(&"--triangulate") {
            vec![(3, [10, 20, 30]), (3, [10, 20, 30]), (3, [200, 100, 50])]
        } else {
            vec![(4, [10, 20, 30]), (3, [200, 100, 50])]
        };
        assert_eq!(faces, want, "{args:?}");
    }
}
