//! `meshlight render` end to end: PNG out, flags over scene files, printed
//! scenes that read back, turntables, timings and errors.

mod common;

use common::{assert_same_picture, corpus, meshlight, read_png};
use serde_json::Value;

fn pixel(img: &(u32, u32, Vec<u8>), x: u32, y: u32) -> [u8; 3] {
    let i = 3 * (y * img.0 + x) as usize;
    [img.2[i], img.2[i + 1], img.2[i + 2]]
}

fn ok(out: &std::process::Output) {
    assert!(
        out.status.success(),
        "exit {:?}\nstderr:\n{}",
        out.status,
        String::from_utf8_lossy(&out.stderr)
    );
}

#[test]
fn the_example_cube_renders_to_a_png() {
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("cube.png");
    let run = meshlight(&[
        "render",
        "--example",
        "cube",
        "-o",
        out.to_str().unwrap(),
        "--size",
        "160x120",
        "--background",
        "0,0,1",
    ]);
    ok(&run);
    let img = read_png(&out);
    assert_eq!((img.0, img.1), (160, 120));
    // The corner is the background; the centre is the lit cube.
    assert_eq!(pixel(&img, 0, 0), [0, 0, 255]);
    let c = pixel(&img, 80, 60);
    assert_ne!(c, [0, 0, 255]);
    assert!(c[0] > 40, "the cube is lit: {c:?}");
    // Three faces are visible in the default three-quarter view: flat faces
    // at crease 60 give few distinct colours away from the edges.
    let mut colours: std::collections::BTreeMap<[u8; 3], usize> = Default::default();
    for y in 0..120 {
        for x in 0..160 {
            *colours.entry(pixel(&img, x, y)).or_default() += 1;
        }
    }
    let big = colours.values().filter(|&&n| n > 300).count();
    assert!(big >= 3, "{colours:?}");
    // No temporary file is left behind.
    let names: Vec<_> = std::fs::read_dir(dir.path()).unwrap().collect();
    assert_eq!(names.len(), 1);
}

#[test]
fn flags_override_the_scene_file_and_printed_scenes_read_back() {
    let dir = tempfile::tempdir().unwrap();
    let scene = dir.path().join("scene.toml");
    std::fs::write(
        &scene,
        "[render]\nwidth = 64\nheight = 48\nshading = \"gouraud\"\n[[light]]\ntype = \"point\"\nposition = [2.0, 2.0, 3.0]\nintensity = [1.0, 0.5, 0.2]\n",
    )
    .unwrap();
    let bunny = corpus("stanford/bun_zipper.ply");
    let a = dir.path().join("a.png");
    let run = meshlight(&[
        "render",
        bunny.to_str().unwrap(),
        "-o",
        a.to_str().unwrap(),
        "--scene",
        scene.to_str().unwrap(),
        "--size",
        "96x72",
        "--print-scene",
    ]);
    ok(&run);
    assert_eq!(read_png(&a).0, 96, "--size wins over the scene");
    let printed = String::from_utf8(run.stdout).unwrap();
    let back = meshlight_scene::Scene::from_toml(&printed).expect("printed scene parses");
    assert_eq!(back.render.width, 96);
    assert_eq!(back.render.shading, meshlight_scene::ShadingKind::Gouraud);
    assert_eq!(back.lights.as_ref().map(Vec::len), Some(1));
    // Fed back in, the printed scene gives the same image, byte for byte.
    let printed_path = dir.path().join("printed.toml");
    std::fs::write(&printed_path, &printed).unwrap();
    let b = dir.path().join("b.png");
    ok(&meshlight(&[
        "render",
        bunny.to_str().unwrap(),
        "-o",
        b.to_str().unwrap(),
        "--scene",
        printed_path.to_str().unwrap(),
    ]));
    assert_eq!(read_png(&a), read_png(&b));
}

#[test]
fn print_scene_alone_prints_the_defaults() {
    let run = meshlight(&["render", "--print-scene"]);
    ok(&run);
    let text = String::from_utf8(run.stdout).unwrap();
    let s = meshlight_scene::Scene::from_toml(&text).unwrap();
    assert_eq!(s.light_sections(), meshlight_scene::default_lights());
    for key in [
        "[camera]",
        "[material]",
        "[render]",
        "[[light]]",
        "specular_model",
        "gamma",
    ] {
        assert!(text.contains(key), "{key} in\n{text}");
    }
}

#[test]
fn turntable_frames_orbit_the_mesh() {
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("spin.png");
    ok(&meshlight(&[
        "render",
        corpus("stanford/bun_zipper.ply").to_str().unwrap(),
        "-o",
        out.to_str().unwrap(),
        "--size",
        "64x48",
        "--turntable",
        "4",
    ]));
    let frames: Vec<_> = (0..4)
        .map(|k| read_png(&dir.path().join(format!("spin-{k:03}.png"))))
        .collect();
    assert!(!out.exists());
    for i in 0..4 {
        for j in i + 1..4 {
            assert_ne!(frames[i], frames[j], "frames {i} and {j}");
        }
    }
}

