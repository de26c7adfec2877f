//! Issue 38 from the command line: a 3D Gaussian Splatting capture is a
//! splat scene for `info` and is drawn as one by `render`.

mod common;

use common::{corpus, meshlight, read_png};

const TRAIN: &str = "loaders_gl/gaussian_train-1000.ply";

#[test]
fn info_says_gaussians_with_the_degree_and_ranges() {
    let file = corpus(TRAIN);
    let r = meshlight(&["info", "--json", file.to_str().unwrap()]);
    assert!(r.status.success(), "{}", String::from_utf8_lossy(&r.stderr));
    let v: serde_json::Value = serde_json::from_slice(&r.stdout).unwrap();
    let m = &v["mesh"];
    assert_eq!(m["kind"], "gaussians");
    assert_eq!(m["sh_degree"], 3);
    assert_eq!(m["gaussians"]["count"], 1000);
    let (lo, hi) = (
        m["gaussians"]["opacity"]["min"].as_f64().unwrap(),
        m["gaussians"]["opacity"]["max"].as_f64().unwrap(),
    );
    assert!(0.0 <= lo && lo <= hi && hi <= 1.0, "{lo} {hi}");
    assert!(m["gaussians"]["scale"]["min"].as_f64().unwrap() > 0.0);
    let text = meshlight(&["info", file.to_str().unwrap()]);
    let text = String::from_utf8_lossy(&text.stdout);
    assert!(text.contains("kind:       gaussians"), "{text}");
    assert!(text.contains("splats:     1000, SH degree 3"), "{text}");
    // The bunny is no splat scene.
    let bunny = corpus("stanford/bun_zipper.ply");
    let r = meshlight(&["info", "--json", bunny.to_str().unwrap()]);
    let v: serde_json::Value = serde_json::from_slice(&r.stdout).unwrap();
    assert_eq!(v["mesh"]["kind"], "mesh");
    assert!(v["mesh"]["gaussians"].is_null());
}

/// `render` draws the capture as the library's splat renderer does (the
/// same bytes), in its colours rather than as grey discs, y down by
/// default; `--up +y` turns it over.
#[test]
fn render_draws_a_capture_as_splats() {
    let dir = tempfile::tempdir().unwrap();
    let file = corpus(TRAIN);
    let out = dir.path().join("train.png");
    let r = meshlight(&[
        "render",
        file.to_str().unwrap(),
        "--size",
        "160x120",
        "-o",
        out.to_str().unwrap(),
    ]);
    let stderr = String::from_utf8_lossy(&r.stderr);
    assert!(r.status.success(), "{stderr}");
    assert!(
        stderr.contains("3D Gaussian Splatting scene (1000 splats, SH degree 3)"),
        "{stderr}"
    );
    let (w, h, png) = read_png(&out);
    assert_eq!((w, h), (160, 120));
    // The library's own image of the same scene.
    let bytes = std::fs::read(&file).unwrap();
    let (g, _) =
        meshlight_pipeline::splats::read_gaussians(&bytes, &meshlight_ply::ReadOptions::new())
            .unwrap();
    let mut sc = meshlight_scene::Scene::default();
    sc.render.width = 160;
    sc.render.height = 120;
    sc.camera.up = [0.0, -1.0, 0.0];
    let (want, _) = meshlight_pipeline::splats::render_gaussians(
        &g,
        meshlight_pipeline::splats::splat_sphere(&g),
        &sc,
        sc.camera.azimuth,
    );
    let want: Vec<u8> = want
        .rgba
        .chunks_exact(4)
        .flat_map(|p| [p[0], p[1], p[2]])
        .collect();
    assert!(png == want, "not the same bytes as the library's render");
    // Colours, not grey: channels differ across the covered pixels.
    let bg = [26u8, 26, 31];
    let px: Vec<&[u8]> = png.chunks_exact(3).filter(|p| p[..3] != bg).collect();
    // (A sparse subsample of a capture: 1,000 splats.)
    assert!(px.len() > 500, "{} pixels covered", px.len());
    let tinted = px
        .iter()
        .filter(|p| p[0].abs_diff(p[1]) > 12 || p[1].abs_diff(p[2]) > 12)
        .count();
    assert!(
        tinted * 10 > px.len(),
        "{tinted} of {} pixels tinted",
        px.len()
    );
    // Turned over with +y up.
    let up = dir.path().join("up.png");
    let r = meshlight(&[
        "render",
        file.to_str().unwrap(),
        "--size",
        "160x120",
        "--up",
        "+y",
        "-o",
        up.to_str().unwrap(),
    ]);
    assert!(r.status.success());
    let (_, _, turned) = read_png(&up);
    let moved = turned
        .chunks_exact(3)
        .zip(png.chunks_exact(3))
        .filter(|(a, b)| a.iter().zip(b.iter()).any(|(x, y)| x.abs_diff(*y) > 16))
        .count();
    assert!(
        moved * 4 > px.len(),
        "{moved} of {} pixels changed",
        px.len()
    );
}

