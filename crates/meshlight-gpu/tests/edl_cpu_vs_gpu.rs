//! Eye-dome lighting on the GPU: the depth step of meshlight-raster's
//! `tests/edl.rs` by value, and a coloured cloud without normals against
//! the CPU rasterizer (perspective, supersampled, with gamma).
//!
//! Needs a wgpu adapter (CI installs Mesa's lavapipe); fails without one.

use glam::Vec3;
use meshlight_gpu::{GpuMesh, GpuRenderer, Overlay};
use meshlight_raster::{Edl, Image, PointSize, RasterPoints, RenderSettings, render_points};
use meshlight_shading::{Camera, Projection};
use meshlight_testkit::{compare_covered, sphere_cloud};

fn gpu() -> GpuRenderer {
    GpuRenderer::new().expect("a wgpu adapter (CI installs Mesa's lavapipe)")
}

fn rgb(img: &Image) -> (u32, u32, Vec<u8>) {
    let rgb = img
        .rgba
        .chunks_exact(4)
        .flat_map(|p| [p[0], p[1], p[2]])
        .collect();
    (img.width, img.height, rgb)
}

#[test]
fn the_far_side_of_a_depth_step_darkens_by_the_formula_on_the_gpu() {
    // 32 x 16 points, one per pixel centre; the left half at view depth 5,
    // the right half at 10 (log2 ratio 1), grey 200, strength 0.006.
    let (w, h, step, grey) = (32u32, 16u32, 16u32, 200u8);
    let positions = meshlight_testkit::depth_step(w, h, step);
    let colors = vec![[grey, grey, grey, 255]; positions.len()];
    let camera = Camera::looking_at(
        Vec3::new(0.0, 0.0, 5.0),
        Vec3::ZERO,
        Vec3::Y,
        Projection::Orthographic { height: h as f32 },
        Vec3::new(0.0, 0.0, -2.5),
        4.0,
    );
    let s_edl = 0.006;
    let s = RenderSettings {
        edl: Some(Edl {
            strength: s_edl,
            radius: 1.4,
        }),
        ..RenderSettings::plain(w, h, camera)
    };
    let pts = RasterPoints {
        positions: &positions,
        normals: None,
        colors: Some(&colors),
    };
    let gpu = gpu();
    let mesh = GpuMesh::upload_points(gpu.device(), &pts).unwrap();
    let img = gpu
        .render_points(&mesh, &s, &Overlay::default(), PointSize::Pixels(1.0))
        .unwrap()
        .0;
    let expected = |near: u32| {
        let shade = (-300.0 * s_edl * near as f32 / 8.0).exp();
        (f32::from(grey) * shade).round() as u8
    };
    for y in 0..h {
        let near = if y == 0 || y == h - 1 { 2 } else { 3 };
        assert_eq!(img.pixel(step, y)[0], expected(near), "row {y}");
        assert_eq!(img.pixel(step + 1, y)[0], grey, "row {y}");
        assert_eq!(img.pixel(step - 1, y)[0], grey, "row {y}");
    }
}

#[test]
fn a_coloured_cloud_gets_the_cpus_eye_dome_lighting() {
    // Two nested spheres of points (so the inner one shows through the
    // outer one's gaps and steps in depth are everywhere), coloured by
    // position, seen in perspective.
    let mut positions = sphere_cloud(20_000);
    positions.extend(sphere_cloud(8_000).into_iter().map(|p| p * 0.6));
    let colors: Vec<[u8; 4]> = positions
        .iter()
        .map(|p| {
            let c = (*p * 0.5 + 0.5).clamp(Vec3::ZERO, Vec3::ONE) * 255.0;
            [c.x as u8, c.y as u8, c.z as u8, 255]
        })
        .collect();
    let pts = RasterPoints {
        positions: &positions,
        normals: None,
        colors: Some(&colors),
    };
    let camera = Camera::looking_at(
        Vec3::new(1.2, 0.9, 2.6),
        Vec3::ZERO,
        Vec3::Y,
        Projection::Perspective {
            fov_y_degrees: 40.0,
        },
        Vec3::ZERO,
        1.0,
    );
    let gpu = gpu();
    let mesh = GpuMesh::upload_points(gpu.device(), &pts).unwrap();
    for (samples, gamma) in [(1, 1.0), (2, 2.2)] {
        let s = RenderSettings {
            edl: Some(Edl::default()),
            samples,
            gamma,
            background: Vec3::new(0.1, 0.1, 0.12),
            ..RenderSettings::plain(240, 180, camera)
        };
        let size = PointSize::Pixels(2.5);
        let cpu = render_points(&pts, &s, size).unwrap().0;
        let on_gpu = gpu
            .render_points(&mesh, &s, &Overlay::default(), size)
            .unwrap()
            .0;
        let (mean, _) = compare_covered(&rgb(&on_gpu), &rgb(&cpu), false);
        assert!(
            mean <= 2.0,
            "samples {samples}, gamma {gamma}: mean {mean:.3}/255"
        );
        // And the lighting is there: the same cloud without it differs.
        let plain = RenderSettings { edl: None, ..s };
        let off = render_points(&pts, &plain, size).unwrap().0;
        let (changed, _) = compare_covered(&rgb(&off), &rgb(&cpu), false);
        assert!(
            changed > 10.0,
            "edl changed the picture by only {changed:.3}/255"
        );
    }
}
