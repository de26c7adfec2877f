//! `meshlight view` in a real window, under Xvfb (started with `-displayfd`,
//! never on a fixed display number), driven with real X input through
//! xdotool. .ci/run installs xvfb and xdotool; without them these tests fail
//! rather than skip.

mod common;

use std::io::{BufRead, BufReader};
use std::process::{Child, Command, Stdio};

use common::{assert_same_picture, corpus, mean_abs_diff, meshlight, read_png};

/// An X server for one test, killed when dropped.
struct Xvfb {
    child: Child,
    display: String,
    /// Xvfb's stdout, kept open: a server writing to a closed pipe dies.
    _stdout: BufReader<std::process::ChildStdout>,
}

impl Xvfb {
    fn start() -> Xvfb {
        // -noreset: the server keeps running when its last client leaves
        // (xdotool connects and disconnects between the app's connections).
        let mut child = Command::new("Xvfb")
            .args([
                "-displayfd",
                "1",
                "-screen",
                "0",
                "1280x800x24",
                "-nolisten",
                "tcp",
                "-noreset",
            ])
            .stdout(Stdio::piped())
            .stderr(Stdio::null())
            .spawn()
            .expect("Xvfb (apt-get install xvfb; .ci/run installs it)");
        let mut stdout = BufReader::new(child.stdout.take().unwrap());
        let mut line = String::new();
        stdout
            .read_line(&mut line)
            .expect("Xvfb prints its display number");
        let n = line.trim();
        assert!(!n.is_empty(), "Xvfb did not start");
        Xvfb {
            child,
            display: format!(":{n}"),
            _stdout: stdout,
        }
    }
}

impl Drop for Xvfb {
    fn drop(&mut self) {
        let _ = self.child.kill();
        let _ = self.child.wait();
    }
}

/// `meshlight view ARGS`, which must succeed.
fn view_ok(x: &Xvfb, args: &[&str]) {
    let run = view(x, args);
    assert!(
        run.status.success(),
        "{}",
        String::from_utf8_lossy(&run.stderr)
    );
}

fn view(x: &Xvfb, args: &[&str]) -> std::process::Output {
    let runtime = tempfile::tempdir().unwrap();
    Command::new(env!("CARGO_BIN_EXE_meshlight"))
        .arg("view")
        .args(args)
        .env("DISPLAY", &x.display)
        .env("XDG_RUNTIME_DIR", runtime.path())
        .output()
        .expect("run meshlight view")
}

#[test]
fn a_portrait_window_with_the_panel_frames_the_mesh_for_the_view_it_leaves() {
    // 500 x 600 with the 300-point panel leaves a 200 x 600 view: the mesh
    // is fitted to that, as render fits it to a 200 x 600 image.
    let x = Xvfb::start();
    let dir = tempfile::tempdir().unwrap();
    // The built-in cube loads before the first frame lays the panel out:
    // it was framed for the whole window, and cropped.
    let shot = dir.path().join("shot.png");
    view_ok(
        &x,
        &[
            "--example",
            "cube",
            "--size",
            "500x600",
            "--screenshot-after",
            "4",
            shot.to_str().unwrap(),
        ],
    );
    let img = read_png(&shot);
    assert_eq!((img.0, img.1), (200, 600));
    let cpu = dir.path().join("cpu.png");
    let r = meshlight(&[
        "render",
        "--example",
        "cube",
        "--size",
        "200x600",
        "-o",
        cpu.to_str().unwrap(),
    ]);
    assert!(r.status.success());
    assert_same_picture(
        "window with the panel vs render",
        &img,
        &read_png(&cpu),
        true,
    );
}

