//! In-process timings of the mesh stages on a PLY file (median of N runs):
//! `cargo run --release -p meshlight-mesh --example mesh_bench -- FILE [RUNS]`.
//! bench/bench_mesh.py runs it and prints it beside trimesh and Open3D.
//! Environment: `MESH_BENCH_ONLY=STAGE` times one stage, `MESH_BENCH_MIN=1`
//! prints the minimum instead of the median, `MESH_BENCH_ANGLE=DEGREES` moves
//! the `crease` and `slider` stages from 30 degrees. `setup` is
//! [`CreaseSetup::new`], `slider` a new angle on a setup made before, and
//! `slider_mesh` that with the split mesh copied out (a viewer's recompute).

use std::time::Instant;

use meshlight_mesh::{
    CreaseSetup, NormalWeighting, PolyMesh, crease_normals, tessellate, vertex_normals,
};

/// The binary's allocator, so the timings are the ones `meshlight` gets.
#[global_allocator]
static ALLOC: meshlight_alloc::HugePages = meshlight_alloc::HugePages;

fn median(mut v: Vec<f64>) -> f64 {
    v.sort_by(f64::total_cmp);
    if std::env::var_os("MESH_BENCH_MIN").is_some() {
        return v[0];
    }
    v[v.len() / 2]
}

fn main() {
    // As the binary does, so the timings are the ones `meshlight` gets.
    meshlight_alloc::keep_freed_memory();
    let mut args = std::env::args().skip(1);
    let path = args.next().expect("usage: mesh_bench FILE [RUNS]");
    let runs: usize = args.next().and_then(|r| r.parse().ok()).unwrap_or(5);
    let bytes = std::fs::read(&path).expect("read");
    let (_, ply, _) =
        meshlight_ply::read_mesh(&bytes, &meshlight_ply::ReadOptions::new()).expect("parse");
    let mesh = PolyMesh::from_ply(ply).expect("mesh");
    // MESH_BENCH_ONLY=crease (say) times one stage, for profiling.
    let only = std::env::var("MESH_BENCH_ONLY").ok();
    let time = |name: &str, f: &mut dyn FnMut()| {
        if only.as_deref().is_some_and(|o| o != name) {
            return f64::NAN;
        }
        median(
            (0..runs)
                .map(|_| {
                    let t = Instant::now();
                    f();
                    t.elapsed().as_secs_f64() * 1000.0
                })
                .collect(),
        )
    };
    let faces = mesh.faces();
    let p = mesh.positions();
    let area = time("area", &mut || {
        std::hint::black_box(vertex_normals(p, faces, NormalWeighting::Area));
    });
    let angle = time("angle", &mut || {
        std::hint::black_box(vertex_normals(p, faces, NormalWeighting::Angle));
    });
    // MESH_BENCH_ANGLE=DEGREES times the `crease` stage at another angle.
    let crease_deg: f32 = std::env::var("MESH_BENCH_ANGLE")
        .ok()
        .and_then(|a| a.parse().ok())
        .unwrap_or(30.0);
    let crease = time("crease", &mut || {
        std::hint::black_box(crease_normals(p, faces, NormalWeighting::Area, crease_deg));
    });
    // A slider: the angle-independent part once, then each new angle.
    let setup_ms = time("setup", &mut || {
        std::hint::black_box(CreaseSetup::new(p, faces, NormalWeighting::Area));
    });
    let setup = (only.is_none() || matches!(only.as_deref(), Some("slider" | "slider_mesh")))
        .then(|| CreaseSetup::new(p, faces, NormalWeighting::Area));
    let slider = time("slider", &mut || {
        if let Some(s) = &setup {
            std::hint::black_box(s.normals(p, faces, crease_deg));
        }
    });
    // What a viewer's slider does with them: the split mesh, copied from the kept one.
    let slider_mesh = time("slider_mesh", &mut || {
        if let Some(s) = &setup {
            std::hint::black_box(mesh.split_copy(s.normals(p, faces, crease_deg)));
        }
    });
    drop(setup);
    let crease60 = time("crease60", &mut || {
        std::hint::black_box(crease_normals(p, faces, NormalWeighting::Area, 60.0));
    });
    let closure = time("closure", &mut || {
        std::hint::black_box(meshlight_mesh::closure(p, faces));
    });
    let orient = time("orient", &mut || {
        std::hint::black_box(meshlight_mesh::plan_orientation(
            p,
            faces,
            mesh.attributes.normals.as_deref(),
        ));
    });
    // The same faces with every third triangle reversed: the full plan
    // (union-find with parity) instead of the one consistent pass.
    let messy: Option<Vec<u32>> = mesh.is_all_triangles().then(|| {
        let mut t = mesh.face_indices().to_vec();
        for (f, tri) in t.chunks_exact_mut(3).enumerate() {
            if f % 3 == 1 {
                tri.swap(1, 2);
            }
        }
        t
    });
    let orient_messy = time("orient_messy", &mut || {
        if let Some(t) = &messy {
            std::hint::black_box(meshlight_mesh::plan_orientation(
                p,
                meshlight_mesh::FaceList::triangles(t),
                None,
            ));
        }
    });
    drop(messy);
    let sphere = time("sphere", &mut || {
        std::hint::black_box(meshlight_mesh::Sphere::around(p));
    });
    let tess = time("tess", &mut || {
        std::hint::black_box(tessellate(mesh.clone()));
    });
    // The clone is part of `tess`; time it alone to subtract.
    let clone = time("clone", &mut || {
        std::hint::black_box(mesh.clone());
    });
    println!("stage\tms");
    println!("vertex_normals_area\t{area:.1}");
    println!("vertex_normals_angle\t{angle:.1}");
    println!("crease_{crease_deg}\t{crease:.1}");
    println!("crease_setup\t{setup_ms:.1}");
    println!("crease_slider_{crease_deg}\t{slider:.1}");
    println!("slider_mesh_{crease_deg}\t{slider_mesh:.1}");
    println!("crease_60\t{crease60:.1}");
    println!("closure\t{closure:.1}");
    println!("orient_plan\t{orient:.1}");
    println!("orient_plan_messy\t{orient_messy:.1}");
    println!("bounding_sphere\t{sphere:.1}");
    println!("tessellate\t{:.1}", (tess - clone).max(0.0));
    println!("threads\t{}", rayon::current_num_threads());
}
