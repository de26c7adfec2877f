//! The equation, term by term, against values worked out by hand.

use meshlight_shading::{
    Attenuation, Camera, Light, LightKind, Material, Projection, Space, SpecularModel, Vec3,
    light_terms, orbit_eye, shade, shade_terms, shade_unit_visible,
};

fn close(a: Vec3, b: Vec3, eps: f32) -> bool {
    (a - b).abs().max_element() <= eps
}

fn mat() -> Material {
    Material {
        ambient: Vec3::new(0.1, 0.2, 0.3),
        diffuse: Vec3::new(0.5, 0.6, 0.7),
        specular: Vec3::new(0.4, 0.4, 0.4),
        shininess: 10.0,
    }
}

#[test]
fn lambert_is_the_cosine_of_the_source_angle() {
    // Light travelling down -z at 60 degrees from the normal +z.
    let dir = -Vec3::new(60f32.to_radians().sin(), 0.0, 60f32.to_radians().cos());
    let light = Light {
        intensity: Vec3::new(1.0, 0.5, 0.25),
        ambient: Vec3::splat(0.5),
        ..Light::directional(dir)
    };
    let t = light_terms(
        &light,
        Vec3::ZERO,
        Vec3::Z,
        Vec3::Z,
        &mat(),
        SpecularModel::Phong,
    );
    assert!(close(t.ambient, Vec3::new(0.05, 0.1, 0.15), 1e-6));
    assert!(close(
        t.diffuse,
        Vec3::new(0.5 * 0.5, 0.5 * 0.6 * 0.5, 0.25 * 0.7 * 0.5),
        1e-6
    ));
}

#[test]
fn phong_and_blinn_phong_follow_their_vectors() {
    // s at 30 degrees from m in the xz plane, v at -30 degrees: the mirror
    // direction r equals v, so (r.v) = 1; h is m, so (h.m) = 1.
    let a = 30f32.to_radians();
    let s = Vec3::new(a.sin(), 0.0, a.cos());
    let v = Vec3::new(-a.sin(), 0.0, a.cos());
    let light = Light::directional(-s);
    for model in [SpecularModel::Phong, SpecularModel::BlinnPhong] {
        let t = light_terms(&light, Vec3::ZERO, Vec3::Z, v, &mat(), model);
        assert!(
            close(t.specular, Vec3::splat(0.4), 1e-5),
            "{model:?}: {}",
            t.specular
        );
    }
    // v straight up: r is 30 degrees from v for Phong; h is 15 degrees from m for Blinn.
    let t = light_terms(
        &light,
        Vec3::ZERO,
        Vec3::Z,
        Vec3::Z,
        &mat(),
        SpecularModel::Phong,
    );
    assert!(close(
        t.specular,
        Vec3::splat(0.4 * a.cos().powf(10.0)),
        1e-6
    ));
    let t = light_terms(
        &light,
        Vec3::ZERO,
        Vec3::Z,
        Vec3::Z,
        &mat(),
        SpecularModel::BlinnPhong,
    );
    let cos15 = 15f32.to_radians().cos();
    assert!(close(t.specular, Vec3::splat(0.4 * cos15.powf(10.0)), 1e-6));
}

/// A material whose specular term is easy to follow by hand: ρ_sp = 0.5,
/// no ambient.
fn shiny(shininess: f32) -> Material {
    Material {
        ambient: Vec3::ZERO,
        diffuse: Vec3::splat(0.5),
        specular: Vec3::splat(0.5),
        shininess,
    }
}

/// `degrees` from +z in the xz plane, towards +x.
fn tilted(degrees: f32) -> Vec3 {
    let a = degrees.to_radians();
    Vec3::new(a.sin(), 0.0, a.cos())
}

