//! Issue 15 from the command line: `--orient`, `--up`, `convert --orient
//! auto`, and what `info` says about winding and stray vertices.

mod common;

use std::fmt::Write as _;
use std::path::Path;

use common::{meshlight, read_png};

/// A closed torus of `nu` x `nv` quads as triangles, counter-clockwise seen
/// from outside; `flip(f)` reverses face f.
fn torus_ply(nu: u32, nv: u32, flip: impl Fn(usize) -> bool, stray: bool) -> String {
    let mut v = Vec::new();
    for i in 0..nu {
        let u = i as f32 / nu as f32 * std::f32::consts::TAU;
        for j in 0..nv {
            let w = j as f32 / nv as f32 * std::f32::consts::TAU;
            let r = 1.0 + 0.4 * w.cos();
            v.push([r * u.cos(), r * u.sin(), 0.4 * w.sin()]);
        }
    }
    if stray {
        v.push([1e6, 1e6, 1e6]);
    }
    let at = |i: u32, j: u32| (i % nu) * nv + (j % nv);
    let mut f = Vec::new();
    for i in 0..nu {
        for j in 0..nv {
            let (a, b, c, d) = (at(i, j), at(i + 1, j), at(i + 1, j + 1), at(i, j + 1));
            f.push([a, b, c]);
            f.push([a, c, d]);
        }
    }
    let mut s = format!(
        "ply\nformat ascii 1.0\nelement vertex {}\nproperty float x\nproperty float y\nproperty float z\nelement face {}\nproperty list uchar int vertex_indices\nend_header\n",
        v.len(),
        f.len()
    );
    for p in &v {
        let _ = writeln!(s, "{} {} {}", p[0], p[1], p[2]);
    }
    for (k, t) in f.iter().enumerate() {
        let t = if flip(k) { [t[0], t[2], t[1]] } else { *t };
        let _ = writeln!(s, "3 {} {} {}", t[0], t[1], t[2]);
    }
    s
}

fn render(dir: &Path, input: &Path, name: &str, extra: &[&str]) -> Vec<u8> {
    let out = dir.join(format!("{name}.png"));
    let mut args = vec![
        "render",
        input.to_str().unwrap(),
        "--size",
        "120x90",
        "-o",
        out.to_str().unwrap(),
    ];
    args.extend_from_slice(extra);
    let r = meshlight(&args);
    assert!(r.status.success(), "{}", String::from_utf8_lossy(&r.stderr));
    read_png(&out).2
}

fn max_diff(a: &[u8], b: &[u8]) -> u8 {
    a.iter().zip(b).map(|(x, y)| x.abs_diff(*y)).max().unwrap()
}