#[test]
fn the_window_draws_the_mesh_and_saves_what_render_draws() {
    let x = Xvfb::start();
    let dir = tempfile::tempdir().unwrap();
    let bunny = corpus("stanford/bun_zipper.ply");
    let shot = dir.path().join("shot.png");
    view_ok(
        &x,
        &[
            bunny.to_str().unwrap(),
            "--size",
            "200x150",
            "--no-panel",
            "--screenshot-after",
            "3",
            shot.to_str().unwrap(),
        ],
    );
    let img = read_png(&shot);
    assert_eq!((img.0, img.1), (200, 150));
    // Not blank: the bunny is in the middle, the corner is background.
    let px = |x: u32, y: u32| {
        let i = 3 * (y * img.0 + x) as usize;
        [img.2[i], img.2[i + 1], img.2[i + 2]]
    };
    assert_ne!(px(100, 80), px(0, 0));
    let distinct: std::collections::BTreeSet<[u8; 3]> = (0..150)
        .flat_map(|y| (0..200).map(move |x| (x, y)))
        .map(|(x, y)| px(x, y))
        .collect();
    assert!(distinct.len() > 50, "{} colours", distinct.len());
    // The same scene headless, on the CPU: the same image.
    let cpu = dir.path().join("cpu.png");
    let r = meshlight(&[
        "render",
        bunny.to_str().unwrap(),
        "--size",
        "200x150",
        "-o",
        cpu.to_str().unwrap(),
    ]);
    assert!(r.status.success());
    assert_same_picture("window vs render", &img, &read_png(&cpu), false);

    // A spotlight changes what the window shows.
    let scene = dir.path().join("spot.toml");
    std::fs::write(
        &scene,
        "[[light]]\ntype = \"spot\"\nposition = [0.0, 3.0, 2.0]\ndirection = [0.0, -1.0, -0.7]\ncutoff = 15.0\nexponent = 4.0\nintensity = [1.0, 0.3, 0.2]\nambient = 0.1\n",
    )
    .unwrap();
    let lit = dir.path().join("lit.png");
    view_ok(
        &x,
        &[
            bunny.to_str().unwrap(),
            "--size",
            "200x150",
            "--scene",
            scene.to_str().unwrap(),
            "--no-panel",
            "--screenshot-after",
            "2",
            lit.to_str().unwrap(),
        ],
    );
    let changed = mean_abs_diff(&img.2, &read_png(&lit).2);
    assert!(
        changed > 5.0,
        "the spotlight changed the image by only {changed}/255"
    );
}

#[test]
fn without_a_display_view_is_a_clear_error() {
    let runtime = tempfile::tempdir().unwrap();
    let out = Command::new(env!("CARGO_BIN_EXE_meshlight"))
        .args(["view", "--example", "cube"])
        .env_remove("DISPLAY")
        .env_remove("WAYLAND_DISPLAY")
        .env("XDG_RUNTIME_DIR", runtime.path())
        .output()
        .unwrap();
    assert_eq!(out.status.code(), Some(1));
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(err.contains("error:"), "{err}");
}

/// Runs xdotool on the test's display; panics when it fails.
fn xdo(x: &Xvfb, args: &[&str]) -> String {
    let out = Command::new("xdotool")
        .args(args)
        .env("DISPLAY", &x.display)
        .output()
        .expect("xdotool (apt-get install xdotool; .ci/run installs it)");
    assert!(
        out.status.success(),
        "xdotool {args:?}: {}",
        String::from_utf8_lossy(&out.stderr)
    );
    String::from_utf8_lossy(&out.stdout).trim().to_string()
}

/// Starts `meshlight view ARGS --size 800x500` on the test's display, in
/// `dir` (where its screenshots go), with stderr kept for failures.
fn spawn_view(x: &Xvfb, dir: &std::path::Path, runtime: &std::path::Path, args: &[&str]) -> Child {
    Command::new(env!("CARGO_BIN_EXE_meshlight"))
        .arg("view")
        .args(args)
        .args(["--size", "800x500"])
        .current_dir(dir)
        .env("DISPLAY", &x.display)
        .env("XDG_RUNTIME_DIR", runtime)
        .env("MESHLIGHT_LAYOUT_FILE", dir.join("layout.txt"))
        .stderr(Stdio::piped())
        .spawn()
        .expect("run meshlight view")
}

/// The centre of a panel control, in window pixels, and its width, as the
/// window itself reports it (`MESHLIGHT_LAYOUT_FILE`: `role<TAB>label<TAB>x
/// y width height` lines from egui's accessibility tree): the test finds the
/// control by its role and the words it shows, wherever the panel's rows put
/// it.
fn control(dir: &std::path::Path, role: &str, label: &str) -> (f32, f32, f32) {
    let mut found = None;
    wait_for(&format!("the panel's {role} {label:?}"), || {
        let text = std::fs::read_to_string(dir.join("layout.txt")).unwrap_or_default();
        found = text.lines().find_map(|l| {
            let mut cols = l.split('\t');
            let (r, n, rect) = (cols.next()?, cols.next()?, cols.next()?);
            let v: Vec<f32> = rect.split(' ').filter_map(|x| x.parse().ok()).collect();
            (r == role && n == label && v.len() == 4)
                .then(|| (v[0] + v[2] / 2.0, v[1] + v[3] / 2.0, v[2]))
        });
        found.is_some()
    });
    found.unwrap()
}

