//! Shadows through the CPU rasterizer and the GPU pipeline (on this machine,
//! Mesa's lavapipe): a sphere over a ground plane with its own material,
//! each light type alone and all together, in every shading mode.
//!
//! The tolerance is cpu_vs_gpu.rs's (a mean of at most 1/255 over all
//! channels; at most 8/255 away from silhouettes), with shadow edges counted
//! as edges: a pixel whose 3x3 neighbourhood holds both shadowed and lit
//! pixels (in the CPU image, against the CPU image without shadows). There
//! a map texel may fall either way: the two rasterizers draw the maps with
//! their own snapping, so a caster's edge can cover a texel centre in one map
//! and not the other. Elsewhere both look up the same texels of maps with the
//! same frames (`ShadowFrame::for_light`) and the same bias.
//!
//! Needs a wgpu adapter: .ci/run installs mesa-vulkan-drivers, so CI always
//! has one, and the test fails (it does not skip) when there is none.

use glam::{Mat4, Vec3};
use meshlight_gpu::{GpuMesh, GpuRenderer};
use meshlight_raster::{Ground, Image, RasterMesh, RenderSettings, ShadingMode, Shadows, render};
use meshlight_shading::{Attenuation, Camera, Light, Material, Projection, SpecularModel};

mod common;
use common::globe;

const CENTRE: Vec3 = Vec3::new(0.1, 0.1, 0.0);
const RADIUS: f32 = 0.45;
const FLOOR: f32 = -0.5;

/// A latitude-longitude sphere at CENTRE, then a ground square under it
/// (two triangles, facing up): positions, indices, normals, the first ground
/// triangle.
fn scene() -> (Vec<Vec3>, Vec<u32>, Vec<Vec3>, usize) {
    let (unit, mut idx) = globe(32, 64);
    let n = unit.clone();
    let mut p: Vec<Vec3> = unit.iter().map(|&d| CENTRE + d * RADIUS).collect();
    let first = idx.len() / 3;
    let v = p.len() as u32;
    let h = 1.6;
    p.extend([
        Vec3::new(-h, FLOOR, -h),
        Vec3::new(-h, FLOOR, h),
        Vec3::new(h, FLOOR, h),
        Vec3::new(h, FLOOR, -h),
    ]);
    let mut n = n;
    n.extend([Vec3::Y; 4]);
    idx.extend([v, v + 1, v + 2, v, v + 2, v + 3]);
    (p, idx, n, first)
}

fn raster<'a>(p: &'a [Vec3], idx: &'a [u32], n: &'a [Vec3]) -> RasterMesh<'a> {
    RasterMesh {
        texture: None,
        positions: p,
        indices: idx,
        normals: Some(n),
        colors: None,
        flat_normals: None,
        flat_points: None,
    }
}

fn lights() -> [Light; 3] {
    [
        Light {
            intensity: Vec3::new(0.8, 0.8, 0.75),
            ambient: Vec3::splat(0.12),
            ..Light::directional(Vec3::new(-0.6, -1.0, -0.35))
        },
        Light {
            intensity: Vec3::new(0.9, 0.7, 0.5),
            ambient: Vec3::splat(0.08),
            ..Light::spot(
                Vec3::new(0.6, 1.6, 0.9),
                Vec3::new(-0.35, -1.0, -0.55),
                35.0,
                4.0,
            )
        },
        Light {
            intensity: Vec3::new(0.6, 0.7, 0.9),
            ambient: Vec3::splat(0.05),
            attenuation: Attenuation {
                constant: 1.0,
                linear: 0.1,
                quadratic: 0.05,
            },
            ..Light::point(Vec3::new(-0.9, 1.1, 0.5))
        },
    ]
}

fn settings(shading: ShadingMode, lights: Vec<Light>, first_ground: usize) -> RenderSettings {
    let camera = Camera::framing(
        Vec3::new(0.0, -0.1, 0.0),
        1.5,
        Projection::Perspective {
            fov_y_degrees: 40.0,
        },
        20.0,
        35.0,
        4.0 / 3.0,
    );
    let n = lights.len();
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
        shadows: Some(Shadows {
            casting: vec![true; n],
            map_size: 512,
            softness: 1,
            bias: None,
            bounds: (Vec3::new(0.0, -0.1, 0.0), 1.5),
            casters: first_ground,
            closed: true,
        }),
        ground: Some(Ground {
            first_triangle: first_ground,
            material: Material {
                shininess: 24.0,
                ..Material::default()
            }
            .with_color(Vec3::new(0.55, 0.6, 0.45)),
        }),
        edl: None,
    }
}

