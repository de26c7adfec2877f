//! In-process timings of the shadow maps alone on a PLY file:
//! `cargo run --release -p meshlight-raster --example shadow_bench -- FILE [RUNS] [SIZE]`.
//! The mesh is fitted to the unit sphere; a directional light from the
//! upper left and a point light at (1.5, 2, 2.5) each get their map (2048
//! texels a side unless SIZE), the back faces skipped as for a closed mesh
//! (`SHADOW_BENCH_OPEN=1` keeps them; `SHADOW_BENCH_ONLY=directional` or
//! `point` times that light alone). Prints the minimum and median over
//! the runs, in milliseconds.

use glam::Vec3;
use meshlight_mesh::{PolyMesh, Sphere, tessellate};
use meshlight_raster::{ShadowMap, Shadows};
use meshlight_shading::Light;

/// The binary's allocator, so the timings are the ones `meshlight` gets.
#[global_allocator]
static ALLOC: meshlight_alloc::HugePages = meshlight_alloc::HugePages;

fn main() {
    // As the binary does, so the timings are the ones `meshlight` gets.
    meshlight_alloc::keep_freed_memory();
    let mut args = std::env::args().skip(1);
    let path = args.next().expect("usage: shadow_bench FILE [RUNS] [SIZE]");
    let runs: usize = args.next().and_then(|r| r.parse().ok()).unwrap_or(7);
    let size: u32 = args.next().and_then(|r| r.parse().ok()).unwrap_or(2048);
    let bytes = std::fs::read(&path).expect("read");
    let (_, ply, _) =
        meshlight_ply::read_mesh(&bytes, &meshlight_ply::ReadOptions::new()).expect("parse");
    let (tri, _) = tessellate(PolyMesh::from_ply(ply).expect("mesh"));
    let model = Sphere::around(&tri.positions)
        .expect("points")
        .unit_transform();
    let shadows = Shadows {
        casting: vec![true],
        map_size: size,
        softness: 1,
        bias: None,
        bounds: (Vec3::ZERO, 1.0),
        casters: tri.triangle_count(),
        closed: std::env::var_os("SHADOW_BENCH_OPEN").is_none(),
    };
    let lights = [
        (
            "directional",
            Light::directional(Vec3::new(0.45, -0.55, -0.7)),
        ),
        ("point", Light::point(Vec3::new(1.5, 2.0, 2.5))),
    ];
    let only = std::env::var("SHADOW_BENCH_ONLY").ok();
    for (name, light) in lights {
        if only.as_deref().is_some_and(|o| o != name) {
            continue;
        }
        let mut times: Vec<f64> = (0..runs)
            .map(|_| {
                let t = std::time::Instant::now();
                let map = ShadowMap::build(&tri.positions, &tri.indices, model, &light, &shadows);
                let ms = t.elapsed().as_secs_f64() * 1000.0;
                assert!(map.is_some());
                ms
            })
            .collect();
        times.sort_by(f64::total_cmp);
        println!(
            "{name}: min {:.1} ms, median {:.1} ms ({} triangles, {size}^2)",
            times[0],
            times[times.len() / 2],
            tri.triangle_count()
        );
    }
}
