//! Helpers shared by the CLI tests.

#![allow(dead_code)]

use std::path::PathBuf;
use std::process::{Command, Output};

/// Runs the `meshlight` binary.
pub fn meshlight(args: &[&str]) -> Output {
    Command::new(env!("CARGO_BIN_EXE_meshlight"))
        .args(args)
        .output()
        .expect("run meshlight")
}

/// A file of the corpus (`$MESHLIGHT_CORPUS`, else `../shared/corpus`), which must exist.
pub fn corpus(file: &str) -> PathBuf {
    let dir = std::env::var_os("MESHLIGHT_CORPUS")
        .map(PathBuf::from)
        .unwrap_or_else(|| {
            PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("../../../shared/corpus")
        });
    let path = dir.join(file);
    assert!(
        path.is_file(),
        "corpus file missing: {} (see .ci/run)",
        path.display()
    );
    path
}

/// Decodes an 8-bit PNG: (width, height, pixel bytes).
pub fn read_png(path: &std::path::Path) -> (u32, u32, Vec<u8>) {
    let file = std::fs::File::open(path).unwrap_or_else(|e| panic!("{}: {e}", path.display()));
    let mut dec = png::Decoder::new(std::io::BufReader::new(file))
        .read_info()
        .expect("png header");
    let mut buf = vec![0; dec.output_buffer_size().expect("size")];
    let info = dec.next_frame(&mut buf).expect("png data");
    assert_eq!(info.color_type, png::ColorType::Rgb, "{}", path.display());
    buf.truncate(info.buffer_size());
    (info.width, info.height, buf)
}

/// The mean absolute difference of two byte buffers, in 1/255 units.
pub fn mean_abs_diff(a: &[u8], b: &[u8]) -> f64 {
    assert_eq!(a.len(), b.len());
    let total: u64 = a
        .iter()
        .zip(b)
        .map(|(x, y)| u64::from(x.abs_diff(*y)))
        .sum();
    total as f64 / a.len().max(1) as f64
}