/// A splat scene whose f_rest count makes no SH degree is refused, with
/// the count and the file named.
#[test]
fn a_bad_f_rest_count_is_an_error() {
    let dir = tempfile::tempdir().unwrap();
    let s = meshlight_testkit::gaussian_ply(10, true, &[vec![0.5; 9 + 10 + 1 + 7]]);
    let file = dir.path().join("bad.ply");
    std::fs::write(&file, s).unwrap();
    let out = dir.path().join("bad.png");
    let r = meshlight(&[
        "render",
        file.to_str().unwrap(),
        "-o",
        out.to_str().unwrap(),
    ]);
    let stderr = String::from_utf8_lossy(&r.stderr);
    assert_eq!(r.status.code(), Some(1), "{stderr}");
    assert!(
        stderr.contains("bad.ply") && stderr.contains("10 f_rest"),
        "{stderr}"
    );
    assert!(!out.exists());
}

/// `convert` keeps every property of a splat scene, as of any PLY: to
/// big-endian and back, the scene reads the same, splat for splat.
#[test]
fn convert_keeps_a_splat_scene_whole() {
    let dir = tempfile::tempdir().unwrap();
    let file = corpus(TRAIN);
    let (be, back) = (dir.path().join("be.ply"), dir.path().join("back.ply"));
    convert(&file, &be, "binary_big_endian");
    convert(&be, &back, "binary_little_endian");
    let read = |p: &std::path::Path| {
        let bytes = std::fs::read(p).unwrap();
        meshlight_pipeline::splats::read_gaussians(&bytes, &meshlight_ply::ReadOptions::new())
            .unwrap()
            .0
    };
    let (a, b) = (read(&file), read(&back));
    assert_eq!(a, b);
    assert_eq!(read(&be), a);
    // Every byte of the body comes back.
    assert_eq!(
        std::fs::read(&file).unwrap().len(),
        std::fs::read(&back).unwrap().len()
    );
}

