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
    assert_eq!(run.status.code(), Some(2));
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

/// The mesh pipeline keeps what it does not use: vertex properties follow the
/// vertices (a vertex split at a crease copies its source's), face properties
/// and colours follow the faces (each triangle takes its polygon's), and other
/// elements are written as they were.
#[test]
fn the_mesh_pipeline_keeps_other_properties_and_elements() {
    use meshlight_ply::{PlyData, PropertyData};
    let dir = tempfile::tempdir().expect("tempdir");
    let src = dir.path().join("extras.ply");
    // A pyramid: a quad base and four sides, with per-vertex confidence, per-face
    // colours and flags, and a camera element.
    std::fs::write(
        &src,
        "ply\nformat ascii 1.0\nelement vertex 5\nproperty float x\nproperty float y\n\
         property float z\nproperty float confidence\nelement face 5\n\
         property list uchar int vertex_indices\nproperty uchar red\nproperty uchar green\n\
         property uchar blue\nproperty int flags\nelement camera 1\nproperty float f\nend_header\n\
         0 0 0 0.1\n1 0 0 0.2\n1 1 0 0.3\n0 1 0 0.4\n0.5 0.5 1 0.5\n\
         4 0 3 2 1 10 20 30 7\n3 0 1 4 200 100 50 8\n3 1 2 4 1 2 3 9\n3 2 3 4 4 5 6 10\n\
         3 3 0 4 7 8 9 11\n1.5\n",
    )
    .expect("write");
    let scalar = |d: &PlyData, e: &str, p: &str| -> Vec<f64> {
        match d.element(e).and_then(|e| e.property(p)) {
            Some(PropertyData::Scalar(c)) => (0..c.len()).map(|i| c.get_f64(i)).collect(),
            other => panic!("{e}.{p}: {other:?}"),
        }
    };
    // The same file in binary, where x y z take the reader's fast path.
    let bin = dir.path().join("extras_be.ply");
    let run = meshlight(&[
        "convert",
        src.to_str().expect("utf-8"),
        bin.to_str().expect("utf-8"),
        "--format",
        "binary-big-endian",
    ]);
    assert!(
        run.status.success(),
        "{}",
        String::from_utf8_lossy(&run.stderr)
    );
    for (input, args) in [&src, &bin].into_iter().flat_map(|i| {
        [
            vec!["--triangulate"],
            vec!["--triangulate", "--normals", "flat"],
            vec!["--crease", "30"],
        ]
        .map(|a| (i, a))
    }) {
        let out = dir.path().join("out.ply");
        let mut all = vec!["convert", input.to_str().expect("utf-8")];
        all.extend(&args);
        all.push(out.to_str().expect("utf-8"));
        let run = meshlight(&all);
        let stderr = String::from_utf8_lossy(&run.stderr);
        assert!(run.status.success(), "{args:?}: {stderr}");
        assert!(!stderr.contains("not written"), "{args:?}: {stderr}");
        let d = meshlight_ply::read_file(&out, &meshlight_ply::ReadOptions::new()).expect("read");
        let (_, mesh, _, _) = meshlight_ply::read_mesh_with_rest(
            &std::fs::read(&out).expect("bytes"),
            &meshlight_ply::ReadOptions::new(),
        )
        .expect("mesh");
        // Every vertex keeps the confidence of the input vertex at its position.
        let conf = scalar(&d, "vertex", "confidence");
        assert_eq!(conf.len(), mesh.positions.len(), "{args:?}");
        let input = [
            [0.0, 0.0, 0.0],
            [1.0, 0.0, 0.0],
            [1.0, 1.0, 0.0],
            [0.0, 1.0, 0.0],
            [0.5, 0.5, 1.0],
        ];
        for (p, c) in mesh.positions.iter().zip(&conf) {
            let k = input
                .iter()
                .position(|q| q == p)
                .expect("an input position");
            assert!(
                (c - 0.1 * (k + 1) as f64).abs() < 1e-6,
                "{args:?}: {p:?} {c}"
            );
        }
        // Faces keep their flags and colours; the base's two triangles share them.
        let flags = scalar(&d, "face", "flags");
        let red = scalar(&d, "face", "red");
        let want: Vec<f64> = if args.contains(&"--triangulate") {
            vec![7.0, 7.0, 8.0, 9.0, 10.0, 11.0]
        } else {
            vec![7.0, 8.0, 9.0, 10.0, 11.0]
        };
        assert_eq!(flags, want, "{args:?}");
        assert_eq!(red[0], 10.0);
        assert_eq!(*red.last().expect("red"), 7.0);
        assert_eq!(scalar(&d, "camera", "f"), [1.5]);
        if args.contains(&"--crease") || args.contains(&"flat") {
            assert!(mesh.positions.len() > 5, "{args:?}: the pyramid splits");
        }
    }
}

