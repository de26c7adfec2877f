//! In-process timings of the rasterizer's stages on a PLY file, with the
//! binary's default look (1920x1080, per-pixel Blinn-Phong, the default key
//! and fill lights, fitted and framed at azimuth 30, elevation 20):
//! `cargo run --release -p meshlight-raster --example render_bench -- FILE [RUNS] [WxH]`.
//! Prints the minimum and median of each stage over the runs. Normals are
//! smooth (area-weighted, no crease), computed once before the runs. A
//! file without faces is drawn as a point cloud of 1-pixel splats
//! (`RENDER_BENCH_POINT_SIZE` sets another diameter). `RENDER_BENCH_SHADOWS=1`
//! gives the key light shadows (a 2048 map, PCF radius 1; a closed mesh's
//! maps skip the faces turned from the light); `=point` makes it a point
//! light first (six maps); `=0` (or unset) none. `RENDER_BENCH_SHADING=flat`
//! or `gouraud` shades that way instead of per pixel.

use glam::Vec3;
use meshlight_mesh::{NormalWeighting, PolyMesh, Sphere, tessellate, vertex_normals};
use meshlight_raster::{
    PointSize, RasterMesh, RasterPoints, RenderSettings, ShadingMode, Shadows, render_points,
    render_with_stats,
};
use meshlight_shading::{Camera, Light, LightKind, Material, Projection, Space, SpecularModel};

/// The binary's allocator, so the timings are the ones `meshlight` gets.
#[global_allocator]
static ALLOC: meshlight_alloc::HugePages = meshlight_alloc::HugePages;

fn camera_light(direction: Vec3, intensity: Vec3, ambient: Vec3) -> Light {
    Light {
        kind: LightKind::Directional { direction },
        intensity,
        ambient,
        space: Space::Camera,
        ..Light::directional(direction)
    }
}

