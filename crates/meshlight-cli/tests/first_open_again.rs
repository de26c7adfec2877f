//! Issue 37 from the command line: what a new user's first open of a scan
//! shows. Zero normals are no normals.

mod common;

use std::fmt::Write as _;
use std::path::Path;

use common::{meshlight, read_png};

/// A bumpy sphere of `n` points (a Fibonacci spiral), with `normals`
/// written as that many (0, 0, 0) when asked; with `faces`, a fan of
/// triangles over the spiral's consecutive points so it is a mesh.
fn sphere_ply(n: usize, zero_normals: bool, faces: bool) -> String {
    let golden = std::f32::consts::PI * (3.0 - 5f32.sqrt());
    let mut s = format!(
        "ply\nformat ascii 1.0\nelement vertex {n}\nproperty float x\nproperty float y\nproperty float z\n"
    );
    if zero_normals {
        s.push_str("property float nx\nproperty float ny\nproperty float nz\n");
    }
    let tris = if faces { n - 2 } else { 0 };
    if faces {
        let _ = writeln!(
            s,
            "element face {tris}\nproperty list uchar int vertex_indices"
        );
    }
    s.push_str("end_header\n");
    for i in 0..n {
        let y = 1.0 - 2.0 * (i as f32 + 0.5) / n as f32;
        let r = (1.0 - y * y).sqrt();
        let t = golden * i as f32;
        let bump = 1.0 + 0.05 * (7.0 * t).sin();
        let _ = write!(
            s,
            "{} {} {}",
            bump * r * t.cos(),
            bump * y,
            bump * r * t.sin()
        );
        s.push_str(if zero_normals { " 0 0 0\n" } else { "\n" });
    }
    for k in 0..tris {
        let _ = writeln!(s, "3 {} {} {}", k, k + 1, k + 2);
    }
    s
}

fn render(dir: &Path, input: &Path, name: &str) -> Vec<u8> {
    let out = dir.join(format!("{name}.png"));
    let r = meshlight(&[
        "render",
        input.to_str().unwrap(),
        "--size",
        "160x120",
        "-o",
        out.to_str().unwrap(),
    ]);
    assert!(r.status.success(), "{}", String::from_utf8_lossy(&r.stderr));
    read_png(&out).2
}

/// A cloud and a mesh whose normals are all (0, 0, 0) draw exactly as the
/// same files without normals, and `info` says the normals are ignored.
#[test]
fn all_zero_normals_are_no_normals() {
    let dir = tempfile::tempdir().unwrap();
    for (kind, faces) in [("cloud", false), ("mesh", true)] {
        let zero = dir.path().join(format!("{kind}_zero.ply"));
        let none = dir.path().join(format!("{kind}_none.ply"));
        std::fs::write(&zero, sphere_ply(3000, true, faces)).unwrap();
        std::fs::write(&none, sphere_ply(3000, false, faces)).unwrap();
        let a = render(dir.path(), &zero, &format!("{kind}_zero"));
        let b = render(dir.path(), &none, &format!("{kind}_none"));
        assert!(a == b, "{kind}: zero normals draw differently from none");
        let info = meshlight(&["info", zero.to_str().unwrap()]);
        let text = String::from_utf8_lossy(&info.stdout);
        assert!(
            text.contains("normals: all zero (ignored)"),
            "{kind}: {text}"
        );
        let json = meshlight(&["info", "--json", zero.to_str().unwrap()]);
        let v: serde_json::Value = serde_json::from_slice(&json.stdout).expect("json");
        assert_eq!(v["mesh"]["normals"], false, "{kind}");
        assert_eq!(v["mesh"]["zero_normals"], true, "{kind}");
        let plain: serde_json::Value =
            serde_json::from_slice(&meshlight(&["info", "--json", none.to_str().unwrap()]).stdout)
                .expect("json");
        assert_eq!(plain["mesh"]["zero_normals"], false, "{kind}");
    }
}

/// A vertex element without x or y is refused by render (CPU and GPU) with
/// its name, and `info` says so (it was drawn as a dot with exit 0); one
/// with x and y but no z is drawn flat at z = 0, with a note: the same
/// picture as the file with z written as 0.
#[test]
fn positions_must_exist() {
    let dir = tempfile::tempdir().unwrap();
    let only = dir.path().join("confidence.ply");
    let mut text = String::from(
        "ply\nformat ascii 1.0\nelement vertex 100\nproperty float confidence\nend_header\n",
    );
    for i in 0..100 {
        let _ = writeln!(text, "{}", i as f32 / 100.0);
    }
    std::fs::write(&only, text).unwrap();
    let out = dir.path().join("o.png");
    for gpu in [false, true] {
        let mut args = vec![
            "render",
            only.to_str().unwrap(),
            "-o",
            out.to_str().unwrap(),
        ];
        if gpu {
            args.push("--gpu");
        }
        let r = meshlight(&args);
        let err = String::from_utf8_lossy(&r.stderr);
        assert_eq!(r.status.code(), Some(1), "gpu {gpu}: {err}");
        assert!(
            err.contains("confidence.ply")
                && err.contains("element 'vertex' has no x y z (its properties: confidence)"),
            "gpu {gpu}: {err}"
        );
        assert!(!err.contains("panicked"), "{err}");
    }
    assert!(!out.exists(), "no picture written");
    let info = meshlight(&["info", only.to_str().unwrap()]);
    assert!(info.status.success());
    let text = String::from_utf8_lossy(&info.stdout);
    assert!(
        text.contains("positions: nothing to draw: element 'vertex' has no x y z"),
        "{text}"
    );
    let v: serde_json::Value =
        serde_json::from_slice(&meshlight(&["info", "--json", only.to_str().unwrap()]).stdout)
            .unwrap();
    assert_eq!(
        v["mesh"]["missing_axes"],
        serde_json::json!(["x", "y", "z"])
    );

    // x and y only, against the same points with z = 0 written.
    let (flat, zero) = (dir.path().join("xy.ply"), dir.path().join("xyz.ply"));
    let (mut a, mut b) = (
        String::from(
            "ply\nformat ascii 1.0\nelement vertex 400\nproperty float x\nproperty float y\nend_header\n",
        ),
        String::from(
            "ply\nformat ascii 1.0\nelement vertex 400\nproperty float x\nproperty float y\nproperty float z\nend_header\n",
        ),
    );
    for i in 0..400 {
        let (x, y) = ((i % 20) as f32 / 19.0, (i / 20) as f32 / 19.0);
        let _ = writeln!(a, "{x} {y}");
        let _ = writeln!(b, "{x} {y} 0");
    }
    std::fs::write(&flat, a).unwrap();
    std::fs::write(&zero, b).unwrap();
    let (fo, zo) = (dir.path().join("xy.png"), dir.path().join("xyz.png"));
    let r = meshlight(&[
        "render",
        flat.to_str().unwrap(),
        "-o",
        fo.to_str().unwrap(),
        "--size",
        "120x90",
    ]);
    let err = String::from_utf8_lossy(&r.stderr);
    assert!(r.status.success(), "{err}");
    assert!(
        err.contains("element 'vertex' has no z: drawn flat, at z = 0"),
        "{err}"
    );
    let r = meshlight(&[
        "render",
        zero.to_str().unwrap(),
        "-o",
        zo.to_str().unwrap(),
        "--size",
        "120x90",
    ]);
    assert!(r.status.success());
    assert_eq!(read_png(&fo), read_png(&zo));
}

