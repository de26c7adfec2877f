//! The rasterizer against closed forms: analytic spheres and planes, flat
//! cubes, the fill rule, clipping and determinism.

use glam::Vec3;
use meshlight_raster::{Image, RasterMesh, RenderSettings, ShadingMode, render};
use meshlight_shading::{Attenuation, Camera, Light, Material, Projection, SpecularModel, shade};

/// A UV sphere of radius 1 whose normals are its positions.
fn sphere(rings: u32, segments: u32) -> (Vec<Vec3>, Vec<u32>) {
    let mut p = Vec::new();
    for r in 0..=rings {
        let theta = std::f32::consts::PI * r as f32 / rings as f32;
        for s in 0..segments {
            let phi = std::f32::consts::TAU * s as f32 / segments as f32;
            p.push(Vec3::new(
                theta.sin() * phi.cos(),
                theta.cos(),
                -theta.sin() * phi.sin(),
            ));
        }
    }
    let mut idx = Vec::new();
    for r in 0..rings {
        for s in 0..segments {
            let a = r * segments + s;
            let b = r * segments + (s + 1) % segments;
            let c = a + segments;
            let d = b + segments;
            // Counter-clockwise seen from outside.
            if r > 0 {
                idx.extend([a, c, b]);
            }
            if r + 1 < rings {
                idx.extend([b, c, d]);
            }
        }
    }
    (p, idx)
}

fn ortho_front(height: f32) -> Camera {
    Camera::looking_at(
        Vec3::new(0.0, 0.0, 3.0),
        Vec3::ZERO,
        Vec3::Y,
        Projection::Orthographic { height },
        Vec3::ZERO,
        1.5,
    )
}

fn settings(camera: Camera, lights: Vec<Light>, size: u32) -> RenderSettings {
    RenderSettings {
        lights,
        vertex_colors: false,
        textures: true,
        texture_ambient: true,
        specular: SpecularModel::BlinnPhong,
        ..RenderSettings::plain(size, size, camera)
    }
}

fn q(c: Vec3) -> [u8; 3] {
    let c = (c.clamp(Vec3::ZERO, Vec3::ONE) * 255.0).round();
    [c.x as u8, c.y as u8, c.z as u8]
}

fn diff(a: [u8; 4], b: [u8; 3]) -> i32 {
    (0..3)
        .map(|k| (i32::from(a[k]) - i32::from(b[k])).abs())
        .max()
        .unwrap()
}

/// Checks every pixel well inside the unit sphere's disc against the equation
/// at the true sphere point seen there (orthographic view along -z, so v = +z).
/// `skip` leaves out pixels the caller marks as ambiguous. Returns how many
/// were checked.
fn check_sphere(img: &Image, s: &RenderSettings, skip: impl Fn(Vec3) -> bool) -> usize {
    let height = match s.camera.projection {
        Projection::Orthographic { height } => height,
        Projection::Perspective { .. } => unreachable!(),
    };
    let mut checked = 0;
    for y in 0..img.height {
        for x in 0..img.width {
            let wx = ((x as f32 + 0.5) / img.width as f32 - 0.5) * height;
            let wy = (0.5 - (y as f32 + 0.5) / img.height as f32) * height;
            let r2 = wx * wx + wy * wy;
            if r2 > 0.9 {
                continue;
            }
            let m = Vec3::new(wx, wy, (1.0 - r2).sqrt());
            if skip(m) {
                continue;
            }
            let want = shade(&s.lights, m, m, Vec3::Z, &s.material, s.specular);
            let got = img.pixel(x, y);
            assert!(
                diff(got, q(want)) <= 2,
                "pixel ({x}, {y}) at {m}: got {got:?}, want {:?}",
                q(want)
            );
            checked += 1;
        }
    }
    checked
}

fn sphere_mesh<'a>(p: &'a [Vec3], idx: &'a [u32]) -> RasterMesh<'a> {
    RasterMesh {
        texture: None,
        positions: p,
        indices: idx,
        normals: Some(p),
        colors: None,
        flat_normals: None,
        flat_points: None,
    }
}