/// The window of the `meshlight view` running as `child`, once it appears
/// (fails with the program's stderr if it exits first).
fn find_window(x: &Xvfb, child: &mut Child) -> String {
    let mut window = String::new();
    wait_for("the window", || {
        if let Some(status) = child.try_wait().unwrap() {
            let mut err = String::new();
            if let Some(e) = child.stderr.as_mut() {
                let _ = std::io::Read::read_to_string(e, &mut err);
            }
            panic!("meshlight view exited ({status}) before its window appeared: {err}");
        }
        let out = Command::new("xdotool")
            .args(["search", "--name", "^meshlight"])
            .env("DISPLAY", &x.display)
            .output()
            .expect("xdotool (apt-get install xdotool; .ci/run installs it)");
        window = String::from_utf8_lossy(&out.stdout)
            .lines()
            .next()
            .unwrap_or("")
            .to_string();
        !window.is_empty()
    });
    window
}

/// Waits up to a minute for `f` to hold.
fn wait_for(what: &str, mut f: impl FnMut() -> bool) {
    let start = std::time::Instant::now();
    while !f() {
        assert!(
            start.elapsed() < std::time::Duration::from_secs(60),
            "timed out waiting for {what}"
        );
        std::thread::sleep(std::time::Duration::from_millis(100));
    }
}

/// Presses S and waits for a new numbered screenshot and its scene.
fn screenshot(x: &Xvfb, dir: &std::path::Path) -> (std::path::PathBuf, String) {
    let count = || {
        std::fs::read_dir(dir)
            .unwrap()
            .filter(|e| {
                let name = e.as_ref().unwrap().file_name();
                let name = name.to_string_lossy();
                name.starts_with("meshlight-screenshot-") && name.ends_with(".toml")
            })
            .count()
    };
    let before = count();
    xdo(x, &["key", "s"]);
    wait_for("the screenshot", || count() > before);
    // The newest pair, once no more are coming.
    let mut last = count();
    loop {
        std::thread::sleep(std::time::Duration::from_millis(300));
        let now = count();
        if now == last {
            break;
        }
        last = now;
    }
    let png = dir.join(format!("meshlight-screenshot-{:03}.png", last - 1));
    let toml = png.with_extension("toml");
    assert!(png.is_file(), "{}", png.display());
    (png, std::fs::read_to_string(&toml).unwrap())
}

