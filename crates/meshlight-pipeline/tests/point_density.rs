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
        let (p, scene) = bunny(primitive, 1920, 1080);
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
