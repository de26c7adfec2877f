//! In-process timings of normal estimation on a PLY point cloud (median of
//! N runs), and, when the file carries normals, how many estimates are
//! within 10 degrees of them, sign included:
//! `cargo run --release -p meshlight-mesh --example estimate_bench -- FILE [RUNS] [K]`.

use std::time::Instant;

use meshlight_mesh::{EstimateOptions, PolyMesh, estimate_normals};

/// The binary's allocator, so the timings are the ones `meshlight` gets.
#[global_allocator]
static ALLOC: meshlight_alloc::HugePages = meshlight_alloc::HugePages;

fn median(mut v: Vec<f64>) -> f64 {
    v.sort_by(f64::total_cmp);
    v[v.len() / 2]
}

fn main() {
    // As the binary does, so the timings are the ones `meshlight` gets.
    meshlight_alloc::keep_freed_memory();
    let mut args = std::env::args().skip(1);
    let path = args.next().expect("usage: estimate_bench FILE [RUNS] [K]");
    let runs: usize = args.next().and_then(|r| r.parse().ok()).unwrap_or(5);
    let k: usize = args.next().and_then(|r| r.parse().ok()).unwrap_or(16);
    let bytes = std::fs::read(&path).expect("read");
    let (_, ply, _) =
        meshlight_ply::read_mesh(&bytes, &meshlight_ply::ReadOptions::new()).expect("parse");
    let mesh = PolyMesh::from_ply(ply).expect("mesh");
    let opts = EstimateOptions {
        neighbours: k,
        ..EstimateOptions::default()
    };
    let mut stages = [vec![], vec![], vec![], vec![]];
    let mut last = None;
    for _ in 0..runs {
        let t = Instant::now();
        let e = estimate_normals(mesh.positions(), &opts);
        let total = t.elapsed().as_secs_f64() * 1000.0;
        for (v, x) in stages
            .iter_mut()
            .zip([e.knn_ms, e.pca_ms, e.orient_ms, total])
        {
            v.push(x);
        }
        last = Some(e);
    }
    let [knn, pca, orient, total] = stages.map(median);
    print!("knn={knn:.0} pca={pca:.0} orient={orient:.0} total={total:.0} ms (median of {runs})");
    if let (Some(e), Some(exact)) = (last, mesh.attributes.normals.as_deref()) {
        let cos = 10f32.to_radians().cos();
        let good = e
            .normals
            .iter()
            .zip(exact)
            .filter(|(a, b)| a.dot(**b) >= cos)
            .count();
        print!(
            " within 10 deg: {:.2}%",
            100.0 * good as f64 / exact.len() as f64
        );
    }
    println!();
}
