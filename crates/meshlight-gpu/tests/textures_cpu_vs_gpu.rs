//! Textures through the CPU rasterizer and the GPU pipeline (on this
//! machine, Mesa's lavapipe): a sphere over a ground plane, two textures and
//! an untextured band on the sphere, the ground untextured with its own
//! material, in every shading mode, with and without shadows, ρ_a from the
//! texture or from the material. Both paths sample the same sRGB mip levels
//! (the CPU builds them, the GPU uploads them) with trilinear filtering; the
//! GPU's level of detail comes from its 2 by 2 quads, the CPU's from exact
//! derivatives, so the means may differ by a little.
//!
//! Needs a wgpu adapter: .ci/run installs mesa-vulkan-drivers, so CI always
//! has one, and the test fails (it does not skip) when there is none.

use glam::{Mat4, Vec2, Vec3};
use meshlight_gpu::{GpuMesh, GpuRenderer};
use meshlight_raster::{
    Ground, Image, MeshTexture, RasterMesh, RenderSettings, ShadingMode, Shadows, render,
};
use meshlight_shading::{Camera, Light, Material, Projection, SpecularModel, Texture, TextureSet};

mod common;
use common::globe;

/// A sphere of radius 0.45 with uvs by planar projection (three turns
/// round, so the textures are minified), then a ground square under it.
fn scene() -> (Vec<Vec3>, Vec<u32>, Vec<Vec3>, Vec<Vec2>, usize) {
    let (unit, one) = globe(32, 64);
    let mut idx = one.clone();
    let mut n = unit.clone();
    let mut p: Vec<Vec3> = unit.iter().map(|&d| d * 0.45).collect();
    let mut uv: Vec<Vec2> = unit
        .iter()
        .map(|d| Vec2::new(d.x * 1.5 + 0.5, d.y * 1.5 + 0.5))
        .collect();
    // A small sphere between the directional light and the big one, whose
    // shadow falls on the textured top.
    let v = p.len() as u32;
    let small = Vec3::new(0.6, 1.0, 0.35).normalize() * 0.75;
    p.extend(unit.iter().map(|&d| small + d * 0.1));
    n.extend(unit.iter().copied());
    uv.extend(unit.iter().map(|d| Vec2::new(d.x, d.y)));
    idx.extend(one.iter().map(|&i| i + v));
    let first = idx.len() / 3;
    let v = p.len() as u32;
    let h = 1.6;
    p.extend([
        Vec3::new(-h, -0.5, -h),
        Vec3::new(-h, -0.5, h),
        Vec3::new(h, -0.5, h),
        Vec3::new(h, -0.5, -h),
    ]);
    n.extend([Vec3::Y; 4]);
    uv.extend([Vec2::ZERO; 4]);
    idx.extend([v, v + 1, v + 2, v, v + 2, v + 3]);
    (p, idx, n, uv, first)
}

/// A texture of `side` texels: a colour ramp under a checkerboard of
/// `cell` texels (mid values, so the sRGB decoding counts).
fn pattern(side: u32, cell: u32, tint: [f32; 3]) -> Texture {
    let mut rgba = Vec::new();
    for y in 0..side {
        for x in 0..side {
            let on = ((x / cell) + (y / cell)).is_multiple_of(2);
            let ramp = x as f32 / side as f32;
            for (k, t) in tint.iter().enumerate() {
                let v = if on {
                    0.9 * t
                } else {
                    0.2 + 0.5 * ramp * (k as f32 + 1.0) / 3.0
                };
                rgba.push((v.clamp(0.0, 1.0) * 255.0).round() as u8);
            }
            rgba.push(255);
        }
    }
    Texture::new("pattern", side, side, &rgba, true).unwrap()
}

fn settings(shading: ShadingMode, shadows: bool, first: usize) -> RenderSettings {
    let camera = Camera::framing(
        Vec3::new(0.0, -0.1, 0.0),
        0.7,
        Projection::Perspective {
            fov_y_degrees: 40.0,
        },
        20.0,
        35.0,
        4.0 / 3.0,
    );
    let lights = vec![
        Light {
            intensity: Vec3::new(0.7, 0.7, 0.65),
            ambient: Vec3::splat(0.12),
            ..Light::directional(Vec3::new(-0.6, -1.0, -0.35))
        },
        Light {
            intensity: Vec3::new(0.4, 0.3, 0.3),
            ambient: Vec3::splat(0.05),
            ..Light::point(Vec3::new(-0.9, 1.1, 1.5))
        },
    ];
    RenderSettings {
        width: 200,
        height: 150,
        model: Mat4::IDENTITY,
        camera,
        lights,
        material: Material {
            shininess: 24.0,
            ..Material::default()
        },
        vertex_colors: true,
        textures: true,
        texture_ambient: true,
        shading,
        specular: SpecularModel::BlinnPhong,
        background: Vec3::new(0.05, 0.05, 0.3),
        two_sided: true,
        cull: false,
        samples: 1,
        gamma: 1.0,
        shadows: shadows.then(|| Shadows {
            casting: vec![true, true],
            map_size: 512,
            softness: 1,
            bias: None,
            bounds: (Vec3::new(0.0, -0.1, 0.0), 1.5),
            casters: first,
            closed: true,
        }),
        ground: Some(Ground {
            first_triangle: first,
            material: Material {
                shininess: 24.0,
                ..Material::default()
            }
            .with_color(Vec3::new(0.55, 0.6, 0.45)),
        }),
        edl: None,
    }
}