/// (mean difference in 1/255 units, largest difference away from
/// silhouettes, shadow edges and, in flat shading, face boundaries).
fn compare(cpu: &Image, gpu: &Image, unshadowed: &Image, bg: [u8; 3], flat: bool) -> (f64, u8) {
    let (w, h) = (cpu.width as i64, cpu.height as i64);
    let at = |img: &Image, x: i64, y: i64| img.pixel(x as u32, y as u32);
    let inside = |x: i64, y: i64| x >= 0 && y >= 0 && x < w && y < h;
    let is_bg = |img: &Image, x: i64, y: i64| {
        !inside(x, y) || {
            let p = at(img, x, y);
            [p[0], p[1], p[2]] == bg
        }
    };
    let shadowed = |x: i64, y: i64| {
        let (p, q) = (at(cpu, x, y), at(unshadowed, x, y));
        (0..3).any(|k| p[k].abs_diff(q[k]) > 2)
    };
    let (mut total, mut worst) = (0u64, 0u8);
    for y in 0..h {
        for x in 0..w {
            let (p, q) = (at(cpu, x, y), at(gpu, x, y));
            total += (0..3).map(|k| u64::from(p[k].abs_diff(q[k]))).sum::<u64>();
            let here = shadowed(x, y);
            let edge = (-1..=1).any(|dy| {
                (-1..=1).any(|dx| {
                    let (nx, ny) = (x + dx, y + dy);
                    is_bg(cpu, nx, ny)
                        || is_bg(gpu, nx, ny)
                        || shadowed(nx, ny) != here
                        || (flat && (at(cpu, nx, ny) != p || at(gpu, nx, ny) != q))
                })
            });
            if !edge {
                worst = worst.max((0..3).map(|k| p[k].abs_diff(q[k])).max().unwrap());
            }
        }
    }
    (total as f64 / (w * h * 3) as f64, worst)
}

#[test]
fn shadows_agree_on_cpu_and_gpu() {
    let gpu = GpuRenderer::new().expect("a wgpu adapter (CI installs Mesa's lavapipe)");
    let (p, idx, n, first) = scene();
    let mesh = raster(&p, &idx, &n);
    let smooth = GpuMesh::upload(gpu.device(), gpu.queue(), &mesh, false).unwrap();
    let flat = GpuMesh::upload(gpu.device(), gpu.queue(), &mesh, true).unwrap();
    let all = lights();
    let sets: [(&str, Vec<Light>); 4] = [
        ("directional", vec![all[0]]),
        ("spot", vec![all[1]]),
        ("point", vec![all[2]]),
        ("all three", all.to_vec()),
    ];
    let mut report = Vec::new();
    for (name, ls) in &sets {
        for shading in [ShadingMode::Phong, ShadingMode::Gouraud, ShadingMode::Flat] {
            for softness in [0, 1] {
                let mut s = settings(shading, ls.clone(), first);
                if let Some(sh) = &mut s.shadows {
                    sh.softness = softness;
                }
                let cpu = render(&mesh, &s).unwrap();
                let m = if shading == ShadingMode::Flat {
                    &flat
                } else {
                    &smooth
                };
                let on_gpu = gpu.render(m, &s).unwrap();
                let plain = {
                    let mut u = s.clone();
                    u.shadows = None;
                    render(&mesh, &u).unwrap()
                };
                let bg = (s.background * 255.0 + 0.5).as_uvec3();
                let bg = [bg.x as u8, bg.y as u8, bg.z as u8];
                let (mean, worst) =
                    compare(&cpu, &on_gpu, &plain, bg, shading == ShadingMode::Flat);
                // The shadows are really there: a good share of the picture
                // is darker than without them.
                let dark = cpu
                    .rgba
                    .chunks(4)
                    .zip(plain.rgba.chunks(4))
                    .filter(|(a, b)| (0..3).any(|k| u16::from(a[k]) + 8 < u16::from(b[k])))
                    .count();
                report.push(format!(
                    "{name} {shading:?} r={softness}: mean {mean:.3}/255, max {worst}/255, {dark} shadowed pixels"
                ));
                assert!(dark > 300, "{}", report.join("\n"));
                assert!(mean <= 1.0 && worst <= 8, "{}", report.join("\n"));
            }
        }
    }
    eprintln!("{}", report.join("\n"));
}

/// The ground's own material reaches the GPU too, with and without shadows.
#[test]
fn the_ground_has_its_own_material_on_the_gpu() {
    let gpu = GpuRenderer::new().expect("a wgpu adapter (CI installs Mesa's lavapipe)");
    let (p, idx, n, first) = scene();
    let mesh = raster(&p, &idx, &n);
    let smooth = GpuMesh::upload(gpu.device(), gpu.queue(), &mesh, false).unwrap();
    let mut s = settings(ShadingMode::Phong, vec![lights()[0]], first);
    s.shadows = None;
    let with = gpu.render(&smooth, &s).unwrap();
    let cpu = render(&mesh, &s).unwrap();
    let mut one = s.clone();
    one.ground = None;
    let without = gpu.render(&smooth, &one).unwrap();
    // The bottom row is ground only: greener than red with its material
    // (0.55, 0.6, 0.45), as red as green with the mesh's grey.
    let (w, h) = (s.width, s.height);
    let row = |img: &Image| img.pixel(w / 2, h - 2);
    let (g, m, c) = (row(&with), row(&without), row(&cpu));
    assert!(g[1] > g[0] + 5, "ground material on the GPU: {g:?}");
    assert!(m[0].abs_diff(m[1]) <= 1, "the mesh's grey material: {m:?}");
    assert!(
        (0..3).all(|k| g[k].abs_diff(c[k]) <= 2),
        "GPU {g:?} CPU {c:?}"
    );
}
