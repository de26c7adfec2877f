//! Point clouds from the command line: every cloud of the corpus that loads
//! draws something, files with nothing to draw are errors (never an empty
//! picture, never a panic), non-finite vertices are skipped and counted.

mod common;

use common::{compare_covered, corpus, meshlight, read_png};
use meshlight_testkit::corpus_dir;

/// The corpus files MANIFEST.tsv marks `points-only`.
fn clouds() -> Vec<String> {
    let manifest = std::fs::read_to_string(corpus("MANIFEST.tsv")).unwrap();
    manifest
        .lines()
        .skip(1)
        .filter_map(|l| {
            let cols: Vec<&str> = l.split('\t').collect();
            (cols.len() > 7 && cols[7].split(',').any(|f| f == "points-only"))
                .then(|| cols[0].to_owned())
        })
        .collect()
}

/// Pixels of a render that differ from its top-left (background) pixel.
fn drawn(img: &(u32, u32, Vec<u8>)) -> usize {
    let bg = &img.2[..3];
    img.2.chunks_exact(3).filter(|p| *p != bg).count()
}

#[test]
fn every_corpus_cloud_that_loads_draws_points() {
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("cloud.png");
    let (mut drew, mut nothing, mut no_xyz, mut refused) = (0, 0, 0, 0);
    let files = clouds();
    assert!(files.len() >= 100, "{} points-only files", files.len());
    for f in &files {
        let path = corpus_dir().join(f);
        let run = meshlight(&[
            "render",
            path.to_str().unwrap(),
            "-o",
            out.to_str().unwrap(),
            "--size",
            "80x60",
        ]);
        let err = String::from_utf8_lossy(&run.stderr);
        match run.status.code() {
            Some(0) => {
                let img = read_png(&out);
                assert!(drawn(&img) > 0, "{f}: an empty picture");
                drew += 1;
            }
            Some(1) if err.contains("has no x y z") => no_xyz += 1,
            Some(1) if err.contains("nothing to draw") => nothing += 1,
            Some(1) => refused += 1,
            other => panic!("{f}: exit {other:?}: {err}"),
        }
        let _ = std::fs::remove_file(&out);
    }
    // The counts the point-cloud issue found in the corpus: 49 clouds load,
    // 6 files have no vertices, the rest are malformed. Of the 49, 21 are
    // other libraries' tests whose vertex element has no x y z (properties
    // a to h): drawn as a dot at the origin until issue 37, refused since.
    assert_eq!((drew, no_xyz, nothing), (28, 21, 6), "{refused} refused");
}

#[test]
fn nothing_to_draw_is_an_error_for_cpu_and_gpu() {
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("empty.png");
    let empty = corpus("trimesh/empty.ply");
    for gpu in [false, true] {
        let mut args = vec![
            "render",
            empty.to_str().unwrap(),
            "-o",
            out.to_str().unwrap(),
        ];
        if gpu {
            args.push("--gpu");
        }
        let run = meshlight(&args);
        let err = String::from_utf8_lossy(&run.stderr);
        assert_eq!(run.status.code(), Some(1), "gpu {gpu}: {err}");
        assert!(
            err.contains("empty.ply") && err.contains("nothing to draw"),
            "{err}"
        );
        assert!(!out.exists());
    }
    // info still describes it.
    let run = meshlight(&["info", empty.to_str().unwrap(), "--json"]);
    assert!(run.status.success());
}

#[test]
fn info_tells_a_cloud_and_its_non_finite_points() {
    let f = corpus("draco/float_inf_point_cloud.ply");
    let run = meshlight(&["info", f.to_str().unwrap(), "--json"]);
    assert!(run.status.success());
    let v: serde_json::Value = serde_json::from_slice(&run.stdout).unwrap();
    let m = &v["mesh"];
    assert_eq!(m["kind"], "points");
    assert_eq!(m["vertices"], 16);
    assert_eq!(m["non_finite_vertices"], 3);
    assert_eq!(m["points"], 13);
    let run = meshlight(&["info", f.to_str().unwrap()]);
    let text = String::from_utf8_lossy(&run.stdout);
    assert!(
        text.contains("points:     13 (3 non-finite, skipped)"),
        "{text}"
    );
    assert!(
        !text.contains("surface:") && !text.contains("tessellation:"),
        "{text}"
    );
    // A mesh is a mesh.
    let run = meshlight(&["info", "--example", "cube", "--json"]);
    let v: serde_json::Value = serde_json::from_slice(&run.stdout).unwrap();
    assert_eq!(v["mesh"]["kind"], "mesh");
    assert_eq!(v["mesh"]["non_finite_vertices"], 0);
}

