//! Where `render` and `convert` put their bytes (`-o -`, devices, FIFOs,
//! symbolic links) and the exit-code rule: 0 ok, 1 bad input or failed
//! work, 2 usage, flag values out of range included.

mod common;

use std::os::unix::fs::{FileTypeExt, symlink};
use std::process::{Command, Stdio};

use common::meshlight;

fn bin() -> Command {
    Command::new(env!("CARGO_BIN_EXE_meshlight"))
}

/// Asserts the command succeeded, showing its stderr when not.
fn assert_ok(out: &std::process::Output) {
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
}

/// What a path is, without following a link.
fn kind(path: impl AsRef<std::path::Path>) -> std::fs::FileType {
    std::fs::symlink_metadata(path).unwrap().file_type()
}

/// Starts reading a FIFO on a thread, which reports over a channel: if the
/// FIFO were replaced, its open would wait forever, and the caller fails on
/// its timeout instead.
fn read_fifo(fifo: &std::path::Path) -> std::sync::mpsc::Receiver<Vec<u8>> {
    let (tx, rx) = std::sync::mpsc::channel();
    let fifo = fifo.to_path_buf();
    std::thread::spawn(move || tx.send(std::fs::read(fifo).unwrap()));
    rx
}

const CUBE: [&str; 5] = ["render", "--example", "cube", "--size", "40x30"];

/// The bytes `render` writes to a plain file, for comparison.
fn cube_png(dir: &std::path::Path) -> Vec<u8> {
    let path = dir.join("plain.png");
    let out = meshlight(&[&CUBE[..], &["-o", path.to_str().unwrap()]].concat());
    assert_ok(&out);
    std::fs::read(path).unwrap()
}

#[test]
fn dash_writes_the_png_to_stdout_and_nothing_named_dash() {
    let dir = tempfile::tempdir().unwrap();
    let want = cube_png(dir.path());
    let out = bin()
        .args(CUBE)
        .args(["-o", "-"])
        .current_dir(dir.path())
        .output()
        .unwrap();
    assert_ok(&out);
    assert_eq!(out.stdout, want);
    assert!(!dir.path().join("-").exists());
}

#[test]
fn dev_stdout_is_written_through_not_replaced() {
    let dir = tempfile::tempdir().unwrap();
    let want = cube_png(dir.path());
    // /dev/stdout is a link to the process's stdout: here a pipe.
    let out = bin()
        .args(CUBE)
        .args(["-o", "/dev/stdout"])
        .output()
        .unwrap();
    assert_ok(&out);
    assert_eq!(out.stdout, want);
    assert!(kind("/dev/stdout").is_symlink());
}

#[test]
fn a_fifo_gets_the_bytes_and_stays_a_fifo() {
    let dir = tempfile::tempdir().unwrap();
    let want = cube_png(dir.path());
    let fifo = dir.path().join("pipe.png");
    assert!(
        Command::new("mkfifo")
            .arg(&fifo)
            .status()
            .unwrap()
            .success()
    );
    let rx = read_fifo(&fifo);
    let out = meshlight(&[&CUBE[..], &["-o", fifo.to_str().unwrap()]].concat());
    assert_ok(&out);
    assert_eq!(
        rx.recv_timeout(std::time::Duration::from_secs(20))
            .expect("the FIFO got the bytes"),
        want
    );
    assert!(kind(&fifo).is_fifo());
}

#[test]
fn a_symlink_keeps_pointing_at_its_file_which_gets_the_image() {
    let dir = tempfile::tempdir().unwrap();
    let want = cube_png(dir.path());
    std::fs::create_dir(dir.path().join("images")).unwrap();
    let target = dir.path().join("images/cube.png");
    std::fs::write(&target, b"old bytes").unwrap();
    let link = dir.path().join("latest.png");
    symlink("images/cube.png", &link).unwrap();
    let out = meshlight(&[&CUBE[..], &["-o", link.to_str().unwrap()]].concat());
    assert_ok(&out);
    assert!(kind(&link).is_symlink());
    assert_eq!(std::fs::read(&target).unwrap(), want);
    // No temporary left beside either.
    assert_eq!(
        std::fs::read_dir(dir.path().join("images"))
            .unwrap()
            .count(),
        1
    );
}