/// A property the mesh writes itself (here a lone `nx`, beside the normals
/// the mesh computes and writes as `nx ny nz`) cannot be kept under the same
/// name: a note names it, and the file stays valid. Texture coordinates
/// keep the file's names (`s t`), so a lone `u` beside them is kept.
#[test]
fn a_property_the_mesh_writes_itself_is_named_not_repeated() {
    let dir = tempfile::tempdir().expect("tempdir");
    let src = dir.path().join("clash.ply");
    std::fs::write(
        &src,
        "ply\nformat ascii 1.0\nelement vertex 3\nproperty float x\nproperty float y\n\
         property float z\nproperty float s\nproperty float t\nproperty float u\nproperty float nx\n\
         element face 1\nproperty list uchar int vertex_indices\nend_header\n\
         0 0 0 0 0 9 5\n1 0 0 1 0 9 5\n0 1 0 0 1 9 5\n3 0 1 2\n",
    )
    .expect("write");
    let out = dir.path().join("out.ply");
    let run = meshlight(&[
        "convert",
        src.to_str().expect("utf-8"),
        "--triangulate",
        out.to_str().expect("utf-8"),
    ]);
    let stderr = String::from_utf8_lossy(&run.stderr);
    assert!(run.status.success(), "{stderr}");
    assert!(
        stderr.contains("not written: vertex.nx (the mesh writes its own)"),
        "{stderr}"
    );
    let v = info(&out);
    assert_eq!(
        property_names(&v, 0),
        ["x", "y", "z", "nx", "ny", "nz", "s", "t", "u"]
    );
}

/// The mesh pipeline keeps the file's names and types where the values
/// allow (issue 18): `vertex_index`, `uint8` counts and `uint` indices,
/// double coordinates, float `diffuse_` colours without alpha; and a note
/// names what it could not keep.
#[test]
fn the_mesh_pipeline_keeps_the_files_names_and_types() {
    let dir = tempfile::tempdir().expect("tempdir");
    let src = dir.path().join("layout.ply");
    std::fs::write(
        &src,
        "ply\nformat ascii 1.0\ncomment hand made\nelement vertex 3\nproperty double x\n\
         property double y\nproperty double z\nproperty float diffuse_red\n\
         property float diffuse_green\nproperty float diffuse_blue\nproperty float confidence\n\
         element face 1\nproperty list uint8 uint vertex_index\nend_header\n\
         0 0 0 1 0 0 0.5\n1 0 0 0 1 0 0.25\n0 1 0 0 0 1 1\n3 0 1 2\n",
    )
    .expect("write");
    let out = dir.path().join("out.ply");
    let run = meshlight(&[
        "convert",
        src.to_str().expect("utf-8"),
        out.to_str().expect("utf-8"),
        "--normals",
        "smooth",
    ]);
    let stderr = String::from_utf8_lossy(&run.stderr);
    assert!(run.status.success(), "{stderr}");
    let text = std::fs::read_to_string(&out).expect("output");
    let header = text.split("end_header").next().expect("header");
    for line in [
        "comment hand made",
        "property double x",
        "property float diffuse_red",
        "property float confidence",
        "property list uint8 uint vertex_index",
    ] {
        assert!(header.contains(line), "{line} in\n{header}");
    }
    assert!(
        !header.contains("alpha") && !header.contains("vertex_indices"),
        "{header}"
    );
    assert!(!header.contains("property uchar"), "{header}");
    // Float colours come back from their 8-bit values: said in a note.
    assert!(
        stderr.contains("written differently from the file: vertex colours written as float"),
        "{stderr}"
    );
}

/// `info` says whether the surface is closed, how many pieces it has and
/// whether any faces inwards: the lecture cube, the open bunny, and two cubes
/// with the second one's faces reversed.
#[test]
fn info_reports_the_surface() {
    let cube_info = info(&cube());
    let surface = &cube_info["mesh"]["analysis"]["surface"];
    assert_eq!(surface["closed"], true, "{surface}");
    assert_eq!(surface["pieces"], 1);
    assert_eq!(surface["inward_pieces"], 0);
    assert!((surface["volume"].as_f64().expect("volume") - 8.0).abs() < 1e-9);
    let bunny = info(&corpus("stanford/bun_zipper.ply"));
    assert_eq!(bunny["mesh"]["analysis"]["surface"]["closed"], false);
    assert_eq!(bunny["mesh"]["analysis"]["surface"]["pieces"], Value::Null);
    // The cube twice, the copy moved away and turned inside out.
    let text = std::fs::read_to_string(cube()).expect("cube");
    let (head, body) = text.split_once("end_header\n").expect("header");
    let lines: Vec<&str> = body.lines().collect();
    let (verts, faces) = lines.split_at(8);
    let mut out = head
        .replace("element vertex 8", "element vertex 16")
        .replace("element face 6", "element face 12");
    out.push_str("end_header\n");
    out.push_str(&(verts.join("\n") + "\n"));
    for v in verts {
        let p: Vec<f64> = v
            .split_whitespace()
            .map(|x| x.parse().expect("float"))
            .collect();
        out.push_str(&format!("{} {} {}\n", p[0] + 10.0, p[1], p[2]));
    }
    out.push_str(&(faces.join("\n") + "\n"));
    for f in faces {
        let idx: Vec<u32> = f
            .split_whitespace()
            .skip(1)
            .map(|x| x.parse().expect("int"))
            .collect();
        let rev: Vec<String> = idx.iter().rev().map(|i| (i + 8).to_string()).collect();
        out.push_str(&format!("{} {}\n", idx.len(), rev.join(" ")));
    }
    let dir = tempfile::tempdir().expect("tempdir");
    let two = dir.path().join("two_cubes.ply");
    std::fs::write(&two, out).expect("write");
    let v = info(&two);
    let surface = &v["mesh"]["analysis"]["surface"];
    assert_eq!(surface["closed"], true, "{surface}");
    assert_eq!(
        (surface["pieces"].clone(), surface["inward_pieces"].clone()),
        (2.into(), 1.into())
    );
    let text = meshlight(&["info", two.to_str().expect("utf-8")]);
    let text = String::from_utf8_lossy(&text.stdout);
    assert!(
        text.contains("surface: closed, 2 pieces, 1 facing inwards"),
        "{text}"
    );
}
