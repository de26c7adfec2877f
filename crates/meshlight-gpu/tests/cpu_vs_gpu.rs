//! The same scenes through the CPU rasterizer and the GPU pipeline (on this
//! machine, Mesa's lavapipe), compared pixel by pixel.
//!
//! Tolerances, from the viewer issue: mean absolute difference at most 1/255
//! over all channels, and at most 8/255 in every channel of every pixel away
//! from silhouettes. A silhouette pixel is one where either image shows the
//! background at that pixel or one of its 8 neighbours: there, the two
//! rasterizers may give the pixel to different surfaces (their snapping and
//! clipping differ in the last bit), so it is left out of the max but kept in
//! the mean. In flat shading, face boundaries count as edges too (see
//! `compare`). Elsewhere both evaluate the same equation in f32 at the same pixel
//! centre; they differ only by rounding (WGSL `pow`, fused multiply-adds).
//!
//! Needs a wgpu adapter: .ci/run installs mesa-vulkan-drivers, so CI always has
//! one, and the test fails (it does not skip) when there is none.

use glam::{Mat4, Vec3};
use meshlight_gpu::{GpuMesh, GpuRenderer};
use meshlight_mesh::{NormalWeighting, PolyMesh, Sphere, tessellate, vertex_normals};
use meshlight_raster::{Image, RasterMesh, RenderSettings, ShadingMode, render};
use meshlight_shading::{Attenuation, Camera, Light, Material, Projection, Space, SpecularModel};

mod common;
use common::globe;

use meshlight_testkit::{corpus, sphere_cloud};

/// The bunny with smooth normals, fitted to the unit sphere.
fn bunny() -> (Vec<Vec3>, Vec<u32>, Vec<Vec3>, Mat4) {
    let bytes = std::fs::read(corpus("stanford/bun_zipper.ply")).unwrap();
    let (_, ply, _) = meshlight_ply::read_mesh(&bytes, &meshlight_ply::ReadOptions::new()).unwrap();
    let poly = PolyMesh::from_ply(ply).unwrap();
    let normals = vertex_normals(poly.positions(), poly.faces(), NormalWeighting::Area).normals;
    let (tri, _) = tessellate(poly);
    let fit = Sphere::around(&tri.positions).unwrap().unit_transform();
    (tri.positions, tri.indices, normals, fit)
}

/// A unit sphere from `globe`, its positions doubling as its normals.
fn sphere_mesh<'a>(
    positions: &'a [Vec3],
    indices: &'a [u32],
    colors: Option<&'a [[u8; 4]]>,
) -> RasterMesh<'a> {
    RasterMesh {
        texture: None,
        positions,
        indices,
        normals: Some(positions),
        colors,
        flat_normals: None,
        flat_points: None,
    }
}

fn lights() -> Vec<Light> {
    vec![
        Light {
            intensity: Vec3::new(0.9, 0.85, 0.8),
            ambient: Vec3::splat(0.15),
            ..Light::directional(Vec3::new(0.4, -0.5, -0.8))
        },
        Light {
            intensity: Vec3::new(0.3, 0.3, 0.5),
            attenuation: Attenuation {
                constant: 1.0,
                linear: 0.1,
                quadratic: 0.05,
            },
            ..Light::point(Vec3::new(-2.0, 1.0, 2.5))
        },
        Light {
            intensity: Vec3::new(0.6, 0.2, 0.1),
            ..Light::spot(
                Vec3::new(0.0, 3.0, 2.0),
                Vec3::new(0.0, -1.0, -0.6),
                25.0,
                6.0,
            )
        },
    ]
}

