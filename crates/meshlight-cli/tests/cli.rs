//! The `meshlight` binary, end to end: output, JSON fields, exit codes, convert.

mod common;

use std::path::Path;
use std::process::Output;

use common::{corpus, meshlight};

use serde_json::Value;

fn json(out: &Output) -> Value {
    assert!(
        out.status.success(),
        "stderr: {}",
        String::from_utf8_lossy(&out.stderr)
    );
    serde_json::from_slice(&out.stdout).expect("stdout is one JSON object")
}

fn stderr(out: &Output) -> String {
    String::from_utf8_lossy(&out.stderr).into_owned()
}

#[test]
fn info_on_the_built_in_cube() {
    let out = meshlight(&["info", "--example", "cube"]);
    assert!(out.status.success());
    let text = String::from_utf8_lossy(&out.stdout);
    for needle in [
        "format:   ascii 1.0",
        "vertex 8",
        "face 6",
        "triangles:  12",
        "4-gons: 6",
        "min [-1.0, -1.0, -1.0]",
    ] {
        assert!(text.contains(needle), "missing {needle:?} in\n{text}");
    }
    let v = json(&meshlight(&["info", "--example", "cube", "--json"]));
    assert_eq!(v["mesh"]["vertices"], 8);
    assert_eq!(v["mesh"]["faces"], 6);
    assert_eq!(v["mesh"]["triangles"], 12);
    assert_eq!(v["mesh"]["face_sizes"]["4"], 6);
    assert_eq!(v["mesh"]["bbox"]["max"], serde_json::json!([1.0, 1.0, 1.0]));
    assert_eq!(v["comments"], serde_json::json!(["simple cube"]));
}

#[test]
fn info_json_fields_on_the_stanford_bunny() {
    let path = corpus("stanford/bun_zipper.ply");
    let v = json(&meshlight(&[
        "info",
        "--json",
        path.to_str().expect("utf-8 path"),
    ]));
    assert_eq!(v["format"], "ascii");
    let elements = v["elements"].as_array().expect("elements");
    assert_eq!(elements[0]["name"], "vertex");
    assert_eq!(elements[0]["count"], 35947);
    assert_eq!(
        elements[0]["properties"][0],
        serde_json::json!({"name": "x", "type": "float"})
    );
    assert_eq!(elements[1]["name"], "face");
    assert_eq!(
        elements[1]["properties"][0],
        serde_json::json!({"name": "vertex_indices", "type": "list", "count_type": "uchar", "item_type": "int"})
    );
    assert_eq!(v["warnings"], serde_json::json!([]));
    assert!(v["obj_info"].is_array());
    assert_eq!(v["mesh"]["vertices"], 35947);
    assert_eq!(v["mesh"]["faces"], 69451);
    assert_eq!(v["mesh"]["triangles"], 69451);
    assert_eq!(v["mesh"]["face_sizes"], serde_json::json!({"3": 69451}));
    let lo = v["mesh"]["bbox"]["min"].as_array().expect("bbox");
    assert!((lo[0].as_f64().expect("x") + 0.0947).abs() < 1e-3, "{lo:?}");
}

#[test]
fn warnings_name_the_file_and_line_and_strict_rejects() {
    let path = corpus("misc/rerun_example.ply");
    let p = path.to_str().expect("utf-8");
    let out = meshlight(&["info", p]);
    assert!(out.status.success());
    let err = stderr(&out);
    assert!(err.starts_with(&format!("warning: {p}: line 2")), "{err}");
    let v = json(&meshlight(&["info", "--json", p]));
    assert_eq!(v["warnings"][0]["line"], 2);
    let strict = meshlight(&["info", "--strict", p]);
    assert_eq!(strict.status.code(), Some(1));
    assert!(
        stderr(&strict).starts_with("error: "),
        "{}",
        stderr(&strict)
    );
}

#[test]
fn unreadable_files_exit_1_with_a_located_message() {
    let path = corpus("malformed/plyodine_ply_ascii_entry_bad_float.ply");
    let p = path.to_str().expect("utf-8");
    let out = meshlight(&["info", "--json", p]);
    assert_eq!(out.status.code(), Some(1));
    assert!(out.stdout.is_empty());
    let err = stderr(&out);
    assert!(err.starts_with(&format!("error: {p}: line 6")), "{err}");
    assert!(err.contains("element 'vertex' row 0 property 'l'"), "{err}");
    let out = meshlight(&["info", "/nonexistent/file.ply"]);
    assert_eq!(out.status.code(), Some(1));
    assert!(stderr(&out).contains("/nonexistent/file.ply"));
}