#[test]
fn convert_dash_writes_the_file_to_stdout_and_leaves_the_input() {
    let dir = tempfile::tempdir().unwrap();
    let input = dir.path().join("in.ply");
    let bytes = "ply\nformat ascii 1.0\nelement vertex 3\nproperty float x\nproperty float y\nproperty float z\nend_header\n0 0 0\n1 0 0\n0 1 0\n";
    std::fs::write(&input, bytes).unwrap();
    let file = dir.path().join("out.ply");
    let out = meshlight(&[
        "convert",
        input.to_str().unwrap(),
        file.to_str().unwrap(),
        "--format",
        "binary-little-endian",
    ]);
    assert_ok(&out);
    let out_dash = bin()
        .args([
            "convert",
            input.to_str().unwrap(),
            "-",
            "--format",
            "binary-little-endian",
        ])
        .current_dir(dir.path())
        .stderr(Stdio::piped())
        .output()
        .unwrap();
    assert_ok(&out_dash);
    assert_eq!(out_dash.stdout, std::fs::read(&file).unwrap());
    assert!(!dir.path().join("-").exists());
    assert_eq!(std::fs::read_to_string(&input).unwrap(), bytes);
}

#[test]
fn a_turntable_to_stdout_is_a_usage_error() {
    let out = meshlight(&[&CUBE[..], &["-o", "-", "--turntable", "3"]].concat());
    assert_eq!(out.status.code(), Some(2));
    assert!(out.stdout.is_empty());
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(err.contains("--turntable"), "{err}");
}

#[test]
fn flag_values_out_of_range_are_usage_errors() {
    let dir = tempfile::tempdir().unwrap();
    let png = dir.path().join("x.png");
    let png = png.to_str().unwrap();
    for (flag, value) in [
        ("--samples", "0"),
        ("--samples", "17"),
        ("--gamma", "0"),
        ("--gamma", "inf"),
        ("--crease", "200"),
        ("--crease", "-1"),
        ("--turntable", "0"),
        ("--azimuth", "nan"),
        ("--elevation", "inf"),
        ("--point-size", "0"),
        ("--size", "0x8"),
        ("--background", "0,1.5,0"),
    ] {
        let arg = format!("{flag}={value}");
        let out = meshlight(&[&CUBE[..3], &["-o", png, &arg]].concat());
        let err = String::from_utf8_lossy(&out.stderr);
        assert_eq!(out.status.code(), Some(2), "{flag} {value}: {err}");
        assert!(err.contains(flag), "{flag} {value}: {err}");
        assert!(!std::path::Path::new(png).exists());
    }
    // A range that only the scene's own check sees (the image's width
    // times its samples) is a usage error too.
    let out = meshlight(&[
        "render",
        "--example",
        "cube",
        "-o",
        png,
        "--samples",
        "16",
        "--size",
        "2048x64",
    ]);
    let err = String::from_utf8_lossy(&out.stderr);
    assert_eq!(out.status.code(), Some(2), "{err}");
    assert!(err.contains("render.samples"), "{err}");
    let out = meshlight(&["convert", "in.ply", "out.ply", "--crease", "181"]);
    assert_eq!(out.status.code(), Some(2));
    // Bad input stays exit 1.
    let missing = dir.path().join("missing.ply");
    let out = meshlight(&["render", missing.to_str().unwrap(), "-o", png]);
    assert_eq!(out.status.code(), Some(1));
}