#[test]
fn a_nan_vertex_is_skipped_with_its_faces_and_counted() {
    // The lecture cube plus a NaN vertex that no face uses and one that a
    // ninth triangle uses: both skipped, that face dropped, a warning says
    // so, and the picture is the cube's.
    let dir = tempfile::tempdir().unwrap();
    let cube = std::fs::read_to_string(concat!(
        env!("CARGO_MANIFEST_DIR"),
        "/../../testdata/ply/lecture_cube.ply"
    ))
    .unwrap();
    let holed = cube
        .replace("element vertex 8", "element vertex 10")
        .replace("element face 6", "element face 7")
        .replace("-1 1 -1\n", "-1 1 -1\nnan 0 0\n0 inf 0\n")
        .trim_end()
        .to_owned()
        + "\n3 0 1 9\n";
    let path = dir.path().join("holed.ply");
    std::fs::write(&path, holed).unwrap();
    let (a, b) = (dir.path().join("a.png"), dir.path().join("b.png"));
    let run = meshlight(&[
        "render",
        path.to_str().unwrap(),
        "-o",
        a.to_str().unwrap(),
        "--size",
        "96x72",
    ]);
    let err = String::from_utf8_lossy(&run.stderr);
    assert!(run.status.success(), "{err}");
    assert!(
        err.contains("2 vertices with a non-finite position skipped, with the 1 faces"),
        "{err}"
    );
    let run = meshlight(&[
        "render",
        "--example",
        "cube",
        "-o",
        b.to_str().unwrap(),
        "--size",
        "96x72",
    ]);
    assert!(run.status.success());
    assert_eq!(read_png(&a), read_png(&b), "the framing is the cube's");
}

#[test]
fn any_mesh_can_be_drawn_as_points() {
    let dir = tempfile::tempdir().unwrap();
    let bunny = corpus("stanford/bun_zipper.ply");
    let (tri, pts) = (dir.path().join("t.png"), dir.path().join("p.png"));
    for (out, extra) in [(&tri, None), (&pts, Some("--points"))] {
        let mut args = vec![
            "render",
            bunny.to_str().unwrap(),
            "-o",
            out.to_str().unwrap(),
            "--size",
            "120x90",
        ];
        args.extend(extra);
        let run = meshlight(&args);
        assert!(
            run.status.success(),
            "{}",
            String::from_utf8_lossy(&run.stderr)
        );
    }
    let (t, p) = (read_png(&tri), read_png(&pts));
    assert_ne!(t, p);
    // The splats from the density rule close the surface: nearly as many
    // pixels as the triangles cover.
    assert!(
        drawn(&p) as f64 > 0.9 * drawn(&t) as f64,
        "{} vs {}",
        drawn(&p),
        drawn(&t)
    );
    // A point size from the flag, and a scene that asks for triangles of a cloud.
    let run = meshlight(&[
        "render",
        bunny.to_str().unwrap(),
        "-o",
        pts.to_str().unwrap(),
        "--points",
        "--point-size",
        "0",
    ]);
    // A flag value out of range is a usage error.
    assert_eq!(run.status.code(), Some(2));
    let scene = dir.path().join("tri.toml");
    std::fs::write(&scene, "[render]\nprimitive = \"triangles\"\n").unwrap();
    let cloud = corpus("pyntcloud/sphere.ply");
    let run = meshlight(&[
        "render",
        cloud.to_str().unwrap(),
        "-o",
        pts.to_str().unwrap(),
        "--scene",
        scene.to_str().unwrap(),
    ]);
    let err = String::from_utf8_lossy(&run.stderr);
    assert_eq!(run.status.code(), Some(1), "{err}");
    assert!(err.contains("no faces to draw as triangles"), "{err}");
}