#[test]
fn analytic_sphere_directional_phong_and_blinn_phong() {
    let (p, idx) = sphere(96, 192);
    let mesh = sphere_mesh(&p, &idx);
    let light = Light {
        ambient: Vec3::splat(0.1),
        ..Light::directional(Vec3::new(-0.4, -0.5, -1.0))
    };
    for model in [SpecularModel::Phong, SpecularModel::BlinnPhong] {
        let mut s = settings(ortho_front(2.2), vec![light], 96);
        s.specular = model;
        let img = render(&mesh, &s).unwrap();
        let n = check_sphere(&img, &s, |_| false);
        assert!(n > 4000, "{n} pixels checked");
        // Outside the disc: the background.
        assert_eq!(img.pixel(0, 0), [0, 0, 0, 255]);
    }
    // One pixel by hand: the centre faces the light head on (s = m = v = +z):
    // 0.1*0.2 + 0.8 + 0.5 = 1.32, clamped to 1 in every channel.
    let s = settings(ortho_front(2.2), vec![Light::directional(Vec3::NEG_Z)], 95);
    let img = render(&mesh, &s).unwrap();
    assert_eq!(img.pixel(47, 47), [255, 255, 255, 255]);
    // With a dimmer light: 0.5 * (0.8 + 0.5) = 0.65 -> 166.
    let dim = Light {
        intensity: Vec3::splat(0.5),
        ..Light::directional(Vec3::NEG_Z)
    };
    let img = render(&mesh, &settings(ortho_front(2.2), vec![dim], 95)).unwrap();
    assert_eq!(img.pixel(47, 47), [166, 166, 166, 255]);
}

/// The lecture's equation for one directional light, written out here from
/// the formula and sharing no code with `meshlight-shading`:
/// I = Ia ρa + Is ρd max(0, s·m) + Is ρsp max(0, r·v)^f, r = 2(s·m)m - s,
/// the specular term only where s·m > 0.
fn by_hand(s: Vec3, m: Vec3, v: Vec3, ia: f32, is: f32, mat: &Material) -> Vec3 {
    let sm = s.x * m.x + s.y * m.y + s.z * m.z;
    let mut i = ia * mat.ambient;
    if sm > 0.0 {
        i += is * mat.diffuse * sm;
        let r = Vec3::new(
            2.0 * sm * m.x - s.x,
            2.0 * sm * m.y - s.y,
            2.0 * sm * m.z - s.z,
        );
        let rv = r.x * v.x + r.y * v.y + r.z * v.z;
        if rv > 0.0 {
            i += is * mat.specular * rv.powf(mat.shininess);
        }
    }
    i
}

#[test]
fn side_lit_low_shininess_phong_reaches_the_rim() {
    // A light from the right and a little in front (s.z > 0), f = 2. Near the
    // right rim s.m is large but r.v = 2(s.m)m.z - s.z < 0, so the clamp on
    // r.v decides those pixels (an even power would light them); on the left
    // the light is behind the surface. Every pixel out to 0.99 of the radius
    // is checked against the formula above.
    let (p, idx) = sphere(128, 256);
    let mesh = sphere_mesh(&p, &idx);
    let s_dir = Vec3::new(1.0, 0.15, 0.25).normalize();
    let light = Light {
        ambient: Vec3::splat(0.1),
        intensity: Vec3::splat(0.9),
        ..Light::directional(-s_dir)
    };
    let mut s = settings(ortho_front(2.1), vec![light], 160);
    s.specular = SpecularModel::Phong;
    s.material = Material {
        ambient: Vec3::splat(0.3),
        diffuse: Vec3::splat(0.5),
        specular: Vec3::splat(0.6),
        shininess: 2.0,
    };
    let img = render(&mesh, &s).unwrap();
    let (mut rim, mut clamped, mut checked) = (0, 0, 0);
    for y in 0..img.height {
        for x in 0..img.width {
            let wx = ((x as f32 + 0.5) / img.width as f32 - 0.5) * 2.1;
            let wy = (0.5 - (y as f32 + 0.5) / img.height as f32) * 2.1;
            let r2 = wx * wx + wy * wy;
            if r2 > 0.99 * 0.99 {
                continue;
            }
            let m = Vec3::new(wx, wy, (1.0 - r2).sqrt());
            let want = q(by_hand(s_dir, m, Vec3::Z, 0.1, 0.9, &s.material));
            let got = img.pixel(x, y);
            assert!(
                diff(got, want) <= 2,
                "pixel ({x}, {y}) at {m}: got {got:?}, want {want:?}"
            );
            checked += 1;
            if r2 > 0.9 {
                rim += 1;
                let sm = s_dir.dot(m);
                if sm > 0.0 && (2.0 * sm * m - s_dir).dot(Vec3::Z) < 0.0 {
                    clamped += 1;
                }
            }
        }
    }
    assert!(checked > 15_000, "{checked} pixels checked");
    assert!(
        rim > 1_000 && clamped > 200,
        "{rim} rim pixels, {clamped} clamped"
    );
}

