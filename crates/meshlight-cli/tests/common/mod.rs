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

/// Compares two 8-bit RGB images of the same scene drawn by two renderers
/// (the window or the GPU against the CPU rasterizer), as the GPU crate's
/// `cpu_vs_gpu` does: (mean absolute difference over the pixels that either
/// image covers, in 1/255 units; the largest channel difference away from
/// edges). The background is the colour of `b`'s top-left pixel. A pixel is
/// an edge when a pixel of its 3x3 neighbourhood is background in either
/// image, or, with `sharp_faces` (flat faces, creases), differs from it by
/// more than 16/255 in either image: there the two renderers may take the
/// pixel from different triangles.
pub fn compare_covered(
    a: &(u32, u32, Vec<u8>),
    b: &(u32, u32, Vec<u8>),
    sharp_faces: bool,
) -> (f64, u8) {
    assert_eq!((a.0, a.1), (b.0, b.1), "image sizes");
    let (w, h) = (i64::from(a.0), i64::from(a.1));
    let px = |img: &(u32, u32, Vec<u8>), x: i64, y: i64| -> [u8; 3] {
        let i = 3 * (y * w + x) as usize;
        [img.2[i], img.2[i + 1], img.2[i + 2]]
    };
    let background = px(b, 0, 0);
    let far = |p: [u8; 3], q: [u8; 3]| (0..3).map(|k| p[k].abs_diff(q[k])).max().unwrap_or(0);
    let (mut total, mut covered, mut worst) = (0u64, 0u64, 0u8);
    for y in 0..h {
        for x in 0..w {
            let (p, q) = (px(a, x, y), px(b, x, y));
            if p == background && q == background {
                continue;
            }
            covered += 3;
            total += (0..3).map(|k| u64::from(p[k].abs_diff(q[k]))).sum::<u64>();
            let edge = (-1..=1).any(|dy| {
                (-1..=1).any(|dx| {
                    let (nx, ny) = (x + dx, y + dy);
                    if nx < 0 || ny < 0 || nx >= w || ny >= h {
                        return true;
                    }
                    let (np, nq) = (px(a, nx, ny), px(b, nx, ny));
                    np == background
                        || nq == background
                        || (sharp_faces && (far(np, p) > 16 || far(nq, q) > 16))
                })
            });
            if !edge {
                worst = worst.max(far(p, q));
            }
        }
    }
    assert!(covered > 0, "neither image covers any pixel");
    (total as f64 / covered as f64, worst)
}

/// Asserts that `a` shows what the reference `b` shows: a mean difference
/// over covered pixels of at most 1/255 and at most 8/255 anywhere away
/// from edges (see [`compare_covered`]).
pub fn assert_same_picture(
    what: &str,
    a: &(u32, u32, Vec<u8>),
    b: &(u32, u32, Vec<u8>),
    sharp_faces: bool,
) {
    let (mean, worst) = compare_covered(a, b, sharp_faces);
    assert!(
        mean <= 1.0 && worst <= 8,
        "{what}: mean difference {mean:.3}/255 over covered pixels, {worst}/255 at most away from edges"
    );
}
