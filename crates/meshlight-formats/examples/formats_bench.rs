//! Times `meshlight_formats::read_mesh` on each file given: the median and
//! the minimum of `--runs N` reads (default 5), hot cache, as one JSON line
//! per file for bench/bench_formats.py.
//!
//!     cargo run --release -p meshlight-formats --example formats_bench -- FILE...

use std::time::Instant;

fn main() {
    let mut args: Vec<String> = std::env::args().skip(1).collect();
    let mut runs = 5usize;
    if let Some(k) = args.iter().position(|a| a == "--runs") {
        runs = args[k + 1].parse().expect("--runs N");
        args.drain(k..k + 2);
    }
    for path in &args {
        let p = std::path::Path::new(path);
        let side = meshlight_formats::beside(p);
        let mut ms = Vec::new();
        let mut triangles = 0;
        for _ in 0..runs {
            let t = Instant::now();
            let bytes = meshlight_ply::FileBytes::open(p).expect("open");
            let l = meshlight_formats::read_mesh(
                &bytes,
                Some(path),
                &side,
                &meshlight_ply::ReadOptions::new(),
            )
            .expect("read");
            ms.push(t.elapsed().as_secs_f64() * 1000.0);
            triangles = l.mesh.triangle_count();
            drop(l);
        }
        ms.sort_by(f64::total_cmp);
        println!(
            "{{\"file\": \"{path}\", \"median_ms\": {:.1}, \"min_ms\": {:.1}, \"triangles\": {triangles}}}",
            ms[ms.len() / 2],
            ms[0]
        );
    }
}
