//! The density rule for splat sizes by value: `density_point_size` against
//! its closed form, and at 1920 x 1080 (where the 1-pixel clamp no longer
//! hides a wrong factor) the bunny's splats cover what its triangles cover.

use glam::{Mat4, Vec3};
use meshlight_pipeline::{Prepared, Timings, density_point_size, prepare, read_poly, render_frame};
use meshlight_raster::RenderSettings;
use meshlight_scene::{PrimitiveKind, Scene};
use meshlight_shading::{Camera, Projection};

fn bunny(primitive: PrimitiveKind, width: u32, height: u32) -> (Prepared, Scene) {
    let bytes = std::fs::read(meshlight_testkit::corpus("stanford/bun_zipper.ply")).unwrap();
    let (poly, _, _) = read_poly(&bytes, &meshlight_ply::ReadOptions::new()).unwrap();
    let mut scene = Scene::default();
    scene.render.primitive = primitive;
    scene.render.width = width;
    scene.render.height = height;
    let prepared = prepare(poly, &scene, &mut Timings::new()).unwrap();
    (prepared, scene)
}

/// Settings that see world point `at` from `distance` along +z, through a
/// 40-degree lens, the model scaled by `scale` about the origin.
fn seen_from(at: Vec3, distance: f32, scale: f32, w: u32, h: u32) -> RenderSettings {
    RenderSettings {
        model: Mat4::from_scale(Vec3::splat(scale)),
        ..RenderSettings::plain(
            w,
            h,
            Camera::looking_at(
                at + Vec3::new(0.0, 0.0, distance),
                at,
                Vec3::Y,
                Projection::Perspective {
                    fov_y_degrees: 40.0,
                },
                Vec3::ZERO,
                distance,
            ),
        )
    }
}

#[test]
fn the_density_size_is_twice_the_spacing_of_the_points_over_their_disc() {
    // The bounding sphere (radius R, here scaled by s) seen from d through
    // a lens of focal length f = (h / 2) / tan 20 pixels is a disc of radius
    // R s f / d pixels; N points spread over its area A are sqrt(A / N)
    // apart, and the rule's splats are twice that, clamped to [1, 32].
    let (p, _) = bunny(PrimitiveKind::Points, 1920, 1080);
    let n = p.tri.positions.len() as f32;
    let (r, c) = (p.sphere.radius, p.sphere.center);
    for (scale, distance, h) in [(10.0, 4.0, 1080), (10.0, 9.0, 1080), (3.0, 2.0, 480)] {
        let s = seen_from(c * scale, distance, scale, h * 16 / 9, h);
        let f = (h as f32 / 2.0) / 20f32.to_radians().tan();
        let disc = r * scale * f / distance;
        let want = (2.0 * (std::f32::consts::PI * disc * disc / n).sqrt()).clamp(1.0, 32.0);
        let got = density_point_size(&p, &s);
        assert!(
            (got - want).abs() < 1e-3 * want,
            "scale {scale}, distance {distance}, {h} rows: {got} px, not {want}"
        );
        assert!(want > 1.5, "the clamp must not decide it: {want}");
    }
    // A disc too small for its points: the 1-pixel floor; a few points on
    // a big disc: the 32-pixel ceiling.
    let far = seen_from(c * 10.0, 1000.0, 10.0, 320, 180);
    assert_eq!(density_point_size(&p, &far), 1.0);
    let mut few = p.clone();
    few.tri.positions.truncate(10);
    let near = seen_from(c * 10.0, 3.0, 10.0, 1920, 1080);
    assert_eq!(density_point_size(&few, &near), 32.0);
}

