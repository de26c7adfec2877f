//! Issue 39 from the command line: OBJ, STL and OFF go through the same
//! pipeline as PLY. The Stanford bunny is written here in each format (by
//! writers of the test's own, with floats in their shortest round-trip
//! form), and every command must treat it as it treats the PLY.

mod common;

use std::fmt::Write as _;
use std::path::{Path, PathBuf};

use common::{corpus, meshlight};

/// The bunny's vertices and triangles, from its PLY text.
fn bunny() -> (Vec<[f32; 3]>, Vec<[u32; 3]>) {
    let text = std::fs::read_to_string(corpus("stanford/bun_zipper.ply")).expect("bunny");
    let (head, body) = text.split_once("end_header\n").expect("header");
    let count = |what: &str| -> usize {
        head.lines()
            .find_map(|l| l.strip_prefix(&format!("element {what} ")))
            .and_then(|n| n.trim().parse().ok())
            .expect("count")
    };
    let (nv, nf) = (count("vertex"), count("face"));
    let mut lines = body.lines();
    let v = (0..nv)
        .map(|_| {
            let w: Vec<f32> = lines
                .next()
                .unwrap()
                .split_whitespace()
                .take(3)
                .map(|x| x.parse().unwrap())
                .collect();
            [w[0], w[1], w[2]]
        })
        .collect();
    let f = (0..nf)
        .map(|_| {
            let w: Vec<u32> = lines
                .next()
                .unwrap()
                .split_whitespace()
                .map(|x| x.parse().unwrap())
                .collect();
            assert_eq!(w[0], 3);
            [w[1], w[2], w[3]]
        })
        .collect();
    (v, f)
}

fn write_all(dir: &Path) -> Vec<PathBuf> {
    let (v, f) = bunny();
    let mut obj = String::from("# the bunny\nmtllib bunny.mtl\nusemtl clay\n");
    for p in &v {
        let _ = writeln!(obj, "v {} {} {}", p[0], p[1], p[2]);
    }
    // Negative (relative) indices for the faces.
    let n = v.len() as i64;
    for t in &f {
        let _ = writeln!(
            obj,
            "f {} {} {}",
            t[0] as i64 - n,
            t[1] as i64 - n,
            t[2] as i64 - n
        );
    }
    let mut off = format!("OFF\n# the bunny\n{} {} 0\n", v.len(), f.len());
    for p in &v {
        let _ = writeln!(off, "{} {} {}", p[0], p[1], p[2]);
    }
    for t in &f {
        let _ = writeln!(off, "3 {} {} {}", t[0], t[1], t[2]);
    }
    let mut stl = b"solid bunny (binary despite this word)".to_vec();
    stl.resize(80, b' ');
    stl.extend((f.len() as u32).to_le_bytes());
    let mut ascii = String::from("solid bunny\n");
    for t in &f {
        stl.extend([0u8; 12]);
        ascii.push_str(" facet normal 0 0 0\n  outer loop\n");
        for &i in t {
            for c in v[i as usize] {
                stl.extend(c.to_le_bytes());
            }
            let p = v[i as usize];
            let _ = writeln!(ascii, "   vertex {} {} {}", p[0], p[1], p[2]);
        }
        ascii.push_str("  endloop\n endfacet\n");
        stl.extend([0u8; 2]);
    }
    ascii.push_str("endsolid bunny\n");
    // The bunny as a welding reader orders it: each vertex where a face
    // first uses it, the unused ones left out.
    let mut id = vec![u32::MAX; v.len()];
    let mut order = Vec::new();
    for &i in f.iter().flatten() {
        if id[i as usize] == u32::MAX {
            id[i as usize] = order.len() as u32;
            order.push(i);
        }
    }
    let mut welded = format!(
        "ply\nformat ascii 1.0\nelement vertex {}\nproperty float x\nproperty float y\nproperty float z\nelement face {}\nproperty list uchar int vertex_indices\nend_header\n",
        order.len(),
        f.len()
    );
    for &i in &order {
        let p = v[i as usize];
        let _ = writeln!(welded, "{} {} {}", p[0], p[1], p[2]);
    }
    for t in &f {
        let _ = writeln!(
            welded,
            "3 {} {} {}",
            id[t[0] as usize], id[t[1] as usize], id[t[2] as usize]
        );
    }
    let files = [
        ("bunny.obj", obj.into_bytes()),
        ("bunny.mtl", b"newmtl clay\nKd 0.8 0.5 0.3\n".to_vec()),
        ("bunny.off", off.into_bytes()),
        ("bunny.stl", stl),
        ("bunny_ascii.stl", ascii.into_bytes()),
        ("welded.ply", welded.into_bytes()),
    ];
    for (name, bytes) in &files {
        std::fs::write(dir.join(name), bytes).expect("write");
    }
    ["bunny.obj", "bunny.off", "bunny.stl", "bunny_ascii.stl"]
        .iter()
        .map(|n| dir.join(n))
        .collect()
}

