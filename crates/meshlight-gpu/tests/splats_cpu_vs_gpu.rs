//! 3D Gaussian splats on the GPU against meshlight_splat's CPU renderer
//! (itself tested against a plain transcription of the reference forward
//! pass): a still view matches it, mean 2/255 or less, perspective and
//! orthographic, with SH degree 3, supersampled too. The order matters:
//! drawn far to near, the same splats give another image.
//!
//! Needs a wgpu adapter (CI installs Mesa's lavapipe); fails without one.

use glam::{Quat, Vec3};
use meshlight_gpu::{GpuRenderer, GpuSplats};
use meshlight_shading::{Camera, Projection};
use meshlight_splat::{Gaussians, Projection2, depth_order};
use meshlight_testkit::{mean_abs_diff, uniform};

fn gpu() -> GpuRenderer {
    GpuRenderer::new().expect("a wgpu adapter (CI installs Mesa's lavapipe)")
}

/// `n` random splats of SH degree 3 in a box about the origin.
fn scene(n: usize, seed: u64) -> Gaussians {
    let mut next = uniform(seed);
    let mut r = move || next() as f32;
    let mut g = Gaussians {
        sh_degree: 3,
        sh: (0..48).map(|_| Vec::with_capacity(n)).collect(),
        ..Gaussians::default()
    };
    for _ in 0..n {
        let mut s = || 2.0 * r() - 1.0;
        g.means.push(Vec3::new(1.2 * s(), 0.9 * s(), s()));
        let size = 0.01 + 0.08 * s().abs();
        g.scales
            .push(Vec3::new(s().abs() + 0.3, s().abs() + 0.3, s().abs() + 0.3) * size);
        g.rotations
            .push(Quat::from_xyzw(s(), s(), s(), s() + 1e-3).normalize());
        g.opacities.push(0.05 + 0.9 * s().abs());
        for (c, col) in g.sh.iter_mut().enumerate() {
            col.push(if c % 16 == 0 { 1.5 * s() } else { 0.3 * s() });
        }
    }
    g
}

fn camera(projection: Projection) -> Camera {
    Camera::looking_at(
        Vec3::new(0.5, 0.8, 4.0),
        Vec3::ZERO,
        Vec3::Y,
        projection,
        Vec3::ZERO,
        2.0,
    )
}

/// The CPU image, resolved as the pipeline resolves it (averaged, clamped,
/// rounded), RGB.
fn cpu(g: &Gaussians, cam: &Camera, (w, h): (u32, u32), s: u32, bg: Vec3) -> Vec<u8> {
    let (img, _) = meshlight_splat::render(g, cam, w * s, h * s, bg);
    let mut out = Vec::with_capacity((w * h * 3) as usize);
    for y in 0..h {
        for x in 0..w {
            let mut acc = Vec3::ZERO;
            for sy in 0..s {
                for sx in 0..s {
                    acc += img.rgb[((y * s + sy) * w * s + x * s + sx) as usize];
                }
            }
            let c = acc / (s * s) as f32;
            out.extend(
                c.to_array()
                    .map(|v| (v.clamp(0.0, 1.0) * 255.0).round() as u8),
            );
        }
    }
    out
}

fn rgb(rgba: &[u8]) -> Vec<u8> {
    rgba.chunks_exact(4)
        .flat_map(|p| [p[0], p[1], p[2]])
        .collect()
}

fn on_gpu(
    r: &GpuRenderer,
    g: &Gaussians,
    cam: &Camera,
    size: (u32, u32),
    s: u32,
    bg: Vec3,
    reversed: bool,
) -> Vec<u8> {
    let mut splats = GpuSplats::upload(r.device(), g).unwrap();
    let mut order = depth_order(g, &Projection2::new(cam, size.0 * s, size.1 * s));
    if reversed {
        order.reverse();
    }
    splats.set_order(r.queue(), &order);
    rgb(&r.render_splats(&splats, cam, size, s, bg).unwrap().0.rgba)
}

#[test]
fn a_still_view_matches_the_cpu_image() {
    let r = gpu();
    let g = scene(4000, 11);
    let bg = Vec3::new(0.1, 0.15, 0.2);
    let size = (160, 120);
    for (name, projection, s) in [
        (
            "perspective",
            Projection::Perspective {
                fov_y_degrees: 40.0,
            },
            1,
        ),
        ("orthographic", Projection::Orthographic { height: 2.6 }, 1),
        (
            "perspective, 2x2 samples",
            Projection::Perspective {
                fov_y_degrees: 40.0,
            },
            2,
        ),
    ] {
        let cam = camera(projection);
        let want = cpu(&g, &cam, size, s, bg);
        let got = on_gpu(&r, &g, &cam, size, s, bg, false);
        let mean = mean_abs_diff(&want, &got);
        let max = meshlight_testkit::max_abs_diff(&want, &got);
        eprintln!("{name}: mean {mean:.3}/255, max {max}/255");
        assert!(mean <= 2.0, "{name}: mean {mean:.3}/255");
        // No pixel far off either (half floats accumulate; 3/255 measured):
        // a splat of the wrong size or colour shows here first.
        assert!(max <= 8, "{name}: max {max}/255");
        // Something is drawn: far from the background alone.
        let flat: Vec<u8> = (0..size.0 * size.1)
            .flat_map(|_| (bg * 255.0).round().to_array().map(|v| v as u8))
            .collect();
        assert!(mean_abs_diff(&flat, &want) > 10.0, "{name}: an empty image");
        if s == 1 {
            // Far to near is another image: the order is what the test sees.
            let wrong = on_gpu(&r, &g, &cam, size, s, bg, true);
            assert!(
                mean_abs_diff(&want, &wrong) > 3.0 * mean.max(1.0),
                "{name}: reversed order {:.3}, sorted {mean:.3}",
                mean_abs_diff(&want, &wrong)
            );
        }
    }
}

#[test]
fn a_splat_behind_the_camera_or_left_out_of_the_order_is_not_drawn() {
    let r = gpu();
    let g = scene(300, 5);
    let cam = camera(Projection::Perspective {
        fov_y_degrees: 40.0,
    });
    let bg = Vec3::splat(0.5);
    let mut splats = GpuSplats::upload(r.device(), &g).unwrap();
    splats.set_order(r.queue(), &[]);
    let (img, _) = r.render_splats(&splats, &cam, (64, 48), 1, bg).unwrap();
    assert!(img.rgba.chunks_exact(4).all(|p| p == [128, 128, 128, 255]));
    // Behind the camera: looking the other way, nothing is in the order.
    let away = Camera::looking_at(
        Vec3::new(0.0, 0.0, 4.0),
        Vec3::new(0.0, 0.0, 8.0),
        Vec3::Y,
        Projection::Perspective {
            fov_y_degrees: 40.0,
        },
        Vec3::ZERO,
        2.0,
    );
    assert!(depth_order(&g, &Projection2::new(&away, 64, 48)).is_empty());
}