#[test]
fn no_specular_from_behind_the_surface() {
    // Blinn-Phong: s is 100 degrees from m (the light is below the surface)
    // and v = m. Then s.m = cos 100 < 0, so the light does not reach the
    // surface and the specular term must be 0, although h = (s + v)/|s + v|
    // lies 50 degrees from m with h.m = cos 50 > 0: dropping the s.m > 0
    // guard gives 0.5 * cos 50 = 0.321 at f = 1.
    let s = tilted(100.0);
    let light = Light::directional(-s);
    let t = light_terms(
        &light,
        Vec3::ZERO,
        Vec3::Z,
        Vec3::Z,
        &shiny(1.0),
        SpecularModel::BlinnPhong,
    );
    assert_eq!(t.diffuse, Vec3::ZERO);
    assert_eq!(t.specular, Vec3::ZERO);
    // Phong with the same light, the viewer on the mirror side: r.v > 0 but
    // s.m < 0, so again nothing.
    let t = light_terms(
        &light,
        Vec3::ZERO,
        Vec3::Z,
        tilted(-80.0),
        &shiny(1.0),
        SpecularModel::Phong,
    );
    assert_eq!(t.diffuse, Vec3::ZERO);
    assert_eq!(t.specular, Vec3::ZERO);
}

#[test]
fn phong_specular_is_zero_when_r_points_away_from_v() {
    // s and v both 85 degrees from m on the same side: s.m = cos 85 > 0, so
    // the light reaches the surface and the diffuse term is 0.5 cos 85; but
    // r = 2(s.m)m - s is 85 degrees on the other side, 170 degrees from v,
    // so r.v = cos 170 < 0 and the lecture's max(0, .) makes the specular
    // term 0. Without the clamp an even exponent gives
    // 0.5 * cos(170)^32 = 0.306.
    let s = tilted(85.0);
    let light = Light::directional(-s);
    let t = light_terms(
        &light,
        Vec3::ZERO,
        Vec3::Z,
        s,
        &shiny(32.0),
        SpecularModel::Phong,
    );
    let diffuse = 0.5 * 85f32.to_radians().cos();
    assert!(
        close(t.diffuse, Vec3::splat(diffuse), 1e-6),
        "{}",
        t.diffuse
    );
    assert_eq!(t.specular, Vec3::ZERO);
    // The whole sum is the diffuse term alone.
    let sum = shade(
        &[light],
        Vec3::ZERO,
        Vec3::Z,
        s,
        &shiny(32.0),
        SpecularModel::Phong,
    );
    assert!(close(sum, Vec3::splat(diffuse), 1e-6), "{sum}");
}

#[test]
fn spot_cone_and_falloff() {
    let light = Light {
        ambient: Vec3::splat(0.2),
        ..Light::spot(Vec3::new(0.0, 0.0, 1.0), Vec3::NEG_Z, 30.0, 4.0)
    };
    let m = Vec3::Z;
    let at = |x: f32| {
        light_terms(
            &light,
            Vec3::new(x, 0.0, 0.0),
            m,
            m,
            &mat(),
            SpecularModel::Phong,
        )
    };
    // On the axis: full intensity, s.m = 1.
    assert!(close(at(0.0).diffuse, mat().diffuse, 1e-6));
    // At 20 degrees off the axis: cos(beta)^4 * (s.m), s.m = cos(beta) too.
    let b = 20f32.to_radians();
    let t = at(b.tan());
    assert!(close(t.diffuse, mat().diffuse * b.cos().powi(5), 1e-5));
    // At 40 degrees: outside, only the ambient term.
    let t = at(40f32.to_radians().tan());
    assert_eq!(t.diffuse, Vec3::ZERO);
    assert_eq!(t.specular, Vec3::ZERO);
    assert!(close(t.ambient, 0.2 * mat().ambient, 1e-7));
    // Across the edge.
    assert!(at(29.9f32.to_radians().tan()).diffuse.x > 0.0);
    assert_eq!(at(30.1f32.to_radians().tan()).diffuse, Vec3::ZERO);
}

#[test]
fn attenuation_divides_the_source_intensity() {
    let light = Light {
        attenuation: Attenuation {
            constant: 1.0,
            linear: 0.5,
            quadratic: 0.25,
        },
        ambient: Vec3::splat(1.0),
        ..Light::point(Vec3::new(0.0, 0.0, 2.0))
    };
    let t = light_terms(
        &light,
        Vec3::ZERO,
        Vec3::Z,
        Vec3::Z,
        &mat(),
        SpecularModel::Phong,
    );
    // d = 2: 1 / (1 + 1 + 1) = 1/3; the ambient term is not attenuated.
    assert!(close(t.diffuse, mat().diffuse / 3.0, 1e-6));
    assert!(close(t.ambient, mat().ambient, 1e-7));
}