#[test]
fn estimated_normals_light_a_cloud_and_convert_writes_them() {
    let dir = tempfile::tempdir().unwrap();
    let scan = corpus("stanford/bunny_chin_rangescan.ply");
    // convert: nx ny nz added, the range_grid element kept, no face element.
    let out = dir.path().join("chin.ply");
    let run = meshlight(&[
        "convert",
        scan.to_str().unwrap(),
        out.to_str().unwrap(),
        "--normals",
        "estimate",
        "--neighbours",
        "12",
    ]);
    assert!(
        run.status.success(),
        "{}",
        String::from_utf8_lossy(&run.stderr)
    );
    let run = meshlight(&["info", out.to_str().unwrap(), "--json"]);
    let v: serde_json::Value = serde_json::from_slice(&run.stdout).unwrap();
    let names: Vec<&str> = v["elements"]
        .as_array()
        .unwrap()
        .iter()
        .map(|e| e["name"].as_str().unwrap())
        .collect();
    assert_eq!(names, ["vertex", "range_grid"]);
    assert_eq!(v["elements"][1]["count"], 204_800);
    assert_eq!(v["mesh"]["normals"], true);
    assert_eq!(v["mesh"]["points"], 37_738);
    let bytes = std::fs::read(&out).unwrap();
    let (_, ply, _) = meshlight_ply::read_mesh(&bytes, &meshlight_ply::ReadOptions::new()).unwrap();
    let normals = ply.normals.unwrap();
    assert!(normals.iter().all(|n| {
        let l = (n[0] * n[0] + n[1] * n[1] + n[2] * n[2]).sqrt();
        (l - 1.0).abs() < 1e-4
    }));
    // The range_grid's values came through unchanged.
    let original = std::fs::read(&scan).unwrap();
    let a = meshlight_ply::read(&original, &meshlight_ply::ReadOptions::new()).unwrap();
    let b = meshlight_ply::read(&bytes, &meshlight_ply::ReadOptions::new()).unwrap();
    assert_eq!(a.elements[1], b.elements[1]);

    // render: lit by the estimates (shades of grey), against the flat
    // silhouette of the unlit cloud; --timings names the three stages.
    let (lit, unlit) = (dir.path().join("lit.png"), dir.path().join("unlit.png"));
    let run = meshlight(&[
        "render",
        scan.to_str().unwrap(),
        "-o",
        lit.to_str().unwrap(),
        "--size",
        "160x120",
        "--normals",
        "estimate",
        "--timings=json",
    ]);
    let err = String::from_utf8_lossy(&run.stderr);
    assert!(run.status.success(), "{err}");
    let timings: serde_json::Value = serde_json::from_str(err.lines().last().unwrap()).unwrap();
    for stage in [
        "normals_knn_ms",
        "normals_pca_ms",
        "normals_orient_ms",
        "normals_ms",
    ] {
        assert!(timings[stage].as_f64().is_some(), "{stage}: {err}");
    }
    let run = meshlight(&[
        "render",
        scan.to_str().unwrap(),
        "-o",
        unlit.to_str().unwrap(),
        "--size",
        "160x120",
        "--normals",
        "keep",
        "--edl",
        "off",
    ]);
    assert!(String::from_utf8_lossy(&run.stderr).contains("drawn unlit"));
    // By default ("auto") a cloud without normals or colours is estimated:
    // the same picture as --normals estimate, and a note that says so.
    let auto = dir.path().join("auto.png");
    let run = meshlight(&[
        "render",
        scan.to_str().unwrap(),
        "-o",
        auto.to_str().unwrap(),
        "--size",
        "160x120",
    ]);
    let err = String::from_utf8_lossy(&run.stderr);
    assert!(
        err.contains("normals were estimated from each point's 16 nearest neighbours"),
        "{err}"
    );
    assert_eq!(
        read_png(&auto),
        read_png(&lit),
        "auto estimates as --normals estimate does"
    );
    let shades = |img: &(u32, u32, Vec<u8>)| {
        img.2
            .chunks_exact(3)
            .collect::<std::collections::BTreeSet<_>>()
            .len()
    };
    let (l, u) = (read_png(&lit), read_png(&unlit));
    assert!(shades(&u) <= 3, "unlit: one colour and the background");
    assert!(shades(&l) > 100, "lit: {} shades", shades(&l));
    // The same pixels are covered either way.
    assert_eq!(drawn(&l), drawn(&u));
    // Out-of-range settings are refused.
    let run = meshlight(&[
        "render",
        scan.to_str().unwrap(),
        "-o",
        lit.to_str().unwrap(),
        "--normals",
        "estimate",
        "--neighbours",
        "2",
    ]);
    assert_eq!(run.status.code(), Some(2));
}