/// An ascii cloud of these points (and a colour each, so nothing is
/// estimated and the picture is the points alone).
fn cloud_ply(points: &[[f32; 3]]) -> String {
    let mut s = format!(
        "ply\nformat ascii 1.0\nelement vertex {}\nproperty float x\nproperty float y\nproperty float z\nproperty uchar red\nproperty uchar green\nproperty uchar blue\nend_header\n",
        points.len()
    );
    for p in points {
        let _ = writeln!(s, "{} {} {} 200 120 40", p[0], p[1], p[2]);
    }
    s
}

/// A depth camera's scan: a patch of a surface 2 units in front of the
/// camera at the origin, and 15,000 misses written as (0, 0, 0). The misses
/// are skipped (the picture is the patch's alone, framed as without them),
/// counted by info, and kept with `[points] keep_origin = true`. A cloud
/// that crowds around the origin keeps its points there.
#[test]
fn a_depth_scans_misses_at_the_origin_are_skipped() {
    let dir = tempfile::tempdir().unwrap();
    let mut patch = Vec::new();
    for i in 0..150 {
        for j in 0..150 {
            let (u, v) = (i as f32 / 149.0 - 0.5, j as f32 / 149.0 - 0.5);
            patch.push([u, v, 2.0 + 0.1 * (u * 6.0).sin()]);
        }
    }
    let mut scan = patch.clone();
    scan.extend(std::iter::repeat_n([0.0, 0.0, 0.0], 15_000));
    let (with, without) = (dir.path().join("scan.ply"), dir.path().join("patch.ply"));
    std::fs::write(&with, cloud_ply(&scan)).unwrap();
    std::fs::write(&without, cloud_ply(&patch)).unwrap();
    let png = |input: &Path, name: &str, extra: &[&str]| {
        let out = dir.path().join(format!("{name}.png"));
        let mut args = vec![
            "render",
            input.to_str().unwrap(),
            "-o",
            out.to_str().unwrap(),
            "--size",
            "120x90",
        ];
        args.extend_from_slice(extra);
        let r = meshlight(&args);
        assert!(r.status.success(), "{}", String::from_utf8_lossy(&r.stderr));
        (
            read_png(&out),
            String::from_utf8_lossy(&r.stderr).into_owned(),
        )
    };
    let (a, note) = png(&with, "scan", &[]);
    let (b, _) = png(&without, "patch", &[]);
    assert!(a == b, "the scan draws as the patch alone");
    assert!(
        note.contains("15000 points at exactly (0, 0, 0) skipped: invalid depth samples"),
        "{note}"
    );
    let v: serde_json::Value =
        serde_json::from_slice(&meshlight(&["info", "--json", with.to_str().unwrap()]).stdout)
            .unwrap();
    assert_eq!(v["mesh"]["origin_points"], 15_000);
    let keep = dir.path().join("keep.toml");
    std::fs::write(&keep, "[points]\nkeep_origin = true\n").unwrap();
    let (c, _) = png(&with, "kept", &["--scene", keep.to_str().unwrap()]);
    assert!(c != a, "kept, the origin widens the framing");

    // A ball of points around the origin, 2% of them at it: a real sample.
    let mut ball: Vec<[f32; 3]> = meshlight_testkit::ball_cloud(40_000, 12345)
        .into_iter()
        .map(|p| p.to_array())
        .collect();
    ball.extend(std::iter::repeat_n([0.0, 0.0, 0.0], 800));
    let b = dir.path().join("ball.ply");
    std::fs::write(&b, cloud_ply(&ball)).unwrap();
    let v: serde_json::Value =
        serde_json::from_slice(&meshlight(&["info", "--json", b.to_str().unwrap()]).stdout)
            .unwrap();
    assert_eq!(v["mesh"]["origin_points"], 0);
    let (_, note) = png(&b, "ball", &[]);
    assert!(!note.contains("(0, 0, 0) skipped"), "{note}");
}