fn settings(
    shading: ShadingMode,
    specular: SpecularModel,
    projection: Projection,
) -> RenderSettings {
    let camera = Camera::framing(Vec3::ZERO, 1.0, projection, 25.0, 15.0, 4.0 / 3.0);
    let to_world = camera.view().inverse();
    RenderSettings {
        width: 160,
        height: 120,
        model: Mat4::IDENTITY,
        lights: lights()
            .into_iter()
            .chain([Light {
                space: Space::Camera,
                intensity: Vec3::splat(0.2),
                ..Light::directional(Vec3::NEG_Z)
            }])
            .map(|l| l.to_world(to_world))
            .collect(),
        camera,
        material: Material {
            shininess: 24.0,
            ..Material::default()
        },
        // Meshes without colours must ignore this.
        vertex_colors: true,
        textures: true,
        texture_ambient: true,
        shading,
        specular,
        background: Vec3::new(0.05, 0.05, 0.3),
        two_sided: true,
        cull: false,
        samples: 1,
        gamma: 1.0,
        shadows: None,
        ground: None,
        edl: None,
    }
}

/// (mean difference in 1/255 units, largest difference away from silhouettes).
/// With `faces_are_edges` (flat shading), a pixel next to a change of colour in
/// either image is an edge too: every face has one colour, so a face boundary
/// is as sharp as a silhouette.
fn compare(a: &Image, b: &Image, background: [u8; 3], faces_are_edges: bool) -> (f64, u8) {
    let (w, h) = (a.width as i64, a.height as i64);
    let is_bg = |img: &Image, x: i64, y: i64| {
        x < 0 || y < 0 || x >= w || y >= h || {
            let p = img.pixel(x as u32, y as u32);
            [p[0], p[1], p[2]] == background
        }
    };
    let mut total = 0u64;
    let mut worst = 0u8;
    for y in 0..h {
        for x in 0..w {
            let (p, q) = (a.pixel(x as u32, y as u32), b.pixel(x as u32, y as u32));
            let d = (0..3).map(|k| p[k].abs_diff(q[k])).max().unwrap();
            total += (0..3).map(|k| u64::from(p[k].abs_diff(q[k]))).sum::<u64>();
            let differs = |img: &Image, nx: i64, ny: i64| {
                nx >= 0
                    && ny >= 0
                    && nx < w
                    && ny < h
                    && img.pixel(nx as u32, ny as u32) != img.pixel(x as u32, y as u32)
            };
            let edge = (-1..=1).any(|dy| {
                (-1..=1).any(|dx| {
                    is_bg(a, x + dx, y + dy)
                        || is_bg(b, x + dx, y + dy)
                        || (faces_are_edges
                            && (differs(a, x + dx, y + dy) || differs(b, x + dx, y + dy)))
                })
            });
            if !edge {
                worst = worst.max(d);
            }
        }
    }
    (total as f64 / (w * h * 3) as f64, worst)
}