#[test]
fn orient_auto_fixes_a_messy_winding_and_convert_writes_it() {
    let dir = tempfile::tempdir().unwrap();
    let good = dir.path().join("good.ply");
    let messy = dir.path().join("messy.ply");
    std::fs::write(&good, torus_ply(32, 16, |_| false, false)).unwrap();
    // Every third face reversed.
    std::fs::write(&messy, torus_ply(32, 16, |f| f % 3 == 1, true)).unwrap();
    let want = render(dir.path(), &good, "good", &[]);
    let got = render(dir.path(), &messy, "messy", &[]);
    assert!(max_diff(&want, &got) <= 2);
    let kept = render(dir.path(), &messy, "kept", &["--orient", "keep"]);
    assert!(max_diff(&want, &kept) > 20);
    // render says what it did, on stderr, as a note.
    let out = dir.path().join("n.png");
    let r = meshlight(&[
        "render",
        messy.to_str().unwrap(),
        "--size",
        "32x24",
        "-o",
        out.to_str().unwrap(),
    ]);
    let err = String::from_utf8_lossy(&r.stderr);
    assert!(
        err.contains("note:") && err.contains("341 of the faces turned"),
        "{err}"
    );
    assert!(!err.contains("error"), "{err}");
    // info reports it, and the stray vertex.
    let r = meshlight(&["info", "--json", messy.to_str().unwrap()]);
    assert!(r.status.success());
    let j: serde_json::Value = serde_json::from_slice(&r.stdout).unwrap();
    let a = &j["mesh"]["analysis"];
    assert_eq!(a["orientation"]["pieces"], 1);
    assert_eq!(a["orientation"]["flipped_faces"], 341);
    assert_eq!(a["orientation"]["inconsistent_pieces"], 0);
    assert_eq!(a["unreferenced_vertices"], 1);
    assert_eq!(a["surface"]["closed"], false);
    // convert --orient auto writes the fixed winding: closed, outwards.
    let fixed = dir.path().join("fixed.ply");
    let r = meshlight(&[
        "convert",
        messy.to_str().unwrap(),
        fixed.to_str().unwrap(),
        "--orient",
        "auto",
    ]);
    assert!(r.status.success(), "{}", String::from_utf8_lossy(&r.stderr));
    let err = String::from_utf8_lossy(&r.stderr);
    assert!(err.contains("341 faces flipped"), "{err}");
    let r = meshlight(&["info", "--json", fixed.to_str().unwrap()]);
    let j: serde_json::Value = serde_json::from_slice(&r.stdout).unwrap();
    let a = &j["mesh"]["analysis"];
    assert_eq!(a["surface"]["closed"], true);
    assert_eq!(a["surface"]["inward_pieces"], 0);
    assert_eq!(a["orientation"]["flipped_faces"], 0);
    // A plain convert keeps the file's winding.
    let same = dir.path().join("same.ply");
    let r = meshlight(&["convert", messy.to_str().unwrap(), same.to_str().unwrap()]);
    assert!(r.status.success());
    let r = meshlight(&["info", "--json", same.to_str().unwrap()]);
    let j: serde_json::Value = serde_json::from_slice(&r.stdout).unwrap();
    assert_eq!(j["mesh"]["analysis"]["orientation"]["flipped_faces"], 341);
}

#[test]
fn the_up_flag_turns_the_view_and_bad_axes_are_usage_errors() {
    let dir = tempfile::tempdir().unwrap();
    let input = dir.path().join("t.ply");
    std::fs::write(&input, torus_ply(32, 16, |_| false, false)).unwrap();
    let y = render(dir.path(), &input, "y", &[]);
    let z = render(dir.path(), &input, "z", &["--up", "+z"]);
    assert!(max_diff(&y, &z) > 50);
    // The flag and the scene key say the same.
    let scene = dir.path().join("s.toml");
    std::fs::write(&scene, "[camera]\nup = \"+z\"\n").unwrap();
    let s = render(
        dir.path(),
        &input,
        "s",
        &["--scene", scene.to_str().unwrap()],
    );
    assert_eq!(s, z);
    // -z is +z seen from below: another picture again.
    let nz = render(dir.path(), &input, "nz", &["--up", "-z"]);
    assert!(max_diff(&z, &nz) > 0);
    for cmd in [
        &[
            "render",
            input.to_str().unwrap(),
            "--up",
            "w",
            "-o",
            "x.png",
        ][..],
        &["view", input.to_str().unwrap(), "--up", "w"],
    ] {
        let r = meshlight(cmd);
        assert_eq!(r.status.code(), Some(2), "{cmd:?}");
        let err = String::from_utf8_lossy(&r.stderr);
        assert!(err.contains("+x, -x, +y, -y, +z, -z"), "{err}");
    }
    // --print-scene shows the choice.
    let r = meshlight(&["render", "--print-scene", "--up", "-x"]);
    let text = String::from_utf8_lossy(&r.stdout);
    assert!(text.contains("up = [-1.0, 0.0, 0.0]"), "{text}");
}