#[test]
fn analytic_sphere_spotlight_cone() {
    let (p, idx) = sphere(96, 192);
    let mesh = sphere_mesh(&p, &idx);
    let spot = Light {
        ambient: Vec3::splat(0.3),
        ..Light::spot(Vec3::new(0.0, 0.0, 4.0), Vec3::NEG_Z, 12.0, 6.0)
    };
    let s = settings(ortho_front(2.2), vec![spot], 128);
    let img = render(&mesh, &s).unwrap();
    let cos_cut = 12f32.to_radians().cos();
    let beta_cos = |m: Vec3| (m - Vec3::new(0.0, 0.0, 4.0)).normalize().dot(Vec3::NEG_Z);
    // Exact everywhere except within a hair of the cone's edge.
    let n = check_sphere(&img, &s, |m| (beta_cos(m) - cos_cut).abs() < 2e-4);
    assert!(n > 8000);
    // Inside the cone: lit beyond ambient; outside: ambient only (0.3 * 0.2).
    let ambient = q(Vec3::splat(0.3 * 0.2));
    let (mut inside, mut outside) = (0, 0);
    for y in 0..128 {
        for x in 0..128 {
            let wx = ((x as f32 + 0.5) / 128.0 - 0.5) * 2.2;
            let wy = (0.5 - (y as f32 + 0.5) / 128.0) * 2.2;
            let r2 = wx * wx + wy * wy;
            if r2 > 0.9 {
                continue;
            }
            let m = Vec3::new(wx, wy, (1.0 - r2).sqrt());
            let c = beta_cos(m);
            if c < cos_cut - 2e-4 {
                assert_eq!(diff(img.pixel(x, y), ambient), 0, "({x},{y}) outside");
                outside += 1;
            } else if c > cos_cut + 2e-4 {
                assert!(img.pixel(x, y)[0] > ambient[0] + 10, "({x},{y}) inside");
                inside += 1;
            }
        }
    }
    assert!(inside > 100 && outside > 100, "{inside} {outside}");
}

#[test]
fn analytic_sphere_attenuated_point_light_and_coloured_lights() {
    let (p, idx) = sphere(96, 192);
    let mesh = sphere_mesh(&p, &idx);
    let point = Light {
        intensity: Vec3::new(1.5, 1.2, 0.9),
        attenuation: Attenuation {
            constant: 0.5,
            linear: 0.3,
            quadratic: 0.1,
        },
        ..Light::point(Vec3::new(1.0, 1.5, 2.5))
    };
    let red = Light {
        intensity: Vec3::new(0.7, 0.0, 0.0),
        ambient: Vec3::new(0.2, 0.0, 0.0),
        ..Light::directional(Vec3::new(1.0, 0.0, -1.0))
    };
    let green = Light {
        intensity: Vec3::new(0.0, 0.6, 0.1),
        ambient: Vec3::new(0.0, 0.1, 0.3),
        ..Light::directional(Vec3::new(-1.0, -0.3, -1.0))
    };
    for lights in [vec![point], vec![red, green], vec![point, red, green]] {
        for model in [SpecularModel::Phong, SpecularModel::BlinnPhong] {
            let mut s = settings(ortho_front(2.2), lights.clone(), 96);
            s.specular = model;
            s.material.shininess = 12.0;
            let img = render(&mesh, &s).unwrap();
            assert!(check_sphere(&img, &s, |_| false) > 4000);
        }
    }
}