#[test]
fn cpu_and_gpu_agree() {
    let gpu = GpuRenderer::new().expect("a wgpu adapter (CI installs Mesa's lavapipe)");
    eprintln!("GPU: {}", gpu.adapter());
    let (gp, gi) = globe(48, 96);
    let (bp, bi, bn, fit) = bunny();
    let colors: Vec<[u8; 4]> = gp
        .iter()
        .map(|p| {
            let c = (*p * 0.5 + 0.5) * 255.0;
            [c.x as u8, c.y as u8, c.z as u8, 255]
        })
        .collect();
    let meshes: [(&str, RasterMesh<'_>, Mat4); 3] = [
        ("sphere", sphere_mesh(&gp, &gi, None), Mat4::IDENTITY),
        (
            "bunny",
            RasterMesh {
                texture: None,
                positions: &bp,
                indices: &bi,
                normals: Some(&bn),
                colors: None,
                flat_normals: None,
                flat_points: None,
            },
            fit,
        ),
        (
            "coloured sphere",
            sphere_mesh(&gp, &gi, Some(&colors)),
            Mat4::from_scale(Vec3::splat(0.8)),
        ),
    ];
    let persp = Projection::Perspective {
        fov_y_degrees: 40.0,
    };
    let ortho = Projection::Orthographic { height: 2.2 };
    let cases = [
        (ShadingMode::Phong, SpecularModel::BlinnPhong, persp),
        (ShadingMode::Phong, SpecularModel::Phong, ortho),
        (ShadingMode::Gouraud, SpecularModel::BlinnPhong, persp),
        (ShadingMode::Flat, SpecularModel::BlinnPhong, persp),
    ];
    let mut report = Vec::new();
    for (name, mesh, model) in &meshes {
        let smooth = GpuMesh::upload(gpu.device(), gpu.queue(), mesh, false).unwrap();
        let flat = GpuMesh::upload(gpu.device(), gpu.queue(), mesh, true).unwrap();
        for &(shading, specular, projection) in &cases {
            let mut s = settings(shading, specular, projection);
            s.model = *model;
            let cpu = render(mesh, &s).unwrap();
            let on_gpu = gpu
                .render(
                    if shading == ShadingMode::Flat {
                        &flat
                    } else {
                        &smooth
                    },
                    &s,
                )
                .unwrap();
            let bg = (s.background * 255.0 + 0.5).as_uvec3();
            let (mean, worst) = compare(
                &cpu,
                &on_gpu,
                [bg.x as u8, bg.y as u8, bg.z as u8],
                shading == ShadingMode::Flat,
            );
            report.push(format!(
                "{name} {shading:?} {specular:?} {projection:?}: mean {mean:.3}/255, max {worst}/255"
            ));
            // The mesh is really there in both.
            let covered = cpu.rgba.chunks(4).filter(|p| p[2] != bg.z as u8).count();
            assert!(covered > 2000, "{name}: {covered} pixels covered");
            assert!(mean <= 1.0 && worst <= 8, "{}", report.join("\n"));
        }
        // The pipelines are specialised per scene (light kinds, one- or
        // two-sided, culling, gamma in the shader or not): other variants,
        // up to the sixteen lights the shaders take.
        let sixteen: Vec<usize> = (0..16).map(|k| k % 3).collect();
        for (two_sided, cull, kinds) in [
            (false, true, vec![1usize, 2]),
            (false, false, vec![0, 0]),
            (true, false, sixteen),
        ] {
            let mut s = settings(ShadingMode::Phong, SpecularModel::Phong, persp);
            s.model = *model;
            s.two_sided = two_sided;
            s.cull = cull;
            let all = lights();
            // Dimmed so that sixteen lights do not saturate everything.
            let scale = 1.0 / kinds.len() as f32;
            s.lights = kinds
                .iter()
                .map(|&k| Light {
                    intensity: all[k].intensity * scale * 2.0,
                    ambient: all[k].ambient * scale,
                    ..all[k]
                })
                .collect();
            let cpu = render(mesh, &s).unwrap();
            let on_gpu = gpu.render(&smooth, &s).unwrap();
            let bg = (s.background * 255.0 + 0.5).as_uvec3();
            let (mean, worst) = compare(&cpu, &on_gpu, [bg.x as u8, bg.y as u8, bg.z as u8], false);
            report.push(format!(
                "{name} two-sided {two_sided} cull {cull} lights {kinds:?}: mean {mean:.3}/255, max {worst}/255"
            ));
            assert!(mean <= 1.0 && worst <= 8, "{}", report.join("\n"));
        }
    }
    eprintln!("{}", report.join("\n"));
}

/// Flat shading is drawn from indexed triangles too: every triangle's first
/// vertex is its own and carries the face's data, so a closed mesh takes about
/// one 40-byte vertex per triangle (unindexed drawing takes three), and the
/// image is still the CPU's (`cpu_and_gpu_agree` checks it on more scenes).
#[test]
fn flat_shading_draws_indexed_triangles_with_a_vertex_per_face() {
    let gpu = GpuRenderer::new().expect("a wgpu adapter (CI installs Mesa's lavapipe)");
    let (gp, gi) = globe(48, 96);
    // The globe as "sphere" in cpu_and_gpu_agree.
    let mesh = sphere_mesh(&gp, &gi, None);
    let triangles = gi.len() / 3;
    let flat = GpuMesh::upload(gpu.device(), gpu.queue(), &mesh, true).unwrap();
    let smooth = GpuMesh::upload(gpu.device(), gpu.queue(), &mesh, false).unwrap();
    let v = flat.vertex_count() as usize;
    assert!(
        v >= triangles && v <= triangles + gp.len() / 8,
        "{v} flat vertices for {triangles} triangles and {} vertices",
        gp.len()
    );
    assert_eq!(smooth.vertex_count() as usize, gp.len());
    assert_eq!(flat.bytes(), 40 * v as u64 + 4 * gi.len() as u64);
    assert!(
        flat.bytes() < 60 * triangles as u64,
        "unindexed takes 120 a triangle"
    );
    let s = settings(
        ShadingMode::Flat,
        SpecularModel::Phong,
        Projection::Orthographic { height: 2.2 },
    );
    let bg = (s.background * 255.0 + 0.5).as_uvec3();
    let (mean, worst) = compare(
        &render(&mesh, &s).unwrap(),
        &gpu.render(&flat, &s).unwrap(),
        [bg.x as u8, bg.y as u8, bg.z as u8],
        true,
    );
    assert!(
        mean <= 1.0 && worst <= 8,
        "mean {mean:.3}/255, max {worst}/255"
    );
}

#[test]
fn point_clouds_agree() {
    // Splats through both renderers: lit with exact normals (both specular
    // models, perspective and orthographic, supersampled once), unlit in
    // vertex colours, and a world-radius size. The point issue's tolerance:
    // a mean of at most 2/255; away from the splats' edges at most 8/255.
    use meshlight_raster::{PointSize, RasterPoints, render_points};
    let gpu = GpuRenderer::new().expect("a wgpu adapter (CI installs Mesa's lavapipe)");
    let p = sphere_cloud(40_000);
    let colors: Vec<[u8; 4]> = p
        .iter()
        .map(|q| {
            let c = (*q * 0.5 + 0.5) * 255.0;
            [c.x as u8, c.y as u8, c.z as u8, 255]
        })
        .collect();
    let persp = Projection::Perspective {
        fov_y_degrees: 40.0,
    };
    let ortho = Projection::Orthographic { height: 2.2 };
    let cases = [
        (
            "lit",
            Some(&p[..]),
            None,
            SpecularModel::BlinnPhong,
            persp,
            PointSize::Pixels(2.0),
            1,
        ),
        (
            "lit phong",
            Some(&p[..]),
            Some(&colors[..]),
            SpecularModel::Phong,
            ortho,
            PointSize::Pixels(3.0),
            2,
        ),
        (
            "unlit",
            None,
            Some(&colors[..]),
            SpecularModel::BlinnPhong,
            persp,
            PointSize::Pixels(2.5),
            1,
        ),
        (
            "world",
            Some(&p[..]),
            None,
            SpecularModel::BlinnPhong,
            persp,
            PointSize::World(0.012),
            1,
        ),
    ];
    let mut report = Vec::new();
    for (name, normals, cols, specular, projection, size, samples) in cases {
        let pts = RasterPoints {
            positions: &p,
            normals,
            colors: cols,
        };
        let mut s = settings(ShadingMode::Phong, specular, projection);
        s.samples = samples;
        let (cpu, _) = render_points(&pts, &s, size).unwrap();
        let mesh = GpuMesh::upload_points(gpu.device(), &pts).unwrap();
        let (on_gpu, _) = gpu
            .render_points(&mesh, &s, &meshlight_gpu::Overlay::default(), size)
            .unwrap();
        let bg = (s.background * 255.0 + 0.5).as_uvec3();
        let (mean, worst) = compare(&cpu, &on_gpu, [bg.x as u8, bg.y as u8, bg.z as u8], false);
        report.push(format!("{name}: mean {mean:.3}/255, max {worst}/255"));
        // Not blank.
        let drawn = cpu
            .rgba
            .chunks_exact(4)
            .filter(|px| px[..3] != [bg.x as u8, bg.y as u8, bg.z as u8])
            .count();
        assert!(drawn > 3000, "{name}: {drawn} pixels drawn");
        assert!(mean <= 2.0 && worst <= 8, "{}", report.join("\n"));
    }
    eprintln!("{}", report.join("\n"));
}