/// How many pixels differ by more than 8/255 in a channel.
fn changed(a: &Image, b: &Image) -> usize {
    a.rgba
        .chunks(4)
        .zip(b.rgba.chunks(4))
        .filter(|(p, q)| (0..3).any(|k| p[k].abs_diff(q[k]) > 8))
        .count()
}

fn mean_diff(a: &Image, b: &Image) -> f64 {
    let total: u64 = a
        .rgba
        .chunks(4)
        .zip(b.rgba.chunks(4))
        .map(|(p, q)| (0..3).map(|k| u64::from(p[k].abs_diff(q[k]))).sum::<u64>())
        .sum();
    total as f64 / (a.width * a.height * 3) as f64
}

#[test]
fn textures_agree_on_cpu_and_gpu() {
    let gpu = GpuRenderer::new().expect("a wgpu adapter (CI installs Mesa's lavapipe)");
    let (p, idx, n, uv, first) = scene();
    // Triangles by thirds: texture 0, none, texture 1 (interleaved by
    // rows, so the GPU's grouping reorders them).
    let per: Vec<u32> = (0..first)
        .map(|t| match (t / 64) % 3 {
            0 => 0,
            1 => TextureSet::NONE,
            _ => 1,
        })
        .collect();
    let set = TextureSet {
        textures: vec![
            pattern(256, 8, [1.0, 0.8, 0.3]),
            pattern(64, 4, [0.3, 0.6, 1.0]),
        ],
        per_triangle: Some(per),
    };
    let colours = vec![[200, 60, 60, 255]; p.len()];
    let mesh = RasterMesh {
        positions: &p,
        indices: &idx,
        normals: Some(&n),
        colors: Some(&colours),
        flat_normals: None,
        flat_points: None,
        texture: Some(MeshTexture {
            uvs: &uv,
            set: &set,
        }),
    };
    let smooth = GpuMesh::upload(gpu.device(), gpu.queue(), &mesh, false).unwrap();
    let flat = GpuMesh::upload(gpu.device(), gpu.queue(), &mesh, true).unwrap();
    assert!(smooth.textured() && flat.textured());
    let mut report = Vec::new();
    for shading in [ShadingMode::Phong, ShadingMode::Gouraud, ShadingMode::Flat] {
        for shadows in [false, true] {
            for texture_ambient in [true, false] {
                let s = RenderSettings {
                    texture_ambient,
                    ..settings(shading, shadows, first)
                };
                let m = if shading == ShadingMode::Flat {
                    &flat
                } else {
                    &smooth
                };
                let cpu = render(&mesh, &s).unwrap();
                let on_gpu = gpu.render(m, &s).unwrap();
                let untextured = render(
                    &mesh,
                    &RenderSettings {
                        textures: false,
                        ..s.clone()
                    },
                )
                .unwrap();
                let gpu_untextured = gpu
                    .render(
                        m,
                        &RenderSettings {
                            textures: false,
                            ..s.clone()
                        },
                    )
                    .unwrap();
                let mean = mean_diff(&cpu, &on_gpu);
                let seen = changed(&cpu, &untextured);
                report.push(format!(
                    "{shading:?} shadows {shadows} texture_ambient {texture_ambient}: mean {mean:.3}/255, {} pixels off by more than 8/255 (the texture changes {seen} pixels)",
                    changed(&cpu, &on_gpu)
                ));
                // The textures are there, and the GPU draws them as the CPU.
                assert!(seen > 2000, "{}", report.join("\n"));
                // The bound is a mean of 2/255; here the two agree
                // far closer, and only a few pixels (where a map texel or a
                // quad's level of detail falls either way) differ visibly.
                assert!(mean <= 1.0, "{}", report.join("\n"));
                assert!(changed(&cpu, &on_gpu) <= 30, "{}", report.join("\n"));
                assert!(
                    mean_diff(&untextured, &gpu_untextured) <= 1.0,
                    "{}",
                    report.join("\n")
                );
            }
        }
    }
    eprintln!("{}", report.join("\n"));
}