#[test]
fn timings_report_the_render_stages() {
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("t.png");
    let run = meshlight(&[
        "render",
        "--example",
        "cube",
        "-o",
        out.to_str().unwrap(),
        "--size",
        "32x32",
        "--timings",
        "json",
    ]);
    ok(&run);
    let err = String::from_utf8(run.stderr).unwrap();
    let t: Value = serde_json::from_str(err.lines().last().unwrap()).unwrap();
    for k in [
        "load_ms",
        "normals_ms",
        "render_ms",
        "encode_ms",
        "total_ms",
    ] {
        assert!(t[k].is_number(), "{k} in {t}");
    }
}

#[test]
fn bad_scenes_and_flags_are_clear_errors() {
    let dir = tempfile::tempdir().unwrap();
    let scene = dir.path().join("bad.toml");
    std::fs::write(&scene, "[render]\nwidth = 64\nshadng = \"flat\"\n").unwrap();
    let out = dir.path().join("x.png");
    let run = meshlight(&[
        "render",
        "--example",
        "cube",
        "-o",
        out.to_str().unwrap(),
        "--scene",
        scene.to_str().unwrap(),
    ]);
    assert_eq!(run.status.code(), Some(1));
    let err = String::from_utf8_lossy(&run.stderr);
    assert!(
        err.contains("bad.toml") && err.contains("line 3") && err.contains("shadng"),
        "{err}"
    );
    assert!(!out.exists());
    // A size that is not WxH is a usage error.
    let run = meshlight(&[
        "render",
        "--example",
        "cube",
        "-o",
        "y.png",
        "--size",
        "big",
    ]);
    assert_eq!(run.status.code(), Some(2));
    // The input is never overwritten: as a .ply output it is no image
    // format (a usage error); named like an image, it is refused.
    for (name, code) in [("in.ply", 2), ("in.png", 1)] {
        let input = dir.path().join(name);
        std::fs::copy(corpus("stanford/bun_zipper.ply"), &input).unwrap();
        let before = std::fs::read(&input).unwrap();
        let run = meshlight(&[
            "render",
            input.to_str().unwrap(),
            "-o",
            input.to_str().unwrap(),
        ]);
        assert_eq!(run.status.code(), Some(code), "{name}");
        assert_eq!(std::fs::read(&input).unwrap(), before);
    }
}

#[test]
fn a_bare_timings_flag_before_the_command_does_not_eat_it() {
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("t.png");
    let run = meshlight(&[
        "--timings",
        "render",
        "--example",
        "cube",
        "-o",
        out.to_str().unwrap(),
        "--size",
        "16x16",
    ]);
    ok(&run);
    assert!(String::from_utf8_lossy(&run.stderr).contains("render"));
    assert!(out.exists());
}

#[test]
fn gpu_flag_renders_the_same_image_through_wgpu() {
    let dir = tempfile::tempdir().unwrap();
    let (cpu, gpu) = (dir.path().join("cpu.png"), dir.path().join("gpu.png"));
    let bunny = corpus("stanford/bun_zipper.ply");
    for (out, extra) in [(&cpu, None), (&gpu, Some("--gpu"))] {
        let mut args = vec![
            "render",
            bunny.to_str().unwrap(),
            "-o",
            out.to_str().unwrap(),
            "--size",
            "120x90",
        ];
        args.extend(extra);
        ok(&meshlight(&args));
    }
    let (a, b) = (read_png(&cpu), read_png(&gpu));
    assert_same_picture("render --gpu vs render", &b, &a, false);
    assert_ne!(
        pixel(&b, 60, 45),
        pixel(&b, 0, 0),
        "the bunny is in the GPU image"
    );
}

#[test]
fn shadows_and_the_ground_change_the_picture_the_same_on_the_gpu() {
    let dir = tempfile::tempdir().unwrap();
    let path = |n: &str| dir.path().join(n).to_str().unwrap().to_owned();
    let base = [
        "render",
        "--example",
        "cube",
        "--size",
        "160x120",
        "--elevation",
        "30",
        "--azimuth",
        "30",
    ];
    let run = |extra: &[&str], out: &str| {
        let mut args: Vec<&str> = base.to_vec();
        args.extend_from_slice(extra);
        args.extend_from_slice(&["-o", out]);
        meshlight(&args)
    };
    let (plain, ground, shadowed) = (path("plain.png"), path("ground.png"), path("shadowed.png"));
    ok(&run(&[], &plain));
    ok(&run(&["--ground"], &ground));
    ok(&run(&["--ground", "--shadows"], &shadowed));
    let (a, b, c) = (
        read_png(plain.as_ref()),
        read_png(ground.as_ref()),
        read_png(shadowed.as_ref()),
    );
    // The ground covers the background under the cube; shadows darken some
    // of it and of the cube, and brighten nothing.
    let bottom = |img: &(u32, u32, Vec<u8>)| pixel(img, 5, img.1 - 3);
    assert_ne!(bottom(&a), bottom(&b));
    let darker = b.2.iter().zip(&c.2).filter(|(x, y)| y < x).count();
    let brighter = b.2.iter().zip(&c.2).filter(|(x, y)| y > x).count();
    assert!(
        darker > 300 && brighter == 0,
        "{darker} darker, {brighter} brighter"
    );
    // The GPU draws the same shadows and ground (its maps have the CPU's
    // frames, texels and bias).
    let gpu = path("gpu.png");
    ok(&run(&["--ground", "--shadows", "--gpu"], &gpu));
    let d = read_png(gpu.as_ref());
    assert_same_picture("render --gpu --ground --shadows vs the CPU", &d, &c, false);
    let lit = d.2.iter().zip(&b.2).filter(|(x, y)| x < y).count();
    assert!(lit > 300, "{lit} pixels darker on the GPU with shadows");
}