#[test]
fn lights_sum_and_clamp() {
    let red = Light {
        intensity: Vec3::new(1.0, 0.0, 0.0),
        ..Light::directional(Vec3::NEG_Z)
    };
    let blue = Light {
        intensity: Vec3::new(0.0, 0.0, 1.0),
        ..Light::directional(Vec3::NEG_Z)
    };
    let m = Material {
        specular: Vec3::ZERO,
        ..mat()
    };
    let c = shade(
        &[red, blue],
        Vec3::ZERO,
        Vec3::Z,
        Vec3::Z,
        &m,
        SpecularModel::Phong,
    );
    assert!(close(c, Vec3::new(0.5, 0.0, 0.7), 1e-6));
    let bright = Light {
        intensity: Vec3::splat(10.0),
        ..red
    };
    let c = shade(
        &[bright],
        Vec3::ZERO,
        Vec3::Z,
        Vec3::Z,
        &mat(),
        SpecularModel::Phong,
    );
    assert_eq!(c, Vec3::ONE);
    let terms = shade_terms(
        &[red, blue],
        Vec3::ZERO,
        Vec3::Z,
        Vec3::Z,
        &m,
        SpecularModel::Phong,
    );
    assert_eq!(terms.len(), 2);
    assert!(close(
        terms[0].sum() + terms[1].sum(),
        c.min(Vec3::new(0.5, 0.0, 0.7)),
        1e-6
    ));
}

#[test]
fn zero_vectors_never_give_nan() {
    let lights = [
        Light::point(Vec3::ZERO),                        // at the point itself
        Light::spot(Vec3::ZERO, Vec3::NEG_Z, 30.0, 2.0), // likewise
        Light::directional(Vec3::ZERO),                  // no direction
        Light::spot(Vec3::Z, Vec3::ZERO, 30.0, 2.0),     // no axis
        Light::directional(Vec3::NEG_Z),
    ];
    for model in [SpecularModel::Phong, SpecularModel::BlinnPhong] {
        // v = -s: s + v = 0.
        let c = shade(&lights, Vec3::ZERO, Vec3::Z, -Vec3::Z, &mat(), model);
        assert!(c.is_finite(), "{c}");
        // Zero normal and zero view vector.
        let c = shade(&lights, Vec3::ZERO, Vec3::ZERO, Vec3::ZERO, &mat(), model);
        assert!(c.is_finite(), "{c}");
    }
}

#[test]
fn vertex_colours_replace_ambient_and_diffuse() {
    let m = mat().with_color(Vec3::new(1.0, 0.0, 0.5));
    assert_eq!(m.ambient, Vec3::new(1.0, 0.0, 0.5));
    assert_eq!(m.diffuse, Vec3::new(1.0, 0.0, 0.5));
    assert_eq!(m.specular, mat().specular);
}

#[test]
fn camera_lights_follow_the_camera() {
    let eye = orbit_eye(Vec3::ZERO, 5.0, 90.0, 0.0);
    assert!(close(eye, Vec3::new(5.0, 0.0, 0.0), 1e-5));
    let cam = Camera::looking_at(
        eye,
        Vec3::ZERO,
        Vec3::Y,
        Projection::Perspective {
            fov_y_degrees: 45.0,
        },
        Vec3::ZERO,
        1.0,
    );
    let head = Light {
        space: Space::Camera,
        ..Light::spot(Vec3::ZERO, Vec3::NEG_Z, 20.0, 1.0)
    };
    let w = head.to_world(cam.view().inverse());
    let LightKind::Spot {
        position,
        direction,
        ..
    } = w.kind
    else {
        panic!("kind changed")
    };
    assert!(close(position, eye, 1e-5));
    assert!(close(direction, Vec3::NEG_X, 1e-5));
    assert_eq!(w.space, Space::World);
}