fn json(args: &[&str]) -> serde_json::Value {
    let r = meshlight(args);
    assert!(
        r.status.success(),
        "{args:?}: {}",
        String::from_utf8_lossy(&r.stderr)
    );
    serde_json::from_slice(&r.stdout).expect("json")
}

#[test]
fn info_reads_every_format() {
    let dir = tempfile::tempdir().unwrap();
    let files = write_all(dir.path());
    let ply = json(&[
        "info",
        "--json",
        corpus("stanford/bun_zipper.ply").to_str().unwrap(),
    ]);
    let used = ply["mesh"]["vertices"].as_u64().unwrap()
        - ply["mesh"]["analysis"]["unreferenced_vertices"]
            .as_u64()
            .unwrap();
    for (file, format) in files.iter().zip(["OBJ", "OFF", "STL", "STL"]) {
        let v = json(&["info", "--json", file.to_str().unwrap()]);
        assert_eq!(v["file_format"], format, "{}", file.display());
        assert_eq!(
            v["mesh"]["triangles"],
            ply["mesh"]["triangles"],
            "{}",
            file.display()
        );
        assert_eq!(v["mesh"]["bbox"], ply["mesh"]["bbox"], "{}", file.display());
        let verts = v["mesh"]["vertices"].as_u64().unwrap();
        if format == "STL" {
            // Welded: only the vertices some facet uses.
            assert_eq!(verts, used, "{}", file.display());
        } else {
            assert_eq!(verts, ply["mesh"]["vertices"].as_u64().unwrap());
        }
    }
    let obj = json(&["info", "--json", files[0].to_str().unwrap()]);
    assert_eq!(obj["format_details"]["materials"], "clay");
    assert_eq!(
        obj["mesh"]["face_colors"], true,
        "the MTL beside it was read"
    );
    let stl = json(&["info", "--json", files[2].to_str().unwrap()]);
    assert_eq!(
        stl["format_details"]["stl"], "binary",
        "its size decides, not `solid`"
    );
    let text = String::from_utf8(meshlight(&["info", files[3].to_str().unwrap()]).stdout).unwrap();
    assert!(text.contains("format:   STL"), "{text}");
    assert!(text.contains("solids: bunny 69451 facets"), "{text}");
}

#[test]
fn render_draws_each_format_as_the_ply() {
    let dir = tempfile::tempdir().unwrap();
    let files = write_all(dir.path());
    let render = |input: &Path, out: &str, extra: &[&str]| {
        let out = dir.path().join(out);
        let mut args = vec![
            "render",
            input.to_str().unwrap(),
            "-o",
            out.to_str().unwrap(),
            "--size",
            "160x120",
        ];
        args.extend(extra);
        let r = meshlight(&args);
        assert!(
            r.status.success(),
            "{}: {}",
            input.display(),
            String::from_utf8_lossy(&r.stderr)
        );
        std::fs::read(out).unwrap()
    };
    let ply = render(&corpus("stanford/bun_zipper.ply"), "ply.png", &[]);
    // The OFF keeps the PLY's vertex list, so draws exactly as the PLY.
    assert!(
        render(&files[1], "off.png", &[]) == ply,
        "the OFF draws as the PLY does"
    );
    // The STLs order their vertices by first use (the framing sphere
    // follows the order): each draws exactly as the PLY in that order,
    // which the test wrote itself. The OBJ keeps the file's vertex list.
    let welded = render(&dir.path().join("welded.ply"), "welded.png", &[]);
    for f in &files[2..] {
        assert!(
            render(f, "x.png", &[]) == welded,
            "{} draws as the PLY does",
            f.display()
        );
    }
    let obj = render(&files[0], "obj.png", &[]);
    assert!(obj != ply, "Kd 0.8 0.5 0.3 colours the OBJ");
    std::fs::remove_file(dir.path().join("bunny.mtl")).unwrap();
    let r = meshlight(&[
        "render",
        files[0].to_str().unwrap(),
        "-o",
        dir.path().join("o.png").to_str().unwrap(),
        "--size",
        "160x120",
    ]);
    assert!(r.status.success());
    let err = String::from_utf8_lossy(&r.stderr);
    assert!(
        err.contains("warning") && err.contains("bunny.mtl"),
        "{err}"
    );
    assert!(
        std::fs::read(dir.path().join("o.png")).unwrap() == ply,
        "without its MTL, the OBJ is the PLY"
    );
}