#[test]
fn on_opengl_alone_render_gpu_draws_what_the_cpu_draws() {
    // WGPU_BACKEND=gl: Mesa's llvmpipe through OpenGL, as on a machine
    // without Vulkan. It cannot render to an f32 target, takes flat inputs
    // from a triangle's last vertex, and makes a one-layer or six-layer
    // texture a plain 2-D texture or a cube map; each once broke --gpu
    // there (exit 1, flat faces lit by a neighbour's normal, everything in
    // shadow). Flat shading, shadows from a directional light and from a
    // point light (six faces) on the ground, against the CPU.
    let dir = tempfile::tempdir().unwrap();
    let scene = dir.path().join("point.toml");
    std::fs::write(
        &scene,
        "[[light]]\ntype = \"point\"\nposition = [-0.9, 1.1, 0.5]\nintensity = 0.9\nambient = 0.1\nshadows = true\n",
    )
    .unwrap();
    let bunny = corpus("stanford/bun_zipper.ply");
    let cases: [&[&str]; 3] = [
        &["--shading", "flat"],
        &["--shadows", "--ground"],
        &["--ground", "--scene", scene.to_str().unwrap()],
    ];
    for extra in cases {
        let (cpu, gpu) = (dir.path().join("cpu.png"), dir.path().join("gl.png"));
        for (out, gl) in [(&cpu, false), (&gpu, true)] {
            let mut args = vec![
                "render",
                bunny.to_str().unwrap(),
                "-o",
                out.to_str().unwrap(),
                "--size",
                "160x120",
            ];
            args.extend_from_slice(extra);
            let mut cmd = std::process::Command::new(env!("CARGO_BIN_EXE_meshlight"));
            cmd.args(&args);
            if gl {
                cmd.arg("--gpu").env("WGPU_BACKEND", "gl");
            }
            ok(&cmd.output().unwrap());
        }
        let (a, b) = (read_png(&cpu), read_png(&gpu));
        assert_same_picture(
            &format!("WGPU_BACKEND=gl render --gpu {extra:?}"),
            &b,
            &a,
            extra[1] == "flat",
        );
    }
}

/// `--print-scene` shows every key of docs/scene.md's tables, section by
/// section: the set ones as `key = value`, the unset ones as comments.
#[test]
fn print_scene_shows_every_key_of_the_scene_docs() {
    let doc = std::fs::read_to_string(concat!(env!("CARGO_MANIFEST_DIR"), "/../../docs/scene.md"))
        .unwrap();
    let keys_by_section =
        |text: &str, heading: fn(&str) -> Option<String>, key: fn(&str) -> Option<String>| {
            let mut out = std::collections::BTreeSet::new();
            let mut section = String::new();
            for line in text.lines() {
                if let Some(h) = heading(line) {
                    section = h;
                } else if let Some(k) = key(line) {
                    out.insert((section.clone(), k));
                }
            }
            out
        };
    // docs: "## `[camera]`" headings, "| `key` | default | meaning |" rows.
    let documented = keys_by_section(
        &doc,
        |l| {
            l.strip_prefix("## `")
                .and_then(|h| h.strip_suffix('`'))
                .map(|h| h.trim_matches(['[', ']']).to_owned())
        },
        |l| {
            l.strip_prefix("| `")
                .and_then(|r| r.split('`').next())
                .map(str::to_owned)
        },
    );
    let run = meshlight(&["render", "--print-scene"]);
    ok(&run);
    let text = String::from_utf8(run.stdout).unwrap();
    let printed = keys_by_section(
        &text,
        |l| {
            l.strip_prefix('[')
                .map(|h| h.trim_matches(['[', ']']).to_owned())
        },
        |l| {
            let l = l.strip_prefix("# ").unwrap_or(l);
            l.split_once(" = ").map(|(k, _)| k.to_owned())
        },
    );
    assert!(documented.len() > 40, "{documented:?}");
    assert_eq!(printed, documented, "printed:\n{text}");
    // And it still reads back as a scene.
    meshlight_scene::Scene::from_toml(&text).unwrap();
}
