//! Rays, picking and the camera controls, checked against the camera and the
//! rasterizer.

use glam::{Mat4, Vec3};
use meshlight_raster::visibility;
use meshlight_shading::orbit_eye;
use meshlight_shading::{Camera, Projection};
use meshlight_viewer::{Orbit, OrbitMode, pick, pixel_ray, project_to_pixel, ray_triangle};

fn close(a: Vec3, b: Vec3, eps: f32) -> bool {
    (a - b).abs().max_element() <= eps
}

fn persp() -> Projection {
    Projection::Perspective {
        fov_y_degrees: 50.0,
    }
}

/// A bumpy closed sphere.
fn blob(stacks: u32, slices: u32) -> (Vec<Vec3>, Vec<u32>) {
    let mut p = Vec::new();
    for i in 0..=stacks {
        let th = std::f32::consts::PI * i as f32 / stacks as f32;
        for j in 0..slices {
            let ph = std::f32::consts::TAU * j as f32 / slices as f32;
            let r = 1.0 + 0.15 * (5.0 * th).sin() * (3.0 * ph).cos();
            p.push(r * Vec3::new(th.sin() * ph.sin(), th.cos(), th.sin() * ph.cos()));
        }
    }
    let mut idx = Vec::new();
    for i in 0..stacks {
        for j in 0..slices {
            let k = |a: u32, b: u32| a * slices + b % slices;
            idx.extend([
                k(i, j),
                k(i + 1, j),
                k(i + 1, j + 1),
                k(i, j),
                k(i + 1, j + 1),
                k(i, j + 1),
            ]);
        }
    }
    (p, idx)
}

#[test]
fn rays_go_through_their_pixels() {
    let cam = Camera::framing(Vec3::new(1.0, 2.0, 0.5), 2.0, persp(), 40.0, 25.0, 1.5);
    let (w, h) = (300.0, 200.0);
    let centre = pixel_ray(&cam, w / 2.0, h / 2.0, w, h);
    assert!(close(centre.dir, (cam.target - cam.eye).normalize(), 1e-5));
    for (x, y) in [(0.5, 0.5), (299.5, 0.5), (17.25, 180.5), (150.0, 3.0)] {
        let r = pixel_ray(&cam, x, y, w, h);
        for t in [0.5, 3.0, 9.0] {
            let (px, py) = project_to_pixel(&cam, r.at(t), w, h);
            assert!(
                (px - x).abs() < 1e-2 && (py - y).abs() < 1e-2,
                "({x}, {y}) at t {t}: ({px}, {py})"
            );
        }
    }
    let ortho = Camera::framing(
        Vec3::ZERO,
        1.0,
        Projection::Orthographic { height: 2.0 },
        0.0,
        0.0,
        1.0,
    );
    let a = pixel_ray(&ortho, 10.0, 10.0, 100.0, 100.0);
    let b = pixel_ray(&ortho, 90.0, 60.0, 100.0, 100.0);
    assert!(close(a.dir, b.dir, 1e-6), "orthographic rays are parallel");
}

#[test]
fn ray_triangle_hits_inside_and_misses_outside() {
    let (a, b, c) = (Vec3::ZERO, Vec3::X, Vec3::Y);
    let ray = |x: f32, y: f32| meshlight_viewer::Ray {
        origin: Vec3::new(x, y, 2.0),
        dir: Vec3::NEG_Z,
    };
    let (t, bary) = ray_triangle(&ray(0.25, 0.25), a, b, c).unwrap();
    assert!((t - 2.0).abs() < 1e-6);
    assert!(close(bary, Vec3::new(0.5, 0.25, 0.25), 1e-6));
    assert!(ray_triangle(&ray(0.8, 0.8), a, b, c).is_none());
    // Behind the origin.
    let back = meshlight_viewer::Ray {
        origin: Vec3::new(0.2, 0.2, -1.0),
        dir: Vec3::NEG_Z,
    };
    assert!(ray_triangle(&back, a, b, c).is_none());
}

#[test]
fn picking_names_the_triangle_the_rasterizer_shows() {
    let (p, idx) = blob(40, 80);
    let model = Mat4::from_scale_rotation_translation(
        Vec3::splat(0.7),
        glam::Quat::from_rotation_y(0.4),
        Vec3::new(0.1, -0.2, 0.0),
    );
    let cam = Camera::framing(Vec3::ZERO, 1.0, persp(), 30.0, 20.0, 1.0);
    let (w, h) = (64u32, 64u32);
    let vis = visibility(&p, &idx, cam.view_projection(1.0) * model, w, h, false);
    let (mut agree, mut drawn, mut presence) = (0, 0, 0);
    for y in (0..h).step_by(3) {
        for x in (0..w).step_by(3) {
            let ray = pixel_ray(&cam, x as f32 + 0.5, y as f32 + 0.5, w as f32, h as f32);
            let hit = pick(&ray, &p, &idx, model);
            let shown = vis.triangle_at(x, y);
            if shown.is_some() != hit.is_some() {
                // Only at the silhouette, where the centre grazes an edge.
                presence += 1;
                continue;
            }
            let (Some(t), Some(hit)) = (shown, hit) else {
                continue;
            };
            drawn += 1;
            if hit.triangle == t as usize {
                agree += 1;
            }
            // The hit point is where the pixel's ray meets that triangle.
            let (px, py) = project_to_pixel(&cam, hit.point, w as f32, h as f32);
            assert!((px - x as f32 - 0.5).abs() < 1e-2 && (py - y as f32 - 0.5).abs() < 1e-2);
        }
    }
    // Only pixel centres within a hair of an edge may go to the neighbour.
    assert!(drawn > 150, "{drawn}");
    assert!(agree * 100 >= drawn * 97, "{agree} of {drawn}");
    assert!(
        presence * 100 <= drawn * 3,
        "{presence} silhouette disagreements of {drawn}"
    );
}