/// A unit cube as 12 triangles, with each triangle's face normal and face centre.
fn cube() -> (Vec<Vec3>, Vec<u32>, Vec<Vec3>, Vec<Vec3>) {
    let p: Vec<Vec3> = (0..8)
        .map(|i| {
            Vec3::new((i & 1) as f32, ((i >> 1) & 1) as f32, ((i >> 2) & 1) as f32) * 2.0 - 1.0
        })
        .collect();
    // Quads counter-clockwise from outside.
    let quads = [
        [0, 2, 3, 1], // -z
        [4, 5, 7, 6], // +z
        [0, 1, 5, 4], // -y
        [2, 6, 7, 3], // +y
        [0, 4, 6, 2], // -x
        [1, 3, 7, 5], // +x
    ];
    let (mut idx, mut normals, mut centres) = (Vec::new(), Vec::new(), Vec::new());
    for q in quads {
        let c = q.iter().map(|&i| p[i as usize]).sum::<Vec3>() / 4.0;
        let n = (p[q[1] as usize] - p[q[0] as usize]).cross(p[q[2] as usize] - p[q[0] as usize]);
        for t in [[q[0], q[1], q[2]], [q[0], q[2], q[3]]] {
            idx.extend(t);
            normals.push(n.normalize());
            centres.push(c);
        }
    }
    (p, idx, normals, centres)
}

#[test]
fn flat_cube_has_one_colour_per_visible_face() {
    let (p, idx, normals, centres) = cube();
    let mesh = RasterMesh {
        texture: None,
        positions: &p,
        indices: &idx,
        normals: None,
        colors: None,
        flat_normals: Some(&normals),
        flat_points: Some(&centres),
    };
    let cam = Camera::framing(
        Vec3::ZERO,
        3f32.sqrt(),
        Projection::Perspective {
            fov_y_degrees: 40.0,
        },
        35.0,
        25.0,
        1.0,
    );
    let lights = vec![
        Light::point(Vec3::new(2.0, 3.0, 4.0)),
        Light {
            intensity: Vec3::new(0.2, 0.3, 0.1),
            ..Light::directional(Vec3::new(1.0, -1.0, -0.5))
        },
    ];
    let mut s = settings(cam, lights, 120);
    s.shading = ShadingMode::Flat;
    s.background = Vec3::new(0.0, 0.0, 1.0);
    let img = render(&mesh, &s).unwrap();
    let mut colours = std::collections::BTreeSet::new();
    for y in 0..120 {
        for x in 0..120 {
            let c = img.pixel(x, y);
            if c != [0, 0, 255, 255] {
                colours.insert(c);
            }
        }
    }
    assert_eq!(colours.len(), 3, "{colours:?}");
}

#[test]
fn gouraud_misses_a_highlight_inside_a_big_triangle_and_phong_keeps_it() {
    // One big square of two triangles facing +z, a light close above its centre.
    let p = vec![
        Vec3::new(-1.0, -1.0, 0.0),
        Vec3::new(1.0, -1.0, 0.0),
        Vec3::new(1.0, 1.0, 0.0),
        Vec3::new(-1.0, 1.0, 0.0),
    ];
    let n = vec![Vec3::Z; 4];
    let idx = vec![0, 1, 2, 0, 2, 3];
    let mesh = RasterMesh {
        texture: None,
        positions: &p,
        indices: &idx,
        normals: Some(&n),
        colors: None,
        flat_normals: None,
        flat_points: None,
    };
    let light = Light::point(Vec3::new(0.0, 0.0, 0.5));
    let mut s = settings(ortho_front(2.0), vec![light], 64);
    s.material.shininess = 64.0;
    s.material.diffuse = Vec3::splat(0.2);
    let phong = render(&mesh, &s).unwrap();
    s.shading = ShadingMode::Gouraud;
    let gouraud = render(&mesh, &s).unwrap();
    let (pc, gc) = (phong.pixel(32, 32)[0], gouraud.pixel(32, 32)[0]);
    assert!(pc > 150 && gc < 60, "phong {pc}, gouraud {gc}");
    // At a corner both see the same vertex.
    assert!(
        diff(phong.pixel(0, 0), {
            let c = gouraud.pixel(0, 0);
            [c[0], c[1], c[2]]
        }) <= 8
    );
}