fn main() {
    // As the binary does, so the timings are the ones `meshlight` gets.
    meshlight_alloc::keep_freed_memory();
    let mut args = std::env::args().skip(1);
    let path = args.next().expect("usage: render_bench FILE [RUNS] [WxH]");
    let runs: usize = args.next().and_then(|r| r.parse().ok()).unwrap_or(9);
    let (w, h) = args
        .next()
        .and_then(|s| {
            let (w, h) = s.split_once('x')?;
            Some((w.parse().ok()?, h.parse().ok()?))
        })
        .unwrap_or((1920u32, 1080u32));
    let point_size: f32 = std::env::var("RENDER_BENCH_POINT_SIZE")
        .ok()
        .and_then(|v| v.parse().ok())
        .unwrap_or(1.0);
    let bytes = std::fs::read(&path).expect("read");
    let (_, ply, _) =
        meshlight_ply::read_mesh(&bytes, &meshlight_ply::ReadOptions::new()).expect("parse");
    let mesh = PolyMesh::from_ply(ply).expect("mesh");
    let normals = vertex_normals(mesh.positions(), mesh.faces(), NormalWeighting::Area).normals;
    // A closed mesh's maps skip the faces turned from the light, as in `meshlight render`.
    let closed = meshlight_mesh::closure(mesh.positions(), mesh.faces()).closed;
    let (tri, _) = tessellate(mesh);
    let sphere = Sphere::around(&tri.positions).expect("points");
    let projection = Projection::Perspective {
        fov_y_degrees: 45.0,
    };
    let camera = Camera::framing(Vec3::ZERO, 1.0, projection, 30.0, 20.0, w as f32 / h as f32);
    let to_world = camera.view().inverse();
    let lights = [
        camera_light(
            Vec3::new(0.45, -0.55, -0.7),
            Vec3::splat(0.85),
            Vec3::splat(0.25),
        ),
        camera_light(
            Vec3::new(-0.7, 0.2, -0.6),
            Vec3::new(0.3, 0.32, 0.36),
            Vec3::ZERO,
        ),
    ]
    .map(|l| l.to_world(to_world))
    .to_vec();
    // RENDER_BENCH_SHADOWS=point: the key light is a point light up and to
    // the right of the eye (a cube map), as in bench/bench_render.py.
    // Unset, empty, 0, off or false: no shadows (any value used to turn
    // them on, "0" included).
    let shadows_kind = match std::env::var("RENDER_BENCH_SHADOWS").ok().as_deref() {
        None | Some("" | "0" | "off" | "false") => None,
        Some("1" | "on" | "true" | "directional") => Some("directional"),
        Some("point") => Some("point"),
        Some(other) => {
            eprintln!("RENDER_BENCH_SHADOWS={other}: expected 1, point or 0");
            std::process::exit(2);
        }
    };
    let mut lights = lights;
    if shadows_kind == Some("point") {
        let at = to_world.transform_point3(Vec3::new(1.5, 2.0, 2.5) - Vec3::new(0.0, 0.0, 4.0));
        lights[0] = Light {
            ambient: Vec3::splat(0.25),
            ..Light::point(at)
        };
    }
    let settings = RenderSettings {
        width: w,
        height: h,
        model: sphere.unit_transform(),
        camera,
        lights,
        material: Material::default(),
        vertex_colors: true,
        textures: true,
        texture_ambient: true,
        shading: match std::env::var("RENDER_BENCH_SHADING").as_deref() {
            Ok("flat") => ShadingMode::Flat,
            Ok("gouraud") => ShadingMode::Gouraud,
            _ => ShadingMode::Phong,
        },
        specular: SpecularModel::BlinnPhong,
        background: Vec3::new(0.1, 0.1, 0.12),
        two_sided: true,
        cull: false,
        samples: 1,
        gamma: 1.0,
        // RENDER_BENCH_SHADOWS=1: the key light casts shadows (a 2048 map,
        // PCF radius 1, the slope-scaled bias), as `shadows = true` does.
        shadows: shadows_kind.map(|_| Shadows {
            casting: vec![true],
            map_size: 2048,
            softness: 1,
            bias: None,
            bounds: (Vec3::ZERO, 1.0),
            casters: tri.triangle_count(),
            closed,
        }),
        ground: None,
        edl: None,
    };
    let raster = RasterMesh {
        texture: None,
        positions: &tri.positions,
        indices: &tri.indices,
        normals: Some(&normals),
        colors: tri.attributes.colors.as_deref(),
        flat_normals: None,
        flat_points: None,
    };
    let mut rows: Vec<[f64; 6]> = Vec::new();
    let mut hash = 0u64;
    let mut binned = 0;
    for _ in 0..runs {
        let t = std::time::Instant::now();
        // A cloud (no faces) is drawn as 1-pixel splats, unlit when it has
        // no normals: what `meshlight render` does with it at this size.
        let (image, s) = if tri.indices.is_empty() {
            let points = RasterPoints {
                positions: &tri.positions,
                normals: tri.attributes.normals.as_deref(),
                colors: tri.attributes.colors.as_deref(),
            };
            render_points(&points, &settings, PointSize::Pixels(point_size)).expect("render")
        } else {
            render_with_stats(&raster, &settings).expect("render")
        };
        let total = t.elapsed().as_secs_f64() * 1000.0;
        binned = s.binned;
        rows.push([
            s.vertex_ms,
            s.bin_ms,
            s.raster_ms,
            s.shadow_ms,
            s.shade_ms,
            total,
        ]);
        hash = image.rgba.iter().fold(0xcbf2_9ce4_8422_2325, |h, &b| {
            (h ^ u64::from(b)).wrapping_mul(0x100_0000_01b3)
        });
    }
    let names = ["vertex", "bin", "raster", "shadow_maps", "shade", "render"];
    for (k, name) in names.iter().enumerate() {
        let mut v: Vec<f64> = rows.iter().map(|r| r[k]).collect();
        v.sort_by(f64::total_cmp);
        print!("{name}={:.1}/{:.1} ", v[0], v[v.len() / 2]);
    }
    println!("(min/median ms of {runs}) binned={binned} image={hash:016x}");
}