#[test]
fn real_input_orbits_switches_shading_and_adds_a_spotlight() {
    let x = Xvfb::start();
    let dir = tempfile::tempdir().unwrap();
    let runtime = tempfile::tempdir().unwrap();
    let bunny = corpus("stanford/bun_zipper.ply");
    let mut child = spawn_view(&x, dir.path(), runtime.path(), &[bunny.to_str().unwrap()]);
    // The window appears at once; its title counts the triangles once loaded.
    let window = find_window(&x, &mut child);
    wait_for("the bunny to load", || {
        xdo(&x, &["getwindowname", &window]).contains(" 69451 triangles")
    });
    xdo(&x, &["windowfocus", "--sync", &window]);
    let (shot0, scene0) = screenshot(&x, dir.path());

    // A click on the bunny opens the lighting inspector; the next saved scene
    // records its numbers as comments, and the clamped sum is the pixel the
    // window drew there (the equation on the CPU against the GPU's pixel).
    xdo(&x, &["mousemove", "--window", &window, "560", "300"]);
    std::thread::sleep(std::time::Duration::from_millis(300));
    xdo(&x, &["click", "1"]);
    std::thread::sleep(std::time::Duration::from_millis(500));
    let (shot_i, scene_i) = screenshot(&x, dir.path());
    let comment = |key: &str| -> Vec<f32> {
        let line = scene_i
            .lines()
            .find_map(|l| l.strip_prefix(&format!("# {key} = [")))
            .unwrap_or_else(|| panic!("no inspector line {key} in\n{scene_i}"));
        line.trim_end_matches(']')
            .split(',')
            .map(|v| v.trim().parse().unwrap())
            .collect()
    };
    let pixel = comment("pixel");
    let clamped = comment("clamped");
    let img = read_png(&shot_i);
    let (px, py) = (pixel[0] as u32, pixel[1] as u32);
    let at = 3 * (py * img.0 + px) as usize;
    for (c, value) in clamped.iter().enumerate() {
        let expect = value * 255.0;
        let got = f32::from(img.2[at + c]);
        assert!(
            (expect - got).abs() <= 4.0,
            "pixel ({px}, {py}) channel {c}: the window drew {got}, the inspector says {expect}"
        );
    }
    assert!(meshlight_scene::Scene::from_toml(&scene_i).is_ok());
    // A click on the background closes the inspector.
    xdo(&x, &["mousemove", "--window", &window, "310", "490"]);
    std::thread::sleep(std::time::Duration::from_millis(300));
    xdo(&x, &["click", "1"]);
    // The pointer and the keyboard reach the window by different X event
    // streams: let the click land before S.
    std::thread::sleep(std::time::Duration::from_millis(500));
    let (_, cleared) = screenshot(&x, dir.path());
    assert!(!cleared.contains("# clamped"), "{cleared}");

    // A left drag of 150 pixels to the right, in the 3-D view (right of the panel).
    xdo(&x, &["mousemove", "--window", &window, "600", "250"]);
    xdo(&x, &["mousedown", "1"]);
    for k in 1..=10 {
        xdo(
            &x,
            &[
                "mousemove",
                "--window",
                &window,
                &(600 + 15 * k).to_string(),
                "250",
            ],
        );
    }
    xdo(&x, &["mouseup", "1"]);
    // F: Phong to flat. A: a spot light.
    xdo(&x, &["key", "f", "a"]);
    let (shot1, scene1) = screenshot(&x, dir.path());

    // Drag the new spot light's gizmo 60 pixels right: its handle sits at the
    // light's position, projected with the saved camera into the 3-D view
    // (the panel is on the left, the view fills the rest of the 800 pixels).
    let s1 = meshlight_scene::Scene::from_toml(&scene1).unwrap();
    let (vw, vh) = (s1.render.width as f32, s1.render.height as f32);
    let cam_of = |s: &meshlight_scene::Scene| {
        let c = &s.camera;
        meshlight_shading::Camera::looking_at(
            glam::Vec3::from_array(c.eye.unwrap()),
            glam::Vec3::from_array(c.target.unwrap()),
            glam::Vec3::from_array(c.up),
            meshlight_shading::Projection::Perspective {
                fov_y_degrees: c.fov_y,
            },
            glam::Vec3::ZERO,
            1.0,
        )
    };
    let spot = glam::Vec3::from_array(s1.lights.as_ref().unwrap().last().unwrap().position);
    let (hx, hy) = meshlight_viewer::project_to_pixel(&cam_of(&s1), spot, vw, vh);
    let x0 = 800.0 - vw;
    let at = |x: f32, y: f32| [(x0 + x).round().to_string(), y.round().to_string()];
    let [px, py] = at(hx, hy);
    xdo(&x, &["mousemove", "--window", &window, &px, &py]);
    xdo(&x, &["mousedown", "1"]);
    for k in 1..=6 {
        let [px, py] = at(hx + 10.0 * k as f32, hy);
        xdo(&x, &["mousemove", "--window", &window, &px, &py]);
    }
    xdo(&x, &["mouseup", "1"]);
    let (_, scene2) = screenshot(&x, dir.path());
    let s2 = meshlight_scene::Scene::from_toml(&scene2).unwrap();
    assert_eq!(
        s2.camera.eye, s1.camera.eye,
        "dragging a light must not orbit"
    );
    let moved = glam::Vec3::from_array(s2.lights.as_ref().unwrap().last().unwrap().position);
    let (mx, my) = meshlight_viewer::project_to_pixel(&cam_of(&s2), moved, vw, vh);
    assert!(
        (mx - (hx + 60.0)).abs() < 2.0 && (my - hy).abs() < 2.0,
        "the light went from ({hx}, {hy}) to ({mx}, {my}), not 60 px right"
    );

    // The panel's crease slider (found where the window says it drew it),
    // dragged from 60 to 0: the normals are recomputed in the background,
    // every corner gets its own vertex, and the buffers are swapped (the
    // title counts the vertices).
    assert!(xdo(&x, &["getwindowname", &window]).contains(" 36013 vertices"));
    let (sx, sy, sw) = control(dir.path(), "Slider", "crease °");
    // egui sees the hover, the press and each move in frames of their own.
    let pause = || std::thread::sleep(std::time::Duration::from_millis(250));
    // Pressed on the rail near its left end (the rect is the rail, then the
    // value and the label), then dragged past that end: the value goes to 0.
    let left = (sx - sw / 2.0) as i32;
    let y = (sy as i32).to_string();
    xdo(
        &x,
        &[
            "mousemove",
            "--window",
            &window,
            &(left + 12).to_string(),
            &y,
        ],
    );
    pause();
    xdo(&x, &["mousedown", "1"]);
    for step in 1..=4 {
        pause();
        let px = (left + 12 - step * (12 + 4)).max(0).to_string();
        xdo(&x, &["mousemove", "--window", &window, &px, &y]);
    }
    pause();
    xdo(&x, &["mouseup", "1"]);
    wait_for("the split vertices", || {
        !xdo(&x, &["getwindowname", &window]).contains(" 36013 vertices")
    });
    let (shot3, scene3) = screenshot(&x, dir.path());
    let s3 = meshlight_scene::Scene::from_toml(&scene3).unwrap();
    assert_eq!(s3.normals.crease, 0.0);
    xdo(&x, &["key", "Escape"]);
    wait_for("the window to close", || {
        child.try_wait().unwrap().is_some()
    });
    let status = child.wait().unwrap();
    let mut err = String::new();
    std::io::Read::read_to_string(child.stderr.as_mut().unwrap(), &mut err).unwrap();
    assert!(status.success(), "{err}");

    // What the window did, as the saved scenes say.
    let s0 = meshlight_scene::Scene::from_toml(&scene0).unwrap();
    assert_eq!(s0.render.shading, meshlight_scene::ShadingKind::Phong);
    assert_eq!(s1.render.shading, meshlight_scene::ShadingKind::Flat);
    let turned = s0.camera.azimuth - s1.camera.azimuth;
    assert!(
        (turned - 60.0).abs() < 6.0,
        "150 px at 0.4 degrees per pixel turned the view by {turned} degrees"
    );
    let lights0 = s0.lights.as_ref().unwrap();
    let lights1 = s1.lights.as_ref().unwrap();
    assert_eq!(lights1.len(), lights0.len() + 1);
    assert_eq!(
        lights1.last().unwrap().kind,
        meshlight_scene::LightType::Spot
    );

    // Not blank, and the mesh where the scene puts it: the headless render
    // of the saved scene is the same image.
    let img1 = read_png(&shot1);
    let distinct: std::collections::BTreeSet<&[u8]> = img1.2.chunks_exact(3).collect();
    assert!(distinct.len() > 50, "{} colours", distinct.len());
    let render = |scene: &meshlight_scene::Scene, name: &str| {
        let sf = dir.path().join(format!("{name}.toml"));
        std::fs::write(&sf, scene.to_toml()).unwrap();
        let out = dir.path().join(format!("{name}.png"));
        let r = meshlight(&[
            "render",
            bunny.to_str().unwrap(),
            "--scene",
            sf.to_str().unwrap(),
            "-o",
            out.to_str().unwrap(),
        ]);
        assert!(r.status.success(), "{}", String::from_utf8_lossy(&r.stderr));
        read_png(&out)
    };
    for (shot, scene) in [(&shot0, &s0), (&shot1, &s1), (&shot3, &s3)] {
        let img = read_png(shot);
        let cpu = render(scene, "cpu");
        assert_same_picture("window vs render of its scene", &img, &cpu, true);
    }
    // The image changes when the light changes: without the spot it differs.
    let mut unlit = s1.clone();
    unlit.lights.as_mut().unwrap().pop();
    let without = render(&unlit, "unlit");
    let lit_pixels = img1
        .2
        .chunks_exact(3)
        .zip(without.2.chunks_exact(3))
        .filter(|(a, b)| a.iter().zip(*b).any(|(x, y)| x.abs_diff(*y) > 8))
        .count();
    assert!(
        lit_pixels > 2000,
        "the spot light changed only {lit_pixels} pixels"
    );
    // And the drag and the mode changed the picture.
    let changed = mean_abs_diff(&read_png(&shot0).2, &img1.2);
    assert!(changed > 5.0, "{changed}");
}