#[test]
fn top_left_rule_covers_each_pixel_of_a_shared_edge_once() {
    // A square from pixel centre (2.5, 2.5) to (6.5, 6.5) in a 10x10 image,
    // cut along its diagonal. The top and left edges are in, the bottom and
    // right ones out: pixels 2..=5 in x and y.
    let px = |x: f32, y: f32| Vec3::new(x - 5.0, 5.0 - y, 0.0);
    let p = vec![px(2.5, 2.5), px(6.5, 2.5), px(6.5, 6.5), px(2.5, 6.5)];
    let n = vec![Vec3::Z; 4];
    for idx in [vec![0, 3, 2, 0, 2, 1], vec![0, 3, 1, 1, 3, 2]] {
        let mesh = RasterMesh {
            texture: None,
            positions: &p,
            indices: &idx,
            normals: Some(&n),
            colors: None,
            flat_normals: None,
            flat_points: None,
        };
        let mut s = settings(ortho_front(10.0), vec![Light::directional(Vec3::NEG_Z)], 10);
        s.background = Vec3::new(0.0, 0.0, 1.0);
        let img = render(&mesh, &s).unwrap();
        for y in 0..10 {
            for x in 0..10 {
                let covered = img.pixel(x, y) != [0, 0, 255, 255];
                let want = (2..=5).contains(&x) && (2..=5).contains(&y);
                assert_eq!(covered, want, "pixel ({x}, {y})");
            }
        }
    }
}

#[test]
fn a_plane_through_the_eye_is_clipped_and_shaded_exactly() {
    // A floor at y = -1 reaching far behind the camera and far ahead.
    let p = vec![
        Vec3::new(-50.0, -1.0, 50.0),
        Vec3::new(50.0, -1.0, 50.0),
        Vec3::new(50.0, -1.0, -50.0),
        Vec3::new(-50.0, -1.0, -50.0),
    ];
    let n = vec![Vec3::Y; 4];
    let idx = vec![0, 1, 2, 0, 2, 3];
    let mesh = RasterMesh {
        texture: None,
        positions: &p,
        indices: &idx,
        normals: Some(&n),
        colors: None,
        flat_normals: None,
        flat_points: None,
    };
    let cam = Camera {
        eye: Vec3::ZERO,
        target: Vec3::NEG_Z,
        up: Vec3::Y,
        projection: Projection::Perspective {
            fov_y_degrees: 60.0,
        },
        near: 0.1,
        far: 200.0,
    };
    let light = Light {
        attenuation: Attenuation {
            constant: 0.2,
            linear: 0.1,
            quadratic: 0.05,
        },
        ..Light::point(Vec3::new(0.5, 1.0, -4.0))
    };
    let mut s = settings(cam, vec![light], 80);
    s.background = Vec3::new(0.0, 0.0, 1.0);
    let img = render(&mesh, &s).unwrap();
    let tan = 30f32.to_radians().tan();
    let mut checked = 0;
    for y in 0..80u32 {
        for x in 0..80u32 {
            let ndc_x = (x as f32 + 0.5) / 80.0 * 2.0 - 1.0;
            let ndc_y = 1.0 - (y as f32 + 0.5) / 80.0 * 2.0;
            let dir = Vec3::new(ndc_x * tan, ndc_y * tan, -1.0);
            if dir.y > -0.02 {
                // Above (or too close to) the horizon: sky.
                if dir.y > 0.0 {
                    assert_eq!(img.pixel(x, y), [0, 0, 255, 255], "({x}, {y})");
                }
                continue;
            }
            let hit = dir * (-1.0 / dir.y);
            let want = shade(
                &s.lights,
                hit,
                Vec3::Y,
                -hit.normalize(),
                &s.material,
                s.specular,
            );
            assert!(diff(img.pixel(x, y), q(want)) <= 2, "({x}, {y}) at {hit}");
            checked += 1;
        }
    }
    assert!(checked > 2500);
}

