//! The batch shader gives, lane by lane, exactly what the scalar equation
//! gives: the same bits for every kind of light, both specular models, whole
//! and fractional exponents, vertex colours, both projections, zero and
//! unnormalised normals, and points on top of a light.

use glam::Vec3;
use meshlight_shading::{
    Attenuation, BATCH, Batch, BatchShader, Camera, Light, LightKind, Material, Projection,
    SpecularModel, shade_unit_visible,
};

/// A small deterministic generator (xorshift), so failures reproduce.
struct Rng(u64);

impl Rng {
    fn next(&mut self) -> f32 {
        self.0 ^= self.0 << 13;
        self.0 ^= self.0 >> 7;
        self.0 ^= self.0 << 17;
        (self.0 >> 40) as f32 / (1u64 << 24) as f32
    }

    fn range(&mut self, lo: f32, hi: f32) -> f32 {
        lo + (hi - lo) * self.next()
    }

    fn vec(&mut self, r: f32) -> Vec3 {
        Vec3::new(self.range(-r, r), self.range(-r, r), self.range(-r, r))
    }
}

fn lights(rng: &mut Rng, spot_exponent: f32) -> Vec<Light> {
    let mut key = Light::directional(Vec3::new(0.45, -0.55, -0.7).normalize());
    key.intensity = Vec3::new(0.85, 0.8, 0.9);
    key.ambient = Vec3::splat(0.25);
    // Not unit length: normalised per point in the scalar code.
    let fill = Light::directional(Vec3::new(-1.4, 0.4, -1.2));
    let zero = Light::directional(Vec3::ZERO);
    let mut point = Light::point(rng.vec(2.0));
    point.attenuation = Attenuation {
        constant: 1.0,
        linear: 0.3,
        quadratic: 0.2,
    };
    point.ambient = Vec3::new(0.05, 0.02, 0.0);
    let mut spot = Light::spot(
        Vec3::new(0.0, 0.0, 3.0),
        Vec3::new(0.1, 0.0, -1.0),
        25.0,
        spot_exponent,
    );
    spot.intensity = Vec3::new(1.0, 0.6, 0.3);
    let wide_spot = Light::spot(Vec3::new(0.0, 2.0, 0.0), Vec3::NEG_Y, 80.0, 0.0);
    let no_axis = Light::spot(Vec3::ONE, Vec3::ZERO, 30.0, 2.0);
    vec![key, fill, zero, point, spot, wide_spot, no_axis]
}

fn point_light_position(l: &Light) -> Vec3 {
    match l.kind {
        LightKind::Point { position } => position,
        _ => panic!("not a point light"),
    }
}

fn check(seed: u64, model: SpecularModel, shininess: f32, projection: Projection, colors: bool) {
    let mut rng = Rng(seed);
    let spot_exponent = if seed.is_multiple_of(2) { 8.0 } else { 3.7 };
    let lights = lights(&mut rng, spot_exponent);
    let material = Material {
        ambient: Vec3::new(0.2, 0.1, 0.3),
        diffuse: Vec3::new(0.8, 0.7, 0.6),
        specular: Vec3::new(0.5, 0.6, 0.4),
        shininess,
    };
    let camera = Camera::framing(Vec3::ZERO, 1.0, projection, 30.0, 20.0, 1.5);
    let shader = BatchShader::new(&lights, &material, model, &camera, colors);
    let back = camera.backward();
    let mut batch = Batch::default();
    // Every third seed with shadows: each light but the last seen by a
    // fraction (0, 1 and values between); the last is past the list.
    let shadows = seed.is_multiple_of(3);
    if shadows {
        batch.visible = vec![[1.0; BATCH]; lights.len() - 1];
        for (k, vis) in batch.visible.iter_mut().enumerate() {
            for (i, v) in vis.iter_mut().enumerate() {
                *v = match (i + k) % 4 {
                    0 => 0.0,
                    1 => 1.0,
                    _ => rng.next(),
                };
            }
        }
    }
    // A batch that is not a whole number of lanes, then a full one.
    for len in [BATCH - 3, BATCH] {
        batch.len = 0;
        let mut inputs = Vec::new();
        for i in 0..len {
            let p = match i {
                0 => camera.eye,                       // at the eye
                1 => point_light_position(&lights[3]), // on the point light
                _ => rng.vec(1.2),
            };
            let n = match i {
                2 => Vec3::ZERO,
                _ => rng.vec(3.0),
            };
            let c = Vec3::new(rng.next(), rng.next(), rng.next());
            assert!(batch.push(p, n, c));
            inputs.push((p, n, c));
        }
        assert!(
            !Batch {
                len: BATCH,
                ..batch.clone()
            }
            .push(Vec3::ZERO, Vec3::ZERO, Vec3::ZERO)
        );
        shader.shade(&mut batch);
        for (i, &(p, n, c)) in inputs.iter().enumerate() {
            let m = if colors {
                material.with_color(c)
            } else {
                material
            };
            let seen: Vec<f32> = batch.visible.iter().map(|v| v[i]).collect();
            let want = shade_unit_visible(
                &lights,
                &seen,
                p,
                n.normalize_or_zero(),
                camera.view_vector_with(p, back),
                &m,
                model,
            );
            let got = batch.result(i);
            assert!(
                got == want,
                "seed {seed} {model:?} f {shininess} {projection:?} colors {colors} shadows {shadows}, point {i}: \
                 batch {got:?}, scalar {want:?}"
            );
        }
    }
}