#[test]
fn usage_errors_exit_2() {
    assert_eq!(meshlight(&[]).status.code(), Some(2));
    assert_eq!(meshlight(&["info"]).status.code(), Some(2));
    assert_eq!(
        meshlight(&["info", "--bogus", "x.ply"]).status.code(),
        Some(2)
    );
    assert_eq!(
        meshlight(&["convert", "a.ply", "b.ply", "--format", "xml"])
            .status
            .code(),
        Some(2)
    );
}

fn elements_of(path: &Path) -> Value {
    let v = json(&meshlight(&[
        "info",
        "--json",
        path.to_str().expect("utf-8"),
    ]));
    serde_json::json!([v["elements"], v["comments"], v["obj_info"], v["mesh"]])
}

#[test]
fn convert_round_trips_every_format_and_protects_its_input() {
    let dir = tempfile::tempdir().expect("tempdir");
    let input = corpus("draco/Box.ply"); // CR-only header, binary body, a material element
    let original = elements_of(&input);
    let mut last = input.clone();
    for format in [
        "ascii",
        "binary_big_endian",
        "binary_little_endian",
        "ascii",
    ] {
        let out = dir.path().join(format!("{format}.ply"));
        let run = meshlight(&[
            "convert",
            last.to_str().expect("utf-8"),
            out.to_str().expect("utf-8"),
            "--format",
            format,
        ]);
        assert!(run.status.success(), "{}", stderr(&run));
        let v = json(&meshlight(&[
            "info",
            "--json",
            out.to_str().expect("utf-8"),
        ]));
        assert_eq!(v["format"], format);
        assert_eq!(v["warnings"], serde_json::json!([]), "our output is clean");
        assert_eq!(elements_of(&out), original, "{format}");
        last = out;
    }
    // The input is never overwritten.
    let copy = dir.path().join("copy.ply");
    std::fs::copy(&last, &copy).expect("copy");
    let before = std::fs::read(&copy).expect("read");
    let c = copy.to_str().expect("utf-8");
    let run = meshlight(&["convert", c, c, "--format", "binary_little_endian"]);
    assert_eq!(run.status.code(), Some(1));
    assert!(
        stderr(&run).contains("refusing to overwrite"),
        "{}",
        stderr(&run)
    );
    assert_eq!(std::fs::read(&copy).expect("read"), before);
    // A failed read writes nothing.
    let bad = corpus("malformed/trimesh_fuze_ascii.ply");
    let target = dir.path().join("never.ply");
    let run = meshlight(&[
        "convert",
        bad.to_str().expect("utf-8"),
        target.to_str().expect("utf-8"),
    ]);
    assert_eq!(run.status.code(), Some(1));
    assert!(!target.exists());
}

#[test]
fn timings_json_names_the_stages_that_ran() {
    let dir = tempfile::tempdir().expect("tempdir");
    let out = dir.path().join("t.ply");
    let input = corpus("stanford/bun_zipper.ply");
    let run = meshlight(&[
        "--timings",
        "json",
        "convert",
        input.to_str().expect("utf-8"),
        out.to_str().expect("utf-8"),
    ]);
    assert!(run.status.success(), "{}", stderr(&run));
    let t: Value = serde_json::from_str(stderr(&run).lines().last().expect("timings line"))
        .expect("JSON timings");
    for key in ["read_ms", "parse_ms", "write_ms", "total_ms"] {
        assert!(t[key].as_f64().is_some_and(|ms| ms >= 0.0), "{key} in {t}");
    }
    assert!(t.get("render_ms").is_none(), "only stages that ran");
    let run = meshlight(&["info", "--example", "cube", "--timings"]);
    assert!(stderr(&run).contains("parse"), "{}", stderr(&run));
    assert!(run.status.success());
}

#[test]
fn no_progress_bar_when_stderr_is_not_a_terminal() {
    let run = meshlight(&[
        "info",
        corpus("stanford/bun_zipper.ply").to_str().expect("utf-8"),
    ]);
    assert!(run.status.success());
    assert!(run.stderr.is_empty(), "{}", stderr(&run));
}