/// An arrow along `axis` as PLY: a blue shaft (a box from 0 to 2 along it,
/// 0.2 wide), a red head (a box from 2 to 3, 0.8 wide), and on the head's
/// top (the end at 3, facing along `axis`) a green cap.
fn arrow_ply(axis: glam::Vec3) -> String {
    let u = axis.any_orthonormal_vector();
    let v = axis.cross(u);
    let mut verts = String::new();
    let mut faces = String::new();
    let corner = |a: f32, half: f32, c: usize| {
        let su = if c & 2 == 0 { -half } else { half };
        let sv = if c & 4 == 0 { -half } else { half };
        axis * a + u * su + v * sv
    };
    for (k, (a0, a1, half, rgb)) in [(0.0, 2.0, 0.1, "0 0 255"), (2.0, 3.0, 0.4, "255 0 0")]
        .into_iter()
        .enumerate()
    {
        for c in 0..8 {
            let p = corner(if c & 1 == 0 { a0 } else { a1 }, half, c);
            let _ = writeln!(verts, "{} {} {} {rgb}", p.x, p.y, p.z);
        }
        let b = 8 * k;
        for q in [
            [0, 2, 6, 4],
            [1, 5, 7, 3],
            [0, 1, 3, 2],
            [4, 6, 7, 5],
            [0, 4, 5, 1],
            [2, 3, 7, 6],
        ] {
            let _ = writeln!(
                faces,
                "4 {} {} {} {}",
                b + q[0],
                b + q[1],
                b + q[2],
                b + q[3]
            );
        }
    }
    // The cap: the head's top corners again, a hair above it, in green.
    for c in [1, 5, 7, 3] {
        let p = corner(3.001, 0.4, c);
        let _ = writeln!(verts, "{} {} {} 0 255 0", p.x, p.y, p.z);
    }
    faces.push_str("4 16 17 18 19\n");
    format!(
        "ply\nformat ascii 1.0\nelement vertex 20\nproperty float x\nproperty float y\nproperty float z\nproperty uchar red\nproperty uchar green\nproperty uchar blue\nelement face 13\nproperty list uchar int vertex_indices\nend_header\n{verts}{faces}"
    )
}

#[test]
fn an_arrow_along_each_up_axis_renders_with_its_head_at_the_top() {
    // For each of the six axes, an arrow pointing along it, rendered with
    // `--up` that axis, from 50 degrees above the horizon: its red head must
    // be straight above its blue shaft in the picture, and the green cap on
    // its top must show (the eye is above, on the up side, not below).
    let dir = tempfile::tempdir().unwrap();
    for (name, axis) in [
        ("+x", glam::Vec3::X),
        ("-x", glam::Vec3::NEG_X),
        ("+y", glam::Vec3::Y),
        ("-y", glam::Vec3::NEG_Y),
        ("+z", glam::Vec3::Z),
        ("-z", glam::Vec3::NEG_Z),
    ] {
        let input = dir.path().join("arrow.ply");
        std::fs::write(&input, arrow_ply(axis)).unwrap();
        let rgb = render(
            dir.path(),
            &input,
            "arrow",
            &["--up", name, "--elevation", "50"],
        );
        // The mean pixel position of the head's, the shaft's and the cap's
        // pixels.
        let (mut head, mut shaft, mut cap) = ((0.0, 0.0, 0.0), (0.0, 0.0, 0.0), 0);
        for (i, px) in rgb.chunks_exact(3).enumerate() {
            let (x, y) = ((i % 120) as f64, (i / 120) as f64);
            let [r, g, b] = [px[0], px[1], px[2]].map(i32::from);
            let sum = if r > b + 60 && r > g + 60 {
                &mut head
            } else if b > r + 60 && b > g + 60 {
                &mut shaft
            } else {
                cap += usize::from(g > r + 60 && g > b + 60);
                continue;
            };
            *sum = (sum.0 + x, sum.1 + y, sum.2 + 1.0);
        }
        assert!(
            head.2 > 20.0 && shaft.2 > 20.0,
            "{name}: {head:?} {shaft:?}"
        );
        let (hx, hy) = (head.0 / head.2, head.1 / head.2);
        let (sx, sy) = (shaft.0 / shaft.2, shaft.1 / shaft.2);
        assert!(
            sy - hy > 10.0 && (hx - sx).abs() < 5.0,
            "--up {name}: the head at ({hx:.1}, {hy:.1}), the shaft at ({sx:.1}, {sy:.1})"
        );
        assert!(
            cap > 20,
            "--up {name}: the cap shows {cap} pixels: the eye is not above"
        );
    }
}

