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