#[test]
fn a_scene_azimuth_that_is_not_finite_is_blamed_on_the_azimuth() {
    let dir = tempfile::tempdir().unwrap();
    let scene = dir.path().join("s.toml");
    std::fs::write(&scene, "[camera]\nazimuth = nan\n").unwrap();
    let png = dir.path().join("x.png");
    let out = meshlight(
        &[
            &CUBE[..3],
            &[
                "-o",
                png.to_str().unwrap(),
                "--scene",
                scene.to_str().unwrap(),
            ],
        ]
        .concat(),
    );
    let err = String::from_utf8_lossy(&out.stderr);
    assert_eq!(out.status.code(), Some(1), "{err}");
    assert!(err.contains("camera.azimuth"), "{err}");
}

#[test]
fn the_extension_picks_the_image_format() {
    let dir = tempfile::tempdir().unwrap();
    let png = cube_png(dir.path());
    for name in ["cube.jpg", "CUBE.JPEG"] {
        let path = dir.path().join(name);
        let out = meshlight(&[&CUBE[..], &["-o", path.to_str().unwrap()]].concat());
        assert_ok(&out);
        let bytes = std::fs::read(&path).unwrap();
        assert_eq!(&bytes[..3], [0xff, 0xd8, 0xff], "{name} is a JPEG");
        assert_ne!(bytes, png);
    }
    // An unknown extension is a usage error that names the known ones.
    let path = dir.path().join("cube.bmp");
    let out = meshlight(&[&CUBE[..], &["-o", path.to_str().unwrap()]].concat());
    assert_eq!(out.status.code(), Some(2));
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(err.contains(".png") && err.contains(".jpg"), "{err}");
    assert!(!path.exists());
}

/// A reader that closes the pipe early (`| head`, quitting `less`) ends
/// the command quietly: exit 0 or death by SIGPIPE (141 in the shell), and
/// nothing on stderr.
#[test]
fn a_closed_pipe_on_stdout_ends_the_command_quietly() {
    use std::io::Read;
    let bunny = common::corpus("stanford/bun_zipper.ply");
    let bunny = bunny.to_str().unwrap();
    for (args, read) in [
        (vec!["convert", bunny, "-", "--format", "ascii"], 100),
        (
            vec![
                "render",
                "--example",
                "cube",
                "-o",
                "-",
                "--size",
                "512x512",
            ],
            8,
        ),
        (vec!["info", bunny], 0),
        (vec!["render", "--print-scene"], 0),
    ] {
        let mut child = Command::new(env!("CARGO_BIN_EXE_meshlight"))
            .args(&args)
            .stdout(Stdio::piped())
            .stderr(Stdio::piped())
            .spawn()
            .unwrap();
        let mut stdout = child.stdout.take().unwrap();
        let mut head = vec![0u8; read];
        stdout.read_exact(&mut head).unwrap();
        drop(stdout);
        let out = child.wait_with_output().unwrap();
        let err = String::from_utf8_lossy(&out.stderr);
        #[cfg(unix)]
        let piped = std::os::unix::process::ExitStatusExt::signal(&out.status) == Some(13);
        #[cfg(not(unix))]
        let piped = false;
        assert!(
            out.status.success() || piped,
            "{args:?}: {:?} {err}",
            out.status
        );
        assert!(err.is_empty(), "{args:?}: {err}");
    }
}

/// An image too big for the memory the process may use is an error that
/// says so (exit 1), checked before anything is allocated, never an abort.
#[cfg(target_os = "linux")]
#[test]
fn an_image_too_big_for_memory_is_an_error_not_an_abort() {
    let dir = tempfile::tempdir().unwrap();
    let png = dir.path().join("big.png");
    // A 3 GB address-space limit, as `ulimit -v` sets it, on the child only.
    let out = Command::new("bash")
        .arg("-c")
        .arg(format!(
            "ulimit -v 3000000 && exec {} render --example cube -o {} --size 16384x16384",
            env!("CARGO_BIN_EXE_meshlight"),
            png.display()
        ))
        .output()
        .unwrap();
    let err = String::from_utf8_lossy(&out.stderr);
    assert_eq!(out.status.code(), Some(1), "{err}");
    assert!(
        err.contains("not enough memory for a 16384x16384 image"),
        "{err}"
    );
    assert!(!png.exists());
}