#[test]
fn a_file_that_fails_to_load_is_an_error_in_the_window_and_for_a_script() {
    // The window opens at once and loads in the background; the load error is
    // shown in it, and with --screenshot-after the run ends with that error.
    let x = Xvfb::start();
    let dir = tempfile::tempdir().unwrap();
    let bad = corpus("malformed/plyodine_ply_ascii_entry_bad_float.ply");
    let shot = dir.path().join("never.png");
    let run = view(
        &x,
        &[
            bad.to_str().unwrap(),
            "--screenshot-after",
            "1",
            shot.to_str().unwrap(),
        ],
    );
    assert_eq!(run.status.code(), Some(1));
    let err = String::from_utf8_lossy(&run.stderr);
    assert!(
        err.contains("plyodine_ply_ascii_entry_bad_float.ply") && err.contains("line"),
        "{err}"
    );
    assert!(!shot.exists());
}

#[test]
fn closing_the_window_on_a_failed_load_exits_1_and_on_a_good_one_0() {
    // Interactive, no script: Esc quits. On the load's error the run has
    // failed (exit 1, the error on stderr); on a mesh it has not.
    let x = Xvfb::start();
    let dir = tempfile::tempdir().unwrap();
    let runtime = tempfile::tempdir().unwrap();
    let bad = corpus("malformed/plyodine_ply_ascii_entry_bad_float.ply");
    for (args, code) in [
        (vec![bad.to_str().unwrap()], 1),
        (vec!["--example", "cube"], 0),
    ] {
        let mut child = spawn_view(&x, dir.path(), runtime.path(), &args);
        let window = find_window(&x, &mut child);
        // Let the load finish (or fail) before quitting.
        std::thread::sleep(std::time::Duration::from_millis(1500));
        xdo(&x, &["windowfocus", "--sync", &window]);
        xdo(&x, &["key", "Escape"]);
        wait_for("the window to close", || {
            child.try_wait().unwrap().is_some()
        });
        let status = child.wait().unwrap();
        let mut err = String::new();
        if let Some(e) = child.stderr.as_mut() {
            let _ = std::io::Read::read_to_string(e, &mut err);
        }
        assert_eq!(status.code(), Some(code), "{args:?}: {err}");
        if code == 1 {
            assert!(
                err.contains("plyodine_ply_ascii_entry_bad_float.ply"),
                "{err}"
            );
        }
    }
}