#[test]
fn culling_and_two_sided_lighting() {
    let (p, idx) = sphere(24, 48);
    let mesh = sphere_mesh(&p, &idx);
    // Seen from inside: only back faces. Culling removes them all.
    let cam = Camera {
        eye: Vec3::ZERO,
        target: Vec3::NEG_Z,
        up: Vec3::Y,
        projection: Projection::Perspective {
            fov_y_degrees: 60.0,
        },
        near: 0.01,
        far: 10.0,
    };
    let light = Light::point(Vec3::ZERO);
    let mut s = settings(
        cam,
        vec![Light {
            ambient: Vec3::splat(0.1),
            ..light
        }],
        32,
    );
    s.background = Vec3::new(0.0, 0.0, 1.0);
    s.cull = true;
    let img = render(&mesh, &s).unwrap();
    assert!(img.rgba.chunks(4).all(|c| c == [0, 0, 255, 255]));
    // Without culling, two-sided lighting flips the normals to face the light
    // at the centre: the inside is lit. One-sided, only the ambient is left.
    s.cull = false;
    let lit = render(&mesh, &s).unwrap();
    s.two_sided = false;
    let dark = render(&mesh, &s).unwrap();
    let centre = |i: &Image| i.pixel(16, 16)[0];
    assert!(centre(&lit) > 150, "{}", centre(&lit));
    assert_eq!(centre(&dark), 5); // 0.1 * 0.2 = 0.02 -> 5
}

#[test]
fn same_bytes_for_any_thread_count_and_run() {
    let (p, idx) = sphere(64, 128);
    let mesh = sphere_mesh(&p, &idx);
    let cam = Camera::framing(
        Vec3::ZERO,
        1.0,
        Projection::Perspective {
            fov_y_degrees: 45.0,
        },
        20.0,
        10.0,
        1.5,
    );
    let mut s = settings(cam, vec![Light::point(Vec3::new(2.0, 2.0, 3.0))], 90);
    s.width = 135;
    s.samples = 2;
    let run = |threads: usize| {
        rayon::ThreadPoolBuilder::new()
            .num_threads(threads)
            .build()
            .unwrap()
            .install(|| render(&mesh, &s).unwrap())
    };
    let one = run(1);
    assert_eq!(one, run(2));
    assert_eq!(one, run(5));
    assert_eq!(one, run(2));
}

#[test]
fn bad_sizes_and_meshes_are_errors() {
    let (p, idx) = sphere(8, 16);
    let mesh = sphere_mesh(&p, &idx);
    let mut s = settings(ortho_front(2.0), vec![], 0);
    assert!(render(&mesh, &s).is_err());
    s.width = 10;
    s.height = 10;
    let bad = [0u32, 1, 9999];
    let m = RasterMesh {
        texture: None,
        indices: &bad,
        ..mesh
    };
    assert!(render(&m, &s).unwrap_err().to_string().contains("9999"));
    let m = RasterMesh {
        texture: None,
        normals: None,
        ..mesh
    };
    assert!(render(&m, &s).is_err());
}

#[test]
fn two_sided_lighting_never_turns_a_normal_that_faces_the_eye_away() {
    // The sphere wound clockwise seen from outside (every visible triangle
    // is a back face by its winding) with its right, outward normals: the
    // normals decide what is lit, so it shades as the analytic sphere.
    let (p, idx) = sphere(96, 192);
    let cw: Vec<u32> = idx
        .chunks_exact(3)
        .flat_map(|t| [t[0], t[2], t[1]])
        .collect();
    let mesh = sphere_mesh(&p, &cw);
    let light = Light {
        ambient: Vec3::splat(0.1),
        ..Light::directional(Vec3::new(-0.4, -0.5, -1.0))
    };
    let s = settings(ortho_front(2.2), vec![light], 96);
    let img = render(&mesh, &s).unwrap();
    let n = check_sphere(&img, &s, |_| false);
    assert!(n > 4000, "{n} pixels checked");
    // Gouraud: the vertices it sees face the eye, so they are lit as the
    // correctly wound sphere's are: the same bytes inside the disc.
    let mut g = s.clone();
    g.shading = ShadingMode::Gouraud;
    let want = render(&sphere_mesh(&p, &idx), &g).unwrap();
    let got = render(&mesh, &g).unwrap();
    let mut same = 0;
    for y in 0..96 {
        for x in 0..96 {
            let (wx, wy) = ((x as f32 + 0.5) / 96.0 - 0.5, 0.5 - (y as f32 + 0.5) / 96.0);
            if (wx * wx + wy * wy) * 2.2 * 2.2 < 0.9 {
                assert_eq!(got.pixel(x, y), want.pixel(x, y), "({x}, {y})");
                same += 1;
            }
        }
    }
    assert!(same > 4000);
}
