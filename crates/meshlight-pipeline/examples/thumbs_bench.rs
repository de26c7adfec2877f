//! What one thumbnail costs, stage by stage, and the batch rate: the same
//! work as `meshlight.render_files(..., size=(256, 256))`.
//!
//! `cargo run --release -p meshlight-pipeline --example thumbs_bench -- FILE [COPIES] [ROUNDS]`
//!
//! Each round renders FILE `COPIES` times (default 200) on all cores, one
//! file per task as the batch does, and prints the files per second; then
//! the median milliseconds of every stage of one thumbnail in the last
//! round (`RAYON_NUM_THREADS=1` for one core's).

use std::path::PathBuf;
use std::time::Instant;

use meshlight_pipeline::Timings;
use meshlight_ply::ReadOptions;
use meshlight_scene::Scene;
use rayon::prelude::*;

/// The Python module's allocator, so the timings are the batch's.
#[global_allocator]
static ALLOC: meshlight_alloc::HugePages = meshlight_alloc::HugePages;

fn scene() -> Scene {
    let mut s = Scene::default();
    s.render.width = 256;
    s.render.height = 256;
    s
}

/// One thumbnail, as the batch makes it; its stages into `t`.
fn one(bytes: &[u8], scene: &Scene, out: &std::path::Path, t: &mut Timings) {
    let s = Instant::now();
    let (poly, _, _) = meshlight_pipeline::read_poly(bytes, &ReadOptions::new()).expect("read");
    t.add("parse_ms", s);
    let prepared = meshlight_pipeline::prepare(poly, scene, t).expect("prepare");
    let s = Instant::now();
    let (image, _) =
        meshlight_pipeline::render_frame(&prepared, scene, scene.camera.azimuth).expect("render");
    t.add("render_ms", s);
    let s = Instant::now();
    meshlight_pipeline::write_png(&image, out).expect("png");
    t.add("png_ms", s);
}

fn main() {
    // As the Python module does (THUMBS_BENCH_RECYCLE=0 leaves it off).
    if std::env::var_os("THUMBS_BENCH_RECYCLE").is_none_or(|v| v != "0") {
        meshlight_alloc::recycle_big_blocks();
    }
    let args: Vec<String> = std::env::args().skip(1).collect();
    let file = PathBuf::from(
        args.first()
            .expect("usage: thumbs_bench FILE [COPIES] [ROUNDS]"),
    );
    let copies: usize = args.get(1).map_or(200, |a| a.parse().expect("COPIES"));
    let rounds: usize = args.get(2).map_or(3, |a| a.parse().expect("ROUNDS"));
    let bytes = std::fs::read(&file).expect("reading FILE");
    let scene = scene();
    let dir = std::env::temp_dir().join(format!("thumbs-bench-{}", std::process::id()));
    std::fs::create_dir_all(&dir).expect("temporary folder");
    let mut last: Vec<Timings> = Vec::new();
    for r in 0..rounds {
        let s = Instant::now();
        last = (0..copies)
            .into_par_iter()
            .map(|k| {
                // Each task reads its own copy, as the batch reads its files.
                let own = bytes.clone();
                let mut t = Timings::new();
                one(&own, &scene, &dir.join(format!("{k}.png")), &mut t);
                t.finish();
                t
            })
            .collect();
        let secs = s.elapsed().as_secs_f64();
        println!(
            "round {r}: {copies} thumbnails on {} threads: {:.1} files/s",
            rayon::current_num_threads(),
            copies as f64 / secs
        );
    }
    println!("the last round's stages, median ms of one thumbnail:");
    for (i, (name, _)) in last[0].stages().iter().enumerate() {
        let mut v: Vec<f64> = last
            .iter()
            .filter_map(|t| t.stages().get(i).map(|s| s.1))
            .collect();
        v.sort_by(f64::total_cmp);
        println!("  {name:24} {:8.2}", v[v.len() / 2]);
    }
    let _ = std::fs::remove_dir_all(&dir);
}