#[test]
fn a_closed_mesh_looks_the_same_with_its_back_faces_skipped() {
    // The example cube is closed and faces outwards, so the window skips its
    // back faces from outside; the image must not change.
    let x = Xvfb::start();
    let dir = tempfile::tempdir().unwrap();
    let shot = dir.path().join("cube.png");
    view_ok(
        &x,
        &[
            "--example",
            "cube",
            "--size",
            "240x180",
            "--no-panel",
            "--screenshot-after",
            "2",
            shot.to_str().unwrap(),
        ],
    );
    let cpu = dir.path().join("cpu.png");
    let r = meshlight(&[
        "render",
        "--example",
        "cube",
        "--size",
        "240x180",
        "-o",
        cpu.to_str().unwrap(),
    ]);
    assert!(r.status.success());
    let (a, b) = (read_png(&shot), read_png(&cpu));
    assert_same_picture("window vs render", &a, &b, true);
}

/// A file of assimp's test models (Debian's assimp-testmodels; .ci/run
/// installs it).
fn assimp(rel: &str) -> std::path::PathBuf {
    let p = std::path::Path::new("/usr/share/assimp/models").join(rel);
    assert!(
        p.is_file(),
        "{} is missing: apt-get install assimp-testmodels",
        p.display()
    );
    p
}

/// `file` in the window (a screenshot after `frames` frames) and through
/// `render` with `extra` flags, at `size`: the two PNGs' paths.
fn window_and_render(
    x: &Xvfb,
    dir: &std::path::Path,
    file: &std::path::Path,
    size: &str,
    frames: &str,
    extra: &[&str],
) -> (std::path::PathBuf, std::path::PathBuf) {
    let shot = dir.join("shot.png");
    let f = file.to_str().unwrap();
    view_ok(
        x,
        &[
            f,
            "--size",
            size,
            "--no-panel",
            "--screenshot-after",
            frames,
            shot.to_str().unwrap(),
        ],
    );
    let out = dir.join("render.png");
    let mut args = vec!["render", f, "--size", size, "-o", out.to_str().unwrap()];
    args.extend(extra);
    let r = meshlight(&args);
    assert!(r.status.success(), "{}", String::from_utf8_lossy(&r.stderr));
    (shot, out)
}

/// An OBJ coloured and textured by its MTL (five map_Kd JPEGs, spelled
/// with a backslash) draws in the window as `render` draws it.
#[test]
fn an_obj_with_its_materials_draws_as_render_draws() {
    let x = Xvfb::start();
    let dir = tempfile::tempdir().unwrap();
    let spider = assimp("OBJ/spider.obj");
    let (shot, cpu) = window_and_render(&x, dir.path(), &spider, "200x150", "3", &[]);
    assert_same_picture(
        "window vs render, OBJ",
        &read_png(&shot),
        &read_png(&cpu),
        false,
    );
}

/// Drops a file on the window as a file manager does (tests/xdnd_drop.py).
fn drop_file(x: &Xvfb, window: &str, path: &std::path::Path) {
    let script = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("tests/xdnd_drop.py");
    let out = Command::new("python3")
        .arg(&script)
        .args([window, "500", "250", path.to_str().unwrap()])
        .env("DISPLAY", &x.display)
        .output()
        .expect("python3");
    assert!(
        out.status.success(),
        "xdnd_drop.py (needs python-xlib; .ci/run installs it): {}",
        String::from_utf8_lossy(&out.stderr)
    );
}

