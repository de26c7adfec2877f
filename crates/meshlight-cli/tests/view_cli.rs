//! `meshlight view` in a real window, under Xvfb (started with `-displayfd`,
//! never on a fixed display number). .ci/run installs xvfb; without it this
//! test fails rather than skips.

mod common;

use std::io::{BufRead, BufReader};
use std::process::{Child, Command, Stdio};

use common::{corpus, mean_abs_diff, meshlight, read_png};

/// An X server for one test, killed when dropped.
struct Xvfb {
    child: Child,
    display: String,
}

impl Xvfb {
    fn start() -> Xvfb {
        let mut child = Command::new("Xvfb")
            .args([
                "-displayfd",
                "1",
                "-screen",
                "0",
                "1280x800x24",
                "-nolisten",
                "tcp",
            ])
            .stdout(Stdio::piped())
            .stderr(Stdio::null())
            .spawn()
            .expect("Xvfb (apt-get install xvfb; .ci/run installs it)");
        let mut line = String::new();
        BufReader::new(child.stdout.take().unwrap())
            .read_line(&mut line)
            .expect("Xvfb prints its display number");
        let n = line.trim();
        assert!(!n.is_empty(), "Xvfb did not start");
        Xvfb {
            child,
            display: format!(":{n}"),
        }
    }
}

impl Drop for Xvfb {
    fn drop(&mut self) {
        let _ = self.child.kill();
        let _ = self.child.wait();
    }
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
fn the_window_draws_the_mesh_and_saves_what_render_draws() {
    let x = Xvfb::start();
    let dir = tempfile::tempdir().unwrap();
    let bunny = corpus("stanford/bun_zipper.ply");
    let shot = dir.path().join("shot.png");
    let run = view(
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
    assert!(
        run.status.success(),
        "{}",
        String::from_utf8_lossy(&run.stderr)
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
    let mean = mean_abs_diff(&img.2, &read_png(&cpu).2);
    assert!(mean <= 1.0, "window vs render: mean difference {mean}/255");

    // A spotlight changes what the window shows.
    let scene = dir.path().join("spot.toml");
    std::fs::write(
        &scene,
        "[[light]]\ntype = \"spot\"\nposition = [0.0, 3.0, 2.0]\ndirection = [0.0, -1.0, -0.7]\ncutoff = 15.0\nexponent = 4.0\nintensity = [1.0, 0.3, 0.2]\nambient = 0.1\n",
    )
    .unwrap();
    let lit = dir.path().join("lit.png");
    let run = view(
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
    assert!(
        run.status.success(),
        "{}",
        String::from_utf8_lossy(&run.stderr)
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