#[test]
fn batch_matches_the_scalar_equation_bit_for_bit() {
    let mut seed = 1;
    for model in [SpecularModel::Phong, SpecularModel::BlinnPhong] {
        for shininess in [32.0, 1.0, 0.0, 7.5, 200.0] {
            for projection in [
                Projection::Perspective {
                    fov_y_degrees: 45.0,
                },
                Projection::Orthographic { height: 2.0 },
            ] {
                for colors in [false, true] {
                    for _ in 0..4 {
                        seed += 1;
                        check(seed * 7919, model, shininess, projection, colors);
                    }
                }
            }
        }
    }
}

#[test]
fn batch_results_are_lit_and_clamped() {
    // A sanity check that the comparison above is not between two zeros:
    // a head-on key light gives ambient + diffuse + a highlight.
    let material = Material::default();
    let light = Light {
        ambient: Vec3::splat(0.1),
        ..Light::directional(Vec3::NEG_Z)
    };
    // Orthographic, looking down -z: v = +z everywhere.
    let ortho = Projection::Orthographic { height: 3.0 };
    let camera = Camera::looking_at(Vec3::Z * 4.0, Vec3::ZERO, Vec3::Y, ortho, Vec3::ZERO, 1.5);
    let shader = BatchShader::new(
        &[light],
        &material,
        SpecularModel::BlinnPhong,
        &camera,
        false,
    );
    let mut batch = Batch::default();
    batch.push(Vec3::ZERO, Vec3::Z * 2.0, Vec3::ZERO);
    batch.push(Vec3::ZERO, Vec3::NEG_Z, Vec3::ZERO);
    shader.shade(&mut batch);
    let front = batch.result(0);
    assert_eq!(front, Vec3::ONE, "0.02 + 0.8 + 0.5 clamps to 1");
    let back = batch.result(1);
    assert!(
        (back.x - 0.02).abs() < 1e-6,
        "only ambient from behind: {back:?}"
    );
}

/// The batch shader on one point at the origin with normal +z, seen from
/// `view` (a unit vector; the eye sits 5 units along it).
fn batch_at_origin(light: Light, material: &Material, model: SpecularModel, view: Vec3) -> Vec3 {
    let camera = Camera::looking_at(
        5.0 * view,
        Vec3::ZERO,
        Vec3::Y,
        Projection::Perspective {
            fov_y_degrees: 40.0,
        },
        Vec3::ZERO,
        1.0,
    );
    let shader = BatchShader::new(&[light], material, model, &camera, false);
    let mut batch = Batch::default();
    assert!(batch.push(Vec3::ZERO, Vec3::Z, Vec3::ZERO));
    shader.shade(&mut batch);
    batch.result(0)
}

fn tilted(degrees: f32) -> Vec3 {
    let a = degrees.to_radians();
    Vec3::new(a.sin(), 0.0, a.cos())
}

#[test]
fn batch_clamps_the_specular_cosines_like_the_lecture() {
    // Worked out by hand, not against the scalar code, so that one mutation
    // made in both places still fails (see tests/model.rs for the angles).
    let material = Material {
        ambient: Vec3::ZERO,
        diffuse: Vec3::splat(0.5),
        specular: Vec3::splat(0.5),
        shininess: 32.0,
    };
    // Phong, s and v 85 degrees from m on the same side: r.v = cos 170 < 0,
    // so only the diffuse term 0.5 cos 85 remains (0.306 more without the clamp).
    let s = tilted(85.0);
    let got = batch_at_origin(Light::directional(-s), &material, SpecularModel::Phong, s);
    let want = 0.5 * 85f32.to_radians().cos();
    assert!(
        (got - Vec3::splat(want)).abs().max_element() < 1e-6,
        "{got}"
    );
    // Blinn-Phong, the light 100 degrees from m, v = m, f = 1: nothing at all
    // (0.321 without the s.m > 0 guard).
    let material = Material {
        shininess: 1.0,
        ..material
    };
    let got = batch_at_origin(
        Light::directional(-tilted(100.0)),
        &material,
        SpecularModel::BlinnPhong,
        Vec3::Z,
    );
    assert_eq!(got, Vec3::ZERO);
}