#[test]
fn dropped_files_open_meshes_and_load_scenes() {
    let x = Xvfb::start();
    let dir = tempfile::tempdir().unwrap();
    let runtime = tempfile::tempdir().unwrap();
    let mut child = spawn_view(&x, dir.path(), runtime.path(), &["--example", "cube"]);
    let window = find_window(&x, &mut child);
    wait_for("the cube", || {
        xdo(&x, &["getwindowname", &window]).contains(" 12 triangles")
    });
    // A PLY file: it loads in the background and replaces the cube.
    drop_file(&x, &window, &corpus("stanford/bun_zipper.ply"));
    wait_for("the dropped bunny", || {
        xdo(&x, &["getwindowname", &window]).contains(" 69451 triangles")
    });
    // The other formats (issue 39): an OBJ beside its MTL, an STL, a GLB.
    let octahedron = dir.path().join("octahedron.obj");
    std::fs::write(
        &octahedron,
        "mtllib o.mtl\nv 1 0 0\nv -1 0 0\nv 0 1 0\nv 0 -1 0\nv 0 0 1\nv 0 0 -1\nusemtl red\nf 1 3 5\nf 3 2 5\nf 2 4 5\nf 4 1 5\nf 3 1 6\nf 2 3 6\nf 4 2 6\nf 1 4 6\n",
    )
    .unwrap();
    std::fs::write(dir.path().join("o.mtl"), "newmtl red\nKd 1 0 0\n").unwrap();
    for (file, triangles) in [
        (octahedron, " 8 triangles"),
        (assimp("STL/Wuson.stl"), " 3732 triangles"),
        (
            assimp("glTF2/2CylinderEngine-glTF-Binary/2CylinderEngine.glb"),
            " 110336 triangles",
        ),
    ] {
        drop_file(&x, &window, &file);
        wait_for(&format!("the dropped {}", file.display()), || {
            xdo(&x, &["getwindowname", &window]).contains(triangles)
        });
    }
    // A scene file: its settings apply to the mesh on show.
    let scene = dir.path().join("dropped.toml");
    std::fs::write(
        &scene,
        "[render]\nshading = \"flat\"\n[material]\nshininess = 7.0\n",
    )
    .unwrap();
    drop_file(&x, &window, &scene);
    xdo(&x, &["windowfocus", "--sync", &window]);
    let (_, saved) = screenshot(&x, dir.path());
    let s = meshlight_scene::Scene::from_toml(&saved).unwrap();
    assert_eq!(s.render.shading, meshlight_scene::ShadingKind::Flat);
    assert_eq!(s.material.shininess, 7.0);
    xdo(&x, &["key", "Escape"]);
    wait_for("the window to close", || {
        child.try_wait().unwrap().is_some()
    });
    assert!(child.wait().unwrap().success());
}

#[test]
fn a_file_the_window_cannot_draw_is_a_clear_error_not_a_panic() {
    // No vertices at all: the window says why, and a script ends with exit 1
    // and that reason.
    let x = Xvfb::start();
    let dir = tempfile::tempdir().unwrap();
    let shot = dir.path().join("never.png");
    let path = corpus("trimesh/empty.ply");
    let run = view(
        &x,
        &[
            path.to_str().unwrap(),
            "--screenshot-after",
            "2",
            shot.to_str().unwrap(),
        ],
    );
    let err = String::from_utf8_lossy(&run.stderr);
    assert_eq!(run.status.code(), Some(1), "{err}");
    assert!(err.contains("nothing to draw"), "{err}");
    assert!(!shot.exists());
}

#[test]
fn the_window_draws_shadows_and_the_ground_as_render_does() {
    // The bunny standing on the ground, every light casting shadows: the
    // window's shadow maps (WGSL) against render's (the CPU rasterizer).
    let x = Xvfb::start();
    let dir = tempfile::tempdir().unwrap();
    let bunny = corpus("stanford/bun_zipper.ply");
    let (shot, cpu, plain) = (
        dir.path().join("shot.png"),
        dir.path().join("cpu.png"),
        dir.path().join("plain.png"),
    );
    view_ok(
        &x,
        &[
            bunny.to_str().unwrap(),
            "--size",
            "200x150",
            "--no-panel",
            "--shadows",
            "--ground",
            "--screenshot-after",
            "2",
            shot.to_str().unwrap(),
        ],
    );
    let render = |extra: &[&str], out: &std::path::Path| {
        let mut args = vec![
            "render",
            bunny.to_str().unwrap(),
            "--size",
            "200x150",
            "--ground",
            "-o",
            out.to_str().unwrap(),
        ];
        args.extend_from_slice(extra);
        assert!(meshlight(&args).status.success());
    };
    render(&["--shadows"], &cpu);
    render(&[], &plain);
    let (a, b, c) = (read_png(&shot), read_png(&cpu), read_png(&plain));
    assert_same_picture("window vs render, shadows and ground", &a, &b, false);
    // The shadows are there: many channels are darker than in the
    // unshadowed render.
    let darker =
        a.2.iter()
            .zip(&c.2)
            .filter(|(x, y)| u16::from(**x) + 8 < u16::from(**y))
            .count();
    assert!(darker > 300, "{darker} channels darker with shadows");
}

