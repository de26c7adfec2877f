//! Wireframe edges, normal segments, light gizmos and handles, and the
//! lighting inspector, checked by hand.

use glam::{Mat4, Vec3};
use meshlight_shading::{Camera, Light, Material, Projection, SpecularModel, shade_unit};
use meshlight_viewer::{
    drag_in_view_plane, inspect, light_gizmo, light_handle, normal_segments, project_to_pixel,
    spot_aim_handle, wire_edges,
};

fn close(a: Vec3, b: Vec3, eps: f32) -> bool {
    (a - b).abs().max_element() <= eps
}

fn pairs(e: &[u32]) -> Vec<(u32, u32)> {
    e.chunks_exact(2).map(|p| (p[0], p[1])).collect()
}

#[test]
fn wire_edges_lists_each_edge_once_and_hides_polygon_diagonals() {
    // A quad 0-1-2-3 cut into two triangles, and a triangle 2-1-4 beside it.
    let idx = [0, 1, 2, 0, 2, 3, 2, 1, 4];
    let all = pairs(&wire_edges(&idx, None));
    assert_eq!(
        all,
        vec![(0, 1), (0, 2), (0, 3), (1, 2), (1, 4), (2, 3), (2, 4)]
    );
    // Triangles 0 and 1 come from polygon 0: their shared diagonal 0-2 goes.
    let src = [0, 0, 1];
    let poly = pairs(&wire_edges(&idx, Some(&src)));
    assert_eq!(poly, vec![(0, 1), (0, 3), (1, 2), (1, 4), (2, 3), (2, 4)]);
    // The same two triangles from different polygons keep the edge.
    let src = [0, 1, 2];
    assert_eq!(pairs(&wire_edges(&idx, Some(&src))), all);
    // Degenerate edges (a repeated index) are not lines.
    assert_eq!(pairs(&wire_edges(&[5, 5, 6], None)), vec![(5, 6)]);
}

#[test]
fn normal_segments_follow_the_model_transform_and_subsample() {
    let points: Vec<Vec3> = (0..10).map(|i| Vec3::new(i as f32, 0.0, 0.0)).collect();
    let normals = vec![Vec3::new(0.0, 2.0, 0.0); 10];
    // A non-uniform scale: normals go by the inverse transpose, then unit length.
    let model = Mat4::from_scale(Vec3::new(2.0, 1.0, 1.0));
    let (segs, stride) = normal_segments(&points, &normals, model, 0.5, 4, [1, 2, 3, 4]);
    assert_eq!(stride, 3);
    assert_eq!(segs.len(), 4); // points 0, 3, 6, 9
    assert!(close(segs[1].a, Vec3::new(6.0, 0.0, 0.0), 1e-6));
    assert!(close(segs[1].b - segs[1].a, Vec3::new(0.0, 0.5, 0.0), 1e-6));
    let (all, one) = normal_segments(&points, &normals, Mat4::IDENTITY, 1.0, 100, [0; 4]);
    assert_eq!((all.len(), one), (10, 1));
}

#[test]
fn handles_sit_where_the_light_is_or_comes_from() {
    let c = Vec3::new(1.0, 0.0, 0.0);
    let p = Light::point(Vec3::new(0.0, 2.0, 0.0));
    assert_eq!(light_handle(&p, c, 1.0), Vec3::new(0.0, 2.0, 0.0));
    let d = Light::directional(Vec3::new(0.0, -1.0, 0.0));
    // It travels down, so it comes from above the centre.
    assert!(close(
        light_handle(&d, c, 2.0),
        Vec3::new(1.0, 3.2, 0.0),
        1e-6
    ));
    let s = Light::spot(Vec3::ZERO, Vec3::new(0.0, 0.0, -3.0), 20.0, 2.0);
    assert!(close(
        spot_aim_handle(&s, 1.0).unwrap(),
        Vec3::new(0.0, 0.0, -0.5),
        1e-6
    ));
    assert!(spot_aim_handle(&p, 1.0).is_none());
    // The spot's gizmo: the cone's rim points make the cutoff angle with the axis.
    let g = light_gizmo(&s, c, 1.0, [255; 4]);
    let rim: Vec<_> = g.iter().filter(|seg| seg.a == Vec3::ZERO).collect();
    let axis = rim
        .iter()
        .find(|seg| seg.b.x.abs() < 1e-6 && seg.b.y.abs() < 1e-6)
        .unwrap();
    assert!(close(axis.b, Vec3::new(0.0, 0.0, -0.5), 1e-6));
    for seg in rim.iter().filter(|seg| seg.b != axis.b) {
        let angle = seg.b.normalize().dot(Vec3::NEG_Z).acos().to_degrees();
        assert!((angle - 20.0).abs() < 1e-3, "{angle}");
    }
    // A directional arrow ends at the sphere's rim, pointing along the light.
    let g = light_gizmo(&d, c, 1.0, [255; 4]);
    assert!(close(g[0].b, c + Vec3::new(0.0, 1.05, 0.0), 1e-6));
    assert!((g[0].b - g[0].a).normalize().dot(Vec3::NEG_Y) > 0.999);
}