/// A 30 x 30 grid in z = 0 with +z normals at every vertex, 7 of each 10
/// faces wound clockwise (against them), spread over the grid; `shift`
/// moves the pattern (0: the first face is clockwise, 7: it is not).
fn flipped_grid_ply(shift: u32) -> String {
    let n = 30u32;
    let mut text = format!(
        "ply\nformat ascii 1.0\nelement vertex {}\nproperty float x\nproperty float y\nproperty float z\nproperty float nx\nproperty float ny\nproperty float nz\nelement face {}\nproperty list uchar int vertex_indices\nend_header\n",
        (n + 1) * (n + 1),
        2 * n * n
    );
    for j in 0..=n {
        for i in 0..=n {
            let _ = writeln!(text, "{i} {j} 0 0 0 1");
        }
    }
    let at = |i: u32, j: u32| j * (n + 1) + i;
    for j in 0..n {
        for i in 0..n {
            let (a, b, c, d) = (at(i, j), at(i + 1, j), at(i + 1, j + 1), at(i, j + 1));
            for (k, t) in [[a, b, c], [a, c, d]].into_iter().enumerate() {
                let cw = (i * 7 + j * 3 + k as u32 * 5 + shift) % 10 < 7;
                let t = if cw { [t[0], t[2], t[1]] } else { t };
                let _ = writeln!(text, "3 {} {} {}", t[0], t[1], t[2]);
            }
        }
    }
    text
}

#[test]
fn convert_orient_auto_winds_an_open_grid_with_its_normals() {
    // An open piece, so the normals vote (each face's vote counted with its
    // winding relative to the piece's first face): `convert --orient auto`
    // must write every face counter-clockwise seen from +z, whichever way
    // the first face runs, and `info` then finds nothing to flip and no
    // disagreement.
    let dir = tempfile::tempdir().unwrap();
    for shift in [0, 7] {
        let (input, fixed) = (dir.path().join("grid.ply"), dir.path().join("fixed.ply"));
        std::fs::write(&input, flipped_grid_ply(shift)).unwrap();
        let r = meshlight(&[
            "convert",
            input.to_str().unwrap(),
            fixed.to_str().unwrap(),
            "--orient",
            "auto",
        ]);
        assert!(r.status.success(), "{}", String::from_utf8_lossy(&r.stderr));
        let bytes = std::fs::read(&fixed).unwrap();
        let (_, ply, _) =
            meshlight_ply::read_mesh(&bytes, &meshlight_ply::ReadOptions::new()).unwrap();
        let p = &ply.positions;
        let tris = ply.faces.triangles().expect("triangles");
        assert_eq!(tris.len(), 1800);
        for (f, t) in tris.iter().enumerate() {
            let [a, b, c] = t.map(|i| glam::Vec3::from_array(p[i as usize]));
            let z = (b - a).cross(c - a).z;
            assert!(
                z > 0.0,
                "shift {shift}: face {f} is written wound against its normals"
            );
        }
        let r = meshlight(&["info", "--json", fixed.to_str().unwrap()]);
        let j: serde_json::Value = serde_json::from_slice(&r.stdout).unwrap();
        let o = &j["mesh"]["analysis"]["orientation"];
        assert_eq!(o["flipped_faces"], 0, "{o}");
        assert_eq!(o["normals_disagree"], 0, "{o}");
    }
}