#[test]
fn the_window_draws_point_clouds_as_render_does() {
    // A coloured cloud drawn unlit, and the bunny's vertices lit as points
    // (the same splats on the GPU as on the CPU).
    let x = Xvfb::start();
    let dir = tempfile::tempdir().unwrap();
    let scene = dir.path().join("points.toml");
    std::fs::write(&scene, "[render]\nprimitive = \"points\"\n").unwrap();
    for (file, with_scene) in [
        ("loaders_gl/ripple_bin.ply", false),
        ("stanford/bun_zipper.ply", true),
    ] {
        let path = corpus(file);
        let (shot, cpu) = (dir.path().join("shot.png"), dir.path().join("cpu.png"));
        let mut args = vec![
            path.to_str().unwrap(),
            "--size",
            "200x150",
            "--no-panel",
            "--screenshot-after",
            "2",
            shot.to_str().unwrap(),
        ];
        let mut render_args = vec![
            "render",
            path.to_str().unwrap(),
            "--size",
            "200x150",
            "-o",
            cpu.to_str().unwrap(),
        ];
        if with_scene {
            args.extend(["--scene", scene.to_str().unwrap()]);
            render_args.extend(["--scene", scene.to_str().unwrap()]);
        }
        let run = view(&x, &args);
        assert!(
            run.status.success(),
            "{file}: {}",
            String::from_utf8_lossy(&run.stderr)
        );
        assert!(meshlight(&render_args).status.success());
        let (a, b) = (read_png(&shot), read_png(&cpu));
        let distinct: std::collections::BTreeSet<&[u8]> = a.2.chunks_exact(3).collect();
        assert!(distinct.len() > 20, "{file}: {} colours", distinct.len());
        assert_same_picture(file, &a, &b, true);
    }
}

/// A closed cube with faces of 0, 1 and 2 corners (issue 33: the window's
/// load thread died on it and the script waited for ever): the window
/// draws it as it draws the cube without them.
#[test]
fn faces_of_fewer_than_three_corners_open_as_the_mesh_without_them() {
    let x = Xvfb::start();
    let dir = tempfile::tempdir().unwrap();
    let cube = std::fs::read_to_string(concat!(
        env!("CARGO_MANIFEST_DIR"),
        "/../../testdata/ply/lecture_cube.ply"
    ))
    .unwrap();
    let odd = dir.path().join("odd.ply");
    std::fs::write(
        &odd,
        cube.replace("element face 6", "element face 9") + "0\n1 3\n2 6 6\n",
    )
    .unwrap();
    let (a, b) = (dir.path().join("odd.png"), dir.path().join("cube.png"));
    let size = ["--size", "160x120", "--no-panel", "--screenshot-after", "2"];
    view_ok(
        &x,
        &[&[odd.to_str().unwrap()][..], &size, &[a.to_str().unwrap()]].concat(),
    );
    view_ok(
        &x,
        &[&["--example", "cube"][..], &size, &[b.to_str().unwrap()]].concat(),
    );
    assert_eq!(read_png(&a), read_png(&b));
}

/// A 3D Gaussian Splatting capture in the window: drawn as splats (the
/// screenshot is `render --gpu`'s image of the same view, mean 2/255 or
/// less), y down as `render` has it.
#[test]
fn a_splat_scene_opens_as_splats() {
    let x = Xvfb::start();
    let dir = tempfile::tempdir().unwrap();
    let file = corpus("loaders_gl/gaussian_train-1000.ply");
    let (shot, gpu) = window_and_render(&x, dir.path(), &file, "160x120", "4", &["--gpu"]);
    let (a, b) = (read_png(&shot), read_png(&gpu));
    assert_eq!((a.0, a.1), (160, 120));
    let mean = mean_abs_diff(&a.2, &b.2);
    assert!(mean <= 2.0, "mean {mean:.3}/255");
    // Not the background alone.
    let bg = &a.2[..3];
    assert!(a.2.chunks_exact(3).filter(|p| p != &bg).count() > 500);
}