#[test]
fn turntable_keeps_up_and_distance_and_comes_back() {
    let mut o = Orbit::from_angles(Vec3::new(0.5, 0.0, 0.0), 4.0, 30.0, 20.0);
    assert!(close(
        o.eye(),
        orbit_eye(Vec3::new(0.5, 0.0, 0.0), 4.0, 30.0, 20.0),
        1e-5
    ));
    let start = o.eye();
    // Dragging right moves the eye to the left, around +y.
    o.drag(25.0, 0.0);
    let (az, el) = o.angles();
    assert!(
        (az - 20.0).abs() < 1e-3 && (el - 20.0).abs() < 1e-3,
        "{az} {el}"
    );
    assert!(((o.eye() - o.target).length() - 4.0).abs() < 1e-5);
    assert!(o.up().dot(Vec3::Y) > 0.9 && o.up().dot(o.eye() - o.target).abs() < 1e-4);
    o.drag(-25.0, 0.0);
    assert!(close(o.eye(), start, 1e-4));
    // Elevation stops short of the pole.
    o.drag(0.0, 10_000.0);
    assert!(o.angles().1 <= 89.95);
    // A full turn of azimuth comes back.
    let mut o = Orbit::from_angles(Vec3::ZERO, 2.0, 0.0, 10.0);
    let start = o.eye();
    o.drag(360.0 / 0.4, 0.0);
    assert!(close(o.eye(), start, 1e-3));
}

#[test]
fn trackball_rotates_about_the_view_and_undoes() {
    let mut o = Orbit::from_angles(Vec3::ZERO, 3.0, 0.0, 0.0);
    o.mode = OrbitMode::Trackball;
    let start = (o.eye(), o.up());
    o.drag(40.0, 0.0);
    // The eye turned left about the view's up, by 16 degrees.
    let e = o.eye();
    assert!(e.x < 0.0 && (e.y).abs() < 1e-5);
    assert!((e.normalize().dot(Vec3::Z).acos().to_degrees() - 16.0).abs() < 1e-3);
    o.drag(-40.0, 0.0);
    assert!(close(o.eye(), start.0, 1e-4) && close(o.up(), start.1, 1e-4));
    // Dragging down tips the eye over the top.
    o.drag(0.0, 100.0);
    assert!(o.eye().y > 0.0);
    assert!((o.eye().length() - 3.0).abs() < 1e-4);
}

#[test]
fn zoom_keeps_the_point_under_the_cursor() {
    let (w, h) = (200.0, 150.0);
    for projection in [persp(), Projection::Orthographic { height: 3.0 }] {
        let mut o = Orbit::from_angles(Vec3::ZERO, 5.0, 35.0, 15.0);
        let cam = o.camera(projection, Vec3::ZERO, 1.5);
        let point = Vec3::new(0.6, 0.3, -0.2);
        let before = project_to_pixel(&cam, point, w, h);
        let p2 = o.zoom_towards(0.5, point, projection);
        let after = project_to_pixel(&o.camera(p2, Vec3::ZERO, 1.5), point, w, h);
        assert!(
            (before.0 - after.0).abs() < 1e-2 && (before.1 - after.1).abs() < 1e-2,
            "{projection:?}: {before:?} -> {after:?}"
        );
        // And something else did move (it is a zoom).
        let other = Vec3::new(-0.5, -0.4, 0.3);
        let b = project_to_pixel(&cam, other, w, h);
        let a = project_to_pixel(&o.camera(p2, Vec3::ZERO, 1.5), other, w, h);
        assert!((a.0 - b.0).abs() + (a.1 - b.1).abs() > 5.0);
    }
}

#[test]
fn pan_moves_the_target_plane_with_the_cursor() {
    let (w, h) = (320.0, 240.0);
    for projection in [persp(), Projection::Orthographic { height: 2.5 }] {
        let mut o = Orbit::from_angles(Vec3::new(0.2, 0.1, 0.0), 4.0, -20.0, 30.0);
        let target = o.target;
        let before = project_to_pixel(&o.camera(projection, Vec3::ZERO, 2.0), target, w, h);
        o.pan(30.0, -12.0, projection, h);
        let after = project_to_pixel(&o.camera(projection, Vec3::ZERO, 2.0), target, w, h);
        // The old target, at the target's depth, followed the drag.
        assert!(
            (after.0 - before.0 - 30.0).abs() < 1e-2,
            "{projection:?}: {before:?} {after:?}"
        );
        assert!(
            (after.1 - before.1 + 12.0).abs() < 1e-2,
            "{projection:?}: {before:?} {after:?}"
        );
    }
}

#[test]
fn double_click_centres_on_the_picked_point() {
    let (p, idx) = blob(20, 40);
    let mut o = Orbit::from_angles(Vec3::ZERO, 4.0, 10.0, 10.0);
    let cam = o.camera(persp(), Vec3::ZERO, 1.2);
    let ray = pixel_ray(&cam, 70.0, 40.0, 100.0, 100.0);
    let hit = pick(&ray, &p, &idx, Mat4::IDENTITY).expect("the blob is under the cursor");
    o.center_on(hit.point);
    let (x, y) = project_to_pixel(&o.camera(persp(), Vec3::ZERO, 1.2), hit.point, 100.0, 100.0);
    assert!((x - 50.0).abs() < 1e-2 && (y - 50.0).abs() < 1e-2);
}