#[test]
fn framing_fills_the_view_with_the_sphere() {
    for aspect in [0.5f32, 1.0, 2.0] {
        let cam = Camera::framing(
            Vec3::new(1.0, 2.0, 3.0),
            2.0,
            Projection::Perspective {
                fov_y_degrees: 40.0,
            },
            30.0,
            20.0,
            aspect,
        );
        let vp = cam.view_projection(aspect);
        // The sphere's silhouette touches the nearer pair of sides: sample many
        // directions and find the widest extent in NDC.
        let center = Vec3::new(1.0, 2.0, 3.0);
        let (mut mx, mut my) = (0f32, 0f32);
        let view = cam.view();
        let inv = view.inverse();
        for k in 0..3600 {
            let t = k as f32 / 3600.0 * std::f32::consts::TAU;
            // Tangent points: for a sphere seen from the eye, the silhouette
            // circle; approximate by points on the sphere perpendicular-ish.
            let d = inv.transform_vector3(Vec3::new(t.cos(), t.sin(), 0.0));
            for s in 0..200 {
                let u = s as f32 / 200.0 * std::f32::consts::PI;
                let back = (cam.eye - center).normalize();
                let p = center + 2.0 * (d * u.sin() + back * u.cos());
                let c = vp.project_point3(p);
                mx = mx.max(c.x.abs());
                my = my.max(c.y.abs());
            }
        }
        let fill = mx.max(my);
        assert!((fill - 1.0).abs() < 2e-3, "aspect {aspect}: {mx} {my}");
        assert!(mx <= 1.0 + 2e-3 && my <= 1.0 + 2e-3);
        // Depth range encloses the sphere.
        let near = vp.project_point3(center + 2.0 * (cam.eye - center).normalize());
        let far = vp.project_point3(center - 2.0 * (cam.eye - center).normalize());
        assert!(near.z >= 0.0 && far.z <= 1.0, "{} {}", near.z, far.z);
    }
}

#[test]
fn orthographic_view_vector_is_constant() {
    let cam = Camera::framing(
        Vec3::ZERO,
        1.0,
        Projection::Orthographic { height: 2.0 },
        0.0,
        0.0,
        1.0,
    );
    assert!(close(
        cam.view_vector(Vec3::new(0.3, -0.2, 0.9)),
        Vec3::Z,
        1e-6
    ));
    let vp = cam.view_projection(1.0);
    let top = vp.project_point3(Vec3::Y);
    assert!((top.y - 1.0).abs() < 1e-5, "{top}");
    let near = vp.project_point3(Vec3::Z);
    let far = vp.project_point3(-Vec3::Z);
    assert!(near.z >= 0.0 && far.z <= 1.0 && near.z < far.z);
}

#[test]
fn whole_exponents_match_powf() {
    use meshlight_shading::pow_exponent;
    for f in [0.0f32, 1.0, 2.0, 7.0, 32.0, 128.0, 1000.0, 12.5, 0.3] {
        for k in 0..=100 {
            let x = k as f32 / 100.0;
            let (a, b) = (pow_exponent(x, f), x.powf(f));
            // Far below one 8-bit step (1/255) in absolute terms.
            assert!((a - b).abs() <= 1e-7 + 1e-4 * b, "{x}^{f}: {a} vs {b}");
        }
    }
}

#[test]
fn a_shadowed_light_keeps_only_its_ambient_term() {
    // One directional light straight onto a surface, seen from above:
    // ambient 0.2 ρ_a, diffuse 0.8 ρ_d (s·m = 1), Blinn-Phong specular 0.5
    // ρ_sp (h = m). In full shadow only the ambient term is left; half seen,
    // the direct part halves; a light past the list is fully seen.
    let light = Light {
        ambient: Vec3::splat(0.2),
        intensity: Vec3::splat(0.8),
        ..Light::directional(Vec3::NEG_Y)
    };
    let material = Material {
        ambient: Vec3::new(0.5, 0.25, 1.0),
        diffuse: Vec3::new(0.5, 0.5, 0.25),
        specular: Vec3::splat(0.25),
        shininess: 10.0,
    };
    let (p, m, v) = (Vec3::ZERO, Vec3::Y, Vec3::Y);
    let model = SpecularModel::BlinnPhong;
    let ambient = Vec3::new(0.1, 0.05, 0.2);
    let direct = Vec3::new(0.4, 0.4, 0.2) + Vec3::splat(0.2);
    let at = |seen: &[f32]| shade_unit_visible(&[light], seen, p, m, v, &material, model);
    assert_eq!(at(&[0.0]), ambient);
    assert!((at(&[0.5]) - (ambient + 0.5 * direct)).abs().max_element() < 1e-6);
    assert!((at(&[]) - (ambient + direct)).abs().max_element() < 1e-6);
    assert_eq!(at(&[1.0]), at(&[]));
    let t = light_terms(&light, p, m, v, &material, model).seen(0.0);
    assert_eq!(
        (t.ambient, t.diffuse, t.specular),
        (ambient, Vec3::ZERO, Vec3::ZERO)
    );
}