#[test]
fn a_dragged_handle_stays_under_the_cursor_at_its_depth() {
    for projection in [
        Projection::Perspective {
            fov_y_degrees: 45.0,
        },
        Projection::Orthographic { height: 3.0 },
    ] {
        let cam = Camera::looking_at(
            Vec3::new(1.0, 2.0, 5.0),
            Vec3::ZERO,
            Vec3::Y,
            projection,
            Vec3::ZERO,
            1.0,
        );
        let anchor = Vec3::new(0.3, 0.4, 0.2);
        let moved = drag_in_view_plane(&cam, anchor, 61.5, 22.5, 200.0, 100.0);
        let (x, y) = project_to_pixel(&cam, moved, 200.0, 100.0);
        assert!(
            (x - 61.5).abs() < 1e-2 && (y - 22.5).abs() < 1e-2,
            "{x} {y}"
        );
        let axis = (cam.target - cam.eye).normalize();
        assert!(((moved - anchor).dot(axis)).abs() < 1e-4);
    }
}

#[test]
fn the_inspector_fills_in_the_equation() {
    // Orthographic view down -z: v = +z everywhere. A light travelling
    // along (0, -1, -1)/sqrt2 reaches the surface at 45 degrees.
    let cam = Camera::looking_at(
        Vec3::new(0.0, 0.0, 5.0),
        Vec3::ZERO,
        Vec3::Y,
        Projection::Orthographic { height: 2.0 },
        Vec3::ZERO,
        1.0,
    );
    let light = Light {
        ambient: Vec3::splat(0.5),
        ..Light::directional(Vec3::new(0.0, -1.0, -1.0))
    };
    let mat = Material {
        ambient: Vec3::splat(0.2),
        diffuse: Vec3::new(0.8, 0.4, 0.2),
        specular: Vec3::splat(0.5),
        shininess: 2.0,
    };
    let p = Vec3::new(0.1, 0.2, 0.0);
    let m = Vec3::Z;
    let i = inspect(
        p,
        m * 3.0,
        m,
        &cam,
        &[light],
        &mat,
        SpecularModel::Phong,
        true,
    );
    assert!(!i.back_face);
    assert!(close(i.v, Vec3::Z, 1e-6) && close(i.m, Vec3::Z, 1e-6));
    let l = &i.lights[0];
    let h2 = std::f32::consts::FRAC_1_SQRT_2;
    assert!(close(l.s.unwrap(), Vec3::new(0.0, h2, h2), 1e-6));
    assert!((l.s_dot_m - h2).abs() < 1e-6);
    // r = -s + 2 (s.m) m mirrors s about m.
    assert!(close(l.r, Vec3::new(0.0, -h2, h2), 1e-6));
    assert!((l.specular_cos - h2).abs() < 1e-6);
    assert!(close(l.terms.ambient, Vec3::splat(0.1), 1e-6));
    assert!(close(l.terms.diffuse, mat.diffuse * h2, 1e-6));
    assert!(close(l.terms.specular, Vec3::splat(0.5 * 0.5), 1e-6));
    let expect = shade_unit(&[light], p, i.m, i.v, &mat, SpecularModel::Phong);
    assert!(close(i.clamped, expect, 1e-6));
    // Blinn-Phong: h between s and v.
    let b = inspect(
        p,
        m,
        m,
        &cam,
        &[light],
        &mat,
        SpecularModel::BlinnPhong,
        true,
    );
    let h = (Vec3::new(0.0, h2, h2) + Vec3::Z).normalize();
    assert!(close(b.lights[0].h, h, 1e-6));
    assert!((b.lights[0].specular_cos - h.z).abs() < 1e-6);
    // Seen from behind: two-sided flips m; one-sided keeps it, and gets no direct light.
    let back = inspect(p, -m, -m, &cam, &[light], &mat, SpecularModel::Phong, true);
    assert!(back.back_face && close(back.m, Vec3::Z, 1e-6));
    let one = inspect(p, -m, -m, &cam, &[light], &mat, SpecularModel::Phong, false);
    assert!(close(one.m, -Vec3::Z, 1e-6));
    assert_eq!(one.lights[0].terms.diffuse, Vec3::ZERO);
    assert_eq!(one.lights[0].terms.specular, Vec3::ZERO);
}