#[test]
fn at_1080p_the_bunnys_splats_cover_what_its_triangles_cover() {
    // Measured: 1.034 of the triangles' pixels (with the rule's factor of
    // 2 dropped, 0.822: holes between the splats).
    let drawn = |primitive| {
        let (mut p, scene) = bunny(primitive, 1920, 1080);
        // Framed as the triangles are (points are framed by a robust
        // sphere, a little tighter): the same picture, splats or triangles.
        p.sphere = p.bounds;
        let (img, _) = render_frame(&p, &scene, 0.0).unwrap();
        let bg = img.rgba[..3].to_vec();
        img.rgba
            .chunks_exact(4)
            .filter(|px| px[..3] != bg[..])
            .count() as f64
    };
    let (tri, pts) = (
        drawn(PrimitiveKind::Triangles),
        drawn(PrimitiveKind::Points),
    );
    let ratio = pts / tri;
    assert!(
        (0.97..1.12).contains(&ratio),
        "splats cover {ratio:.3} of the triangles' pixels"
    );
}

/// A scan with a few strays far away (issue 37): framed by the smallest
/// sphere around the median that holds 99.5% of the points, so the scan
/// fills the view as it would alone; the depth range still takes in every
/// point, so the strays are drawn (not clipped).
#[test]
fn a_cloud_is_framed_by_its_points_not_by_its_strays() {
    use std::fmt::Write as _;
    let mut pts: Vec<Vec3> = meshlight_testkit::ball_cloud(10_000, 7)
        .into_iter()
        .map(|p| p + Vec3::splat(5.0))
        .collect();
    // 30 strays (0.3%) a thousand units out.
    for k in 0..30 {
        let a = k as f32 * 0.7;
        pts.push(Vec3::new(a.cos(), a.sin(), -0.3) * 1000.0);
    }
    let mut text = format!(
        "ply\nformat ascii 1.0\nelement vertex {}\nproperty float x\nproperty float y\nproperty float z\nproperty uchar red\nproperty uchar green\nproperty uchar blue\nend_header\n",
        pts.len()
    );
    for p in &pts {
        let _ = writeln!(text, "{} {} {} 250 250 250", p.x, p.y, p.z);
    }
    let (poly, _, _) = read_poly(text.as_bytes(), &meshlight_ply::ReadOptions::new()).unwrap();
    let mut scene = Scene::default();
    scene.render.width = 200;
    scene.render.height = 150;
    let p = prepare(poly, &scene, &mut Timings::new()).unwrap();
    // The robust sphere: about the ball (median near its centre; the
    // 99.5% radius just under 1), and the whole bound out to the strays.
    assert!(
        p.sphere.center.distance(Vec3::splat(5.0)) < 0.1,
        "{:?}",
        p.sphere
    );
    assert!((0.95..1.05).contains(&p.sphere.radius), "{:?}", p.sphere);
    assert!(p.bounds.radius > 900.0, "{:?}", p.bounds);
    let s = meshlight_pipeline::frame_settings(&p, &scene, 0.0);
    let view = s.camera.view() * s.model;
    let ahead = p.tri.positions[10_000..]
        .iter()
        .filter(|q| -view.transform_point3(**q).z > 100.0)
        .count();
    assert!(ahead > 0, "no stray in front of the eye to check");
    for q in &p.tri.positions {
        // (A stray behind the eye is out of sight whatever the range.)
        let depth = -view.transform_point3(*q).z;
        assert!(
            depth <= 0.0 || (depth >= s.camera.near && depth <= s.camera.far),
            "{q}: depth {depth} outside {}..{}",
            s.camera.near,
            s.camera.far
        );
    }
    // The ball fills the view: a sphere framed whole covers about
    // pi/4 * (150/200) of it at this aspect; a third is plenty to tell it
    // from the speck the strays' bound made of it.
    let (img, _) = render_frame(&p, &scene, 0.0).unwrap();
    let bg = img.rgba[..3].to_vec();
    let covered = img
        .rgba
        .chunks_exact(4)
        .filter(|px| px[..3] != bg[..])
        .count();
    let share = covered as f64 / f64::from(200 * 150);
    assert!(share > 0.3, "the scan covers {share:.3} of the view");
}