/// PlayCanvas's compressed layout (a file splat-transform wrote, in the
/// splat crate's tests/data): `info` names it and its decoded box, `render`
/// draws it as the same bytes as the uncompressed file splat-transform
/// decoded it to, and `convert` to ascii and back keeps it bit for bit.
#[test]
fn a_compressed_scene_is_read_drawn_and_converted() {
    let data =
        std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("../meshlight-splat/tests/data");
    let packed = data.join("sh3.compressed.ply");
    let plain = data.join("sh3.decompressed.ply");
    let r = meshlight(&["info", "--json", packed.to_str().unwrap()]);
    assert!(r.status.success(), "{}", String::from_utf8_lossy(&r.stderr));
    let v: serde_json::Value = serde_json::from_slice(&r.stdout).unwrap();
    let m = &v["mesh"];
    assert_eq!(m["kind"], "gaussians");
    assert_eq!(m["sh_degree"], 3);
    assert_eq!(m["gaussians"]["count"], 300);
    assert_eq!(m["gaussians"]["compressed"], true);
    let r2 = meshlight(&["info", "--json", plain.to_str().unwrap()]);
    let v2: serde_json::Value = serde_json::from_slice(&r2.stdout).unwrap();
    assert_eq!(v2["mesh"]["gaussians"]["compressed"], false);
    assert_eq!(m["bbox"], v2["mesh"]["bbox"], "the decoded centres' box");
    let text = String::from_utf8_lossy(&meshlight(&["info", packed.to_str().unwrap()]).stdout)
        .into_owned();
    assert!(text.contains("PlayCanvas's compressed layout"), "{text}");
    assert!(!text.contains("refuse"), "{text}");

    let dir = tempfile::tempdir().unwrap();
    let render = |file: &std::path::Path, name: &str| {
        let out = dir.path().join(name);
        let r = meshlight(&[
            "render",
            file.to_str().unwrap(),
            "--size",
            "96x72",
            "-o",
            out.to_str().unwrap(),
        ]);
        assert!(r.status.success(), "{}", String::from_utf8_lossy(&r.stderr));
        read_png(&out).2
    };
    let (a, b) = (render(&packed, "packed.png"), render(&plain, "plain.png"));
    assert_eq!(a, b, "the compressed scene draws as its decoding");
    assert!(
        a.chunks_exact(4).any(|p| p[..3] != a[..3]),
        "something is drawn"
    );

    let (ascii, back) = (dir.path().join("a.ply"), dir.path().join("b.ply"));
    convert(&packed, &ascii, "ascii");
    convert(&ascii, &back, "binary_little_endian");
    let bytes = |p: &std::path::Path| std::fs::read(p).unwrap();
    let body = |b: Vec<u8>| {
        let at = b.windows(11).position(|w| w == b"end_header\n").unwrap() + 11;
        b[at..].to_vec()
    };
    assert_eq!(
        body(bytes(&back)),
        body(bytes(&packed)),
        "every packed word and byte kept"
    );
}

/// `meshlight convert from to --format format`, which must succeed.
fn convert(from: &std::path::Path, to: &std::path::Path, format: &str) {
    let r = meshlight(&[
        "convert",
        from.to_str().unwrap(),
        to.to_str().unwrap(),
        "--format",
        format,
    ]);
    assert!(r.status.success(), "{}", String::from_utf8_lossy(&r.stderr));
}

/// `render --gpu` draws a capture as instanced quads: a still view
/// matches the CPU render (mean 2/255 or less), with 2 x 2 samples too,
/// and `--timings` shows the GPU's stages.
#[test]
fn render_gpu_matches_the_cpu_render() {
    let dir = tempfile::tempdir().unwrap();
    let file = corpus(TRAIN);
    for samples in ["1", "2"] {
        let render = |name: &str, gpu: bool| {
            let out = dir.path().join(name);
            let mut args = vec![
                "render",
                file.to_str().unwrap(),
                "--size",
                "160x120",
                "--samples",
                samples,
                "--timings",
                "-o",
                out.to_str().unwrap(),
            ];
            if gpu {
                args.push("--gpu");
            }
            let r = meshlight(&args);
            let stderr = String::from_utf8_lossy(&r.stderr).into_owned();
            assert!(r.status.success(), "{stderr}");
            (read_png(&out).2, stderr)
        };
        let (cpu, _) = render("cpu.png", false);
        let (gpu, stderr) = render("gpu.png", true);
        let mean = meshlight_testkit::mean_abs_diff(&cpu, &gpu);
        assert!(mean <= 2.0, "{samples} samples: mean {mean:.3}/255");
        assert!(
            stderr.contains("gpu_draw") && stderr.contains("splat_sort"),
            "{stderr}"
        );
        assert!(!stderr.contains("on the CPU"), "{stderr}");
    }
}