/// A coloured cloud without normals (two nested spheres coloured by
/// position), as ascii PLY.
fn coloured_cloud(path: &std::path::Path) {
    let mut points = meshlight_testkit::sphere_cloud(12_000);
    points.extend(
        meshlight_testkit::sphere_cloud(5_000)
            .into_iter()
            .map(|p| p * 0.6),
    );
    let mut text = format!(
        "ply\nformat ascii 1.0\nelement vertex {}\nproperty float x\nproperty float y\nproperty float z\nproperty uchar red\nproperty uchar green\nproperty uchar blue\nend_header\n",
        points.len()
    );
    for p in &points {
        let c = (*p * 0.5 + glam::Vec3::splat(0.5)) * 255.0;
        text.push_str(&format!(
            "{} {} {} {} {} {}\n",
            p.x, p.y, p.z, c.x as u8, c.y as u8, c.z as u8
        ));
    }
    std::fs::write(path, text).unwrap();
}

#[test]
fn a_coloured_cloud_without_normals_gets_eye_dome_lighting_on_cpu_gpu_and_gl() {
    let dir = tempfile::tempdir().unwrap();
    let cloud = dir.path().join("cloud.ply");
    coloured_cloud(&cloud);
    let render = |name: &str, extra: &[&str], gl: bool| {
        let out = dir.path().join(name);
        let mut cmd = std::process::Command::new(env!("CARGO_BIN_EXE_meshlight"));
        cmd.args([
            "render",
            cloud.to_str().unwrap(),
            "-o",
            out.to_str().unwrap(),
            "--size",
            "200x150",
        ])
        .args(extra);
        if gl {
            cmd.env("WGPU_BACKEND", "gl");
        }
        let run = cmd.output().unwrap();
        assert!(
            run.status.success(),
            "{extra:?}: {}",
            String::from_utf8_lossy(&run.stderr)
        );
        (
            read_png(&out),
            String::from_utf8_lossy(&run.stderr).into_owned(),
        )
    };
    let (auto, note) = render("auto.png", &[], false);
    assert!(note.contains("eye-dome lighting"), "{note}");
    let (on, _) = render("on.png", &["--edl", "on"], false);
    assert_eq!(auto, on, "auto is on for a coloured cloud without normals");
    let (off, note_off) = render("off.png", &["--edl", "off"], false);
    assert!(!note_off.contains("eye-dome"), "{note_off}");
    let (changed, _) = compare_covered(&off, &auto, false);
    assert!(changed > 5.0, "eye-dome lighting changed {changed:.3}/255");
    for gl in [false, true] {
        let (gpu, _) = render("gpu.png", &["--gpu"], gl);
        let (mean, _) = compare_covered(&gpu, &auto, false);
        assert!(mean <= 2.0, "--gpu (gl: {gl}): mean {mean:.3}/255");
    }
    // A lit cloud (estimated normals) gets none unless asked.
    let (lit, _) = render("lit.png", &["--normals", "estimate"], false);
    let (lit_on, _) = render(
        "lit_on.png",
        &["--normals", "estimate", "--edl", "on"],
        false,
    );
    assert_ne!(lit, lit_on);
    let (lit_off, _) = render(
        "lit_off.png",
        &["--normals", "estimate", "--edl", "off"],
        false,
    );
    assert_eq!(lit, lit_off);
}