#[test]
fn convert_writes_ply_from_every_format() {
    let dir = tempfile::tempdir().unwrap();
    let files = write_all(dir.path());
    let ply = corpus("stanford/bun_zipper.ply");
    for f in &files {
        let out = dir.path().join("out.ply");
        let r = meshlight(&[
            "convert",
            f.to_str().unwrap(),
            out.to_str().unwrap(),
            "--format",
            "ascii",
        ]);
        assert!(
            r.status.success(),
            "{}: {}",
            f.display(),
            String::from_utf8_lossy(&r.stderr)
        );
        let a = json(&["info", "--json", out.to_str().unwrap()]);
        let b = json(&["info", "--json", ply.to_str().unwrap()]);
        assert_eq!(a["file_format"], "PLY");
        assert_eq!(a["mesh"]["triangles"], b["mesh"]["triangles"]);
        assert_eq!(a["mesh"]["bbox"], b["mesh"]["bbox"]);
    }
    // Errors name the file and the place, and nothing is written.
    let bad = dir.path().join("bad.off");
    std::fs::write(&bad, "OFF\n3 1 0\n0 0 0\n1 0 0\n0 1 0\n3 0 1 7\n").unwrap();
    let out = dir.path().join("never.ply");
    let r = meshlight(&["convert", bad.to_str().unwrap(), out.to_str().unwrap()]);
    assert_eq!(r.status.code(), Some(1));
    let err = String::from_utf8_lossy(&r.stderr);
    assert!(err.contains("bad.off") && err.contains("line 6"), "{err}");
    assert!(!out.exists());
}

/// The corners of every face as positions' bits, face after face (a reader
/// that renumbers vertices keeps these).
fn corner_bits(m: &meshlight_ply::PlyMesh) -> Vec<[u32; 3]> {
    (0..m.faces.len())
        .flat_map(|f| {
            m.faces
                .face(f)
                .iter()
                .map(|&i| m.positions[i as usize].map(f32::to_bits))
        })
        .collect()
}

fn read_back(path: &Path) -> meshlight_formats::Loaded {
    let bytes = std::fs::read(path).unwrap();
    let side = meshlight_formats::beside(path);
    meshlight_formats::read_mesh(
        &bytes,
        Some(&path.display().to_string()),
        &side,
        &meshlight_ply::ReadOptions::new(),
    )
    .unwrap_or_else(|e| panic!("{e}"))
}

#[test]
fn convert_writes_obj_stl_and_off_that_read_back_bit_for_bit() {
    let dir = tempfile::tempdir().unwrap();
    let ply = corpus("stanford/bun_zipper.ply");
    let original = read_back(&ply).mesh;
    let want = corner_bits(&original);
    for (name, extra, format) in [
        ("rt.obj", None, "OBJ"),
        ("rt.off", None, "OFF"),
        ("rt.stl", None, "STL"),
        ("rta.stl", Some("ascii"), "STL"),
    ] {
        let out = dir.path().join(name);
        let mut args = vec!["convert", ply.to_str().unwrap(), out.to_str().unwrap()];
        if let Some(f) = extra {
            args.extend(["--format", f]);
        }
        let r = meshlight(&args);
        assert!(
            r.status.success(),
            "{name}: {}",
            String::from_utf8_lossy(&r.stderr)
        );
        let back = read_back(&out);
        assert_eq!(back.format.name(), format);
        assert_eq!(
            corner_bits(&back.mesh),
            want,
            "{name}: every corner's position, bit for bit"
        );
        if format == "OFF" {
            assert_eq!(
                back.mesh.positions, original.positions,
                "OFF keeps the vertex list"
            );
        }
    }
    let stl = read_back(&dir.path().join("rta.stl"));
    assert_eq!(
        stl.details.iter().find(|(k, _)| k == "stl").unwrap().1,
        "ascii"
    );
    // OFF keeps polygons and face colours; OBJ takes them into an MTL.
    let coloured = dir.path().join("c.off");
    std::fs::write(
        &coloured,
        "OFF\n5 2 0\n0 0 0\n1 0 0\n1 1 0\n0 1 0\n2 0.5 0\n4 0 1 2 3 255 0 0\n3 1 4 2 0 0 255\n",
    )
    .unwrap();
    for (name, format) in [("c2.off", "OFF"), ("c.obj", "OBJ")] {
        let out = dir.path().join(name);
        let r = meshlight(&["convert", coloured.to_str().unwrap(), out.to_str().unwrap()]);
        assert!(r.status.success(), "{}", String::from_utf8_lossy(&r.stderr));
        let back = read_back(&out);
        assert_eq!(back.format.name(), format);
        assert_eq!(
            back.mesh.faces.size_histogram().get(&4),
            Some(&1),
            "{name} keeps the quad"
        );
        assert_eq!(
            back.mesh.face_colors.as_deref(),
            Some(&[[255, 0, 0, 255], [0, 0, 255, 255]][..]),
            "{name}"
        );
    }
    assert!(dir.path().join("c.mtl").is_file(), "the MTL beside the OBJ");
    // STL: the quad tessellated, the colours in VisCAM's bits.
    let out = dir.path().join("c.stl");
    assert!(
        meshlight(&["convert", coloured.to_str().unwrap(), out.to_str().unwrap()])
            .status
            .success()
    );
    let back = read_back(&out);
    assert_eq!(back.mesh.faces.len(), 3);
    assert_eq!(
        back.mesh.face_colors.as_deref().unwrap()[2],
        [0, 0, 255, 255]
    );
    // OFF is text only.
    let r = meshlight(&[
        "convert",
        coloured.to_str().unwrap(),
        dir.path().join("b.off").to_str().unwrap(),
        "--format",
        "binary_big_endian",
    ]);
    assert_eq!(r.status.code(), Some(2));
}
