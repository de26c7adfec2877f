//! Shadows against geometry: a cube hovering above a plane, seen straight
//! from above, lit by a directional, a spot and a point light. Where the
//! plane is in shadow is decided independently, per pixel, by casting the
//! ray from the plane point to the light against the cube (a slab test);
//! away from the shadow's edges by more than 2 pixels, shadowed pixels must
//! be exactly the ambient term, lit pixels the full equation. And a sphere
//! lit from one side: no darkened pixel on its lit side (no acne).

use glam::{Mat4, Vec3};
use meshlight_raster::{RasterMesh, RenderSettings, ShadingMode, Shadows, encode_pixel, render};
use meshlight_shading::{Camera, Light, Material, Projection, SpecularModel, shade_unit};

const SIZE: u32 = 240;
/// The plane's half side, and the view's.
const HALF: f32 = 2.0;
const LO: Vec3 = Vec3::new(-0.25, 0.5, -0.25);
const HI: Vec3 = Vec3::new(0.25, 1.0, 0.25);

/// The plane y = 0 (normal +y), then the box from LO to HI, counter-clockwise
/// from outside, with per-vertex normals (each face its own vertices).
fn scene() -> (Vec<Vec3>, Vec<u32>, Vec<Vec3>) {
    let mut p = Vec::new();
    let mut n = Vec::new();
    let mut idx = Vec::new();
    let mut quad = |corners: [Vec3; 4], normal: Vec3| {
        let base = p.len() as u32;
        p.extend(corners);
        n.extend([normal; 4]);
        idx.extend([base, base + 1, base + 2, base, base + 2, base + 3]);
    };
    let h = HALF;
    quad(
        [
            Vec3::new(-h, 0.0, -h),
            Vec3::new(-h, 0.0, h),
            Vec3::new(h, 0.0, h),
            Vec3::new(h, 0.0, -h),
        ],
        Vec3::Y,
    );
    let (a, b) = (LO, HI);
    let v = |x: f32, y: f32, z: f32| Vec3::new(x, y, z);
    quad(
        [
            v(a.x, b.y, a.z),
            v(a.x, b.y, b.z),
            v(b.x, b.y, b.z),
            v(b.x, b.y, a.z),
        ],
        Vec3::Y,
    );
    quad(
        [
            v(a.x, a.y, a.z),
            v(b.x, a.y, a.z),
            v(b.x, a.y, b.z),
            v(a.x, a.y, b.z),
        ],
        Vec3::NEG_Y,
    );
    quad(
        [
            v(b.x, a.y, a.z),
            v(b.x, b.y, a.z),
            v(b.x, b.y, b.z),
            v(b.x, a.y, b.z),
        ],
        Vec3::X,
    );
    quad(
        [
            v(a.x, a.y, a.z),
            v(a.x, a.y, b.z),
            v(a.x, b.y, b.z),
            v(a.x, b.y, a.z),
        ],
        Vec3::NEG_X,
    );
    quad(
        [
            v(a.x, a.y, b.z),
            v(b.x, a.y, b.z),
            v(b.x, b.y, b.z),
            v(a.x, b.y, b.z),
        ],
        Vec3::Z,
    );
    quad(
        [
            v(a.x, a.y, a.z),
            v(a.x, b.y, a.z),
            v(b.x, b.y, a.z),
            v(b.x, a.y, a.z),
        ],
        Vec3::NEG_Z,
    );
    (p, idx, n)
}

/// Looking straight down: image x is world x, image rows run from z = -2
/// (top) to z = 2.
fn top_camera() -> Camera {
    Camera::looking_at(
        Vec3::new(0.0, 5.0, 0.0),
        Vec3::ZERO,
        Vec3::NEG_Z,
        Projection::Orthographic { height: 2.0 * HALF },
        Vec3::new(0.0, 0.5, 0.0),
        3.0,
    )
}

fn pixel_world(px: f32, py: f32) -> Vec3 {
    let s = 2.0 * HALF / SIZE as f32;
    Vec3::new(-HALF + (px + 0.5) * s, 0.0, -HALF + (py + 0.5) * s)
}

/// Whether the segment from `p` to `q` passes through the box (slab test).
fn blocked(p: Vec3, q: Vec3) -> bool {
    let d = q - p;
    let (mut t0, mut t1) = (0.0f32, 1.0f32);
    for k in 0..3 {
        if d[k].abs() < 1e-9 {
            if p[k] < LO[k] || p[k] > HI[k] {
                return false;
            }
            continue;
        }
        let (a, b) = ((LO[k] - p[k]) / d[k], (HI[k] - p[k]) / d[k]);
        t0 = t0.max(a.min(b));
        t1 = t1.min(a.max(b));
    }
    t0 < t1
}

fn settings(light: Light, softness: u32) -> RenderSettings {
    RenderSettings {
        width: SIZE,
        height: SIZE,
        model: Mat4::IDENTITY,
        camera: top_camera(),
        lights: vec![light],
        material: Material::default(),
        vertex_colors: false,
        textures: true,
        texture_ambient: true,
        shading: ShadingMode::Phong,
        specular: SpecularModel::BlinnPhong,
        background: Vec3::ZERO,
        two_sided: true,
        cull: false,
        samples: 1,
        gamma: 1.0,
        shadows: Some(Shadows {
            casting: vec![true],
            map_size: 2048,
            softness,
            bias: None,
            bounds: (Vec3::new(0.0, 0.5, 0.0), 3.0),
            casters: usize::MAX,
            closed: false,
        }),
        ground: None,
        edl: None,
    }
}

/// Renders the scene with `light` and checks every plane pixel more than 2
/// pixels from the shadow's edge (and from the cube seen from above):
/// shadowed ones are the ambient term exactly, lit ones the equation (to
/// within one step of rounding, since the rasterizer interpolates the
/// point). Returns the shadowed pixels of row `row` (x positions).
fn check(light: Light, to_light: impl Fn(Vec3) -> Vec3, softness: u32, row: u32) -> Vec<u32> {
    check_shaded(light, to_light, softness, row, ShadingMode::Phong)
}

fn check_shaded(
    light: Light,
    to_light: impl Fn(Vec3) -> Vec3,
    softness: u32,
    row: u32,
    shading: ShadingMode,
) -> Vec<u32> {
    let (p, idx, n) = scene();
    let mesh = RasterMesh {
        texture: None,
        positions: &p,
        indices: &idx,
        normals: Some(&n),
        colors: None,
        flat_normals: None,
        flat_points: None,
    };
    let mut s = settings(light, softness);
    s.shading = shading;
    let image = render(&mesh, &s).expect("render");
    let ambient = encode_pixel(light.ambient * s.material.ambient, 1.0, 1.0);
    let shadowed_at = |x: f32, y: f32| {
        let g = pixel_world(x, y);
        blocked(g, to_light(g))
    };
    let mut row_shadow = Vec::new();
    let (mut shadowed, mut lit) = (0, 0);
    for y in 0..SIZE {
        for x in 0..SIZE {
            let g = pixel_world(x as f32, y as f32);
            let margin = 2.0 * 2.0 * HALF / SIZE as f32;
            let over_cube = g.x > LO.x - margin
                && g.x < HI.x + margin
                && g.z > LO.z - margin
                && g.z < HI.z + margin;
            if over_cube {
                continue;
            }
            let here = shadowed_at(x as f32, y as f32);
            if here && y == row {
                row_shadow.push(x);
            }
            // Within 2 pixels of the edge: either answer.
            let near_edge = (-2..=2).any(|dy| {
                (-2..=2)
                    .any(|dx| shadowed_at((x as i32 + dx) as f32, (y as i32 + dy) as f32) != here)
            });
            if near_edge {
                continue;
            }
            let got = image.pixel(x, y);
            if here {
                shadowed += 1;
                assert_eq!(
                    got, ambient,
                    "pixel ({x}, {y}) at {g} is in shadow: ambient only"
                );
            } else {
                lit += 1;
                let want = encode_pixel(
                    shade_unit(&s.lights, g, Vec3::Y, Vec3::Y, &s.material, s.specular),
                    1.0,
                    1.0,
                );
                let off = (0..3).map(|c| got[c].abs_diff(want[c])).max().unwrap_or(0);
                assert!(
                    off <= 1,
                    "pixel ({x}, {y}) at {g} is lit: {got:?}, the equation {want:?}"
                );
            }
        }
    }
    assert!(
        shadowed > 300 && lit > 10_000,
        "{shadowed} shadowed, {lit} lit pixels checked"
    );
    row_shadow
}

fn light(kind_light: Light) -> Light {
    Light {
        intensity: Vec3::splat(0.8),
        ambient: Vec3::splat(0.2),
        ..kind_light
    }
}

#[test]
fn a_directional_light_at_45_degrees_casts_the_similar_triangles_shadow() {
    // Travelling down and along +x at 45 degrees: the box's shadow on the
    // plane is the box moved by its height along +x, x from 0.25 to 1.25.
    let d = Vec3::new(1.0, -1.0, 0.0).normalize();
    for (softness, shading) in [
        (0, ShadingMode::Phong),
        (1, ShadingMode::Phong),
        (1, ShadingMode::Flat),
        (1, ShadingMode::Gouraud),
    ] {
        let row = check_shaded(
            light(Light::directional(d)),
            |g| g - d * 10.0,
            softness,
            SIZE / 2,
            shading,
        );
        let px = |x: f32| (x + HALF) / (2.0 * HALF) * SIZE as f32;
        let (first, last) = (row[0] as f32, *row.last().unwrap() as f32);
        assert!(
            (first - px(0.25)).abs() <= 2.0,
            "shadow starts at pixel {first}"
        );
        assert!(
            (last + 1.0 - px(1.25)).abs() <= 2.0,
            "shadow ends at pixel {last}"
        );
    }
}

#[test]
fn a_spot_light_casts_the_central_projection() {
    let at = Vec3::new(-1.0, 3.0, 0.3);
    let spot = Light::spot(at, Vec3::new(0.3, -1.0, -0.1), 60.0, 2.0);
    check(light(spot), |_| at, 1, SIZE / 2);
}

#[test]
fn a_point_lights_shadow_scales_with_its_distance() {
    // Straight above the box at height 2.5: the top face's edge at 0.25
    // lands at 0.25 * 2.5 / (2.5 - 1) on the plane.
    let at = Vec3::new(0.0, 2.5, 0.0);
    let row = check(light(Light::point(at)), |_| at, 0, SIZE / 2);
    let px = |x: f32| (x + HALF) / (2.0 * HALF) * SIZE as f32;
    let edge = 0.25 * 2.5 / 1.5;
    let last = *row.last().unwrap() as f32;
    assert!(
        (last + 1.0 - px(edge)).abs() <= 2.0,
        "shadow ends at pixel {last}, want {}",
        px(edge)
    );
    let first = row[0] as f32;
    assert!(
        (first - px(-edge)).abs() <= 2.0,
        "shadow starts at pixel {first}"
    );
}

/// A unit UV sphere with its exact normals.
fn sphere(rings: u32, segments: u32) -> (Vec<Vec3>, Vec<u32>) {
    let mut p = Vec::new();
    for r in 0..=rings {
        let theta = std::f32::consts::PI * r as f32 / rings as f32;
        for s in 0..segments {
            let phi = std::f32::consts::TAU * s as f32 / segments as f32;
            p.push(Vec3::new(
                theta.sin() * phi.cos(),
                theta.cos(),
                theta.sin() * phi.sin(),
            ));
        }
    }
    let mut idx = Vec::new();
    for r in 0..rings {
        for s in 0..segments {
            let a = r * segments + s;
            let b = r * segments + (s + 1) % segments;
            let (c, d) = (a + segments, b + segments);
            idx.extend([a, b, c, b, d, c]);
        }
    }
    (p, idx)
}

#[test]
fn a_sphere_lit_from_one_side_has_no_acne_on_its_lit_side() {
    // Convex: nothing can shadow its lit side. Every pixel whose normal is
    // more than ~11 degrees from the terminator (s·m > 0.2) must be exactly
    // the unshadowed pixel, for each light type and the default filter, in
    // every shading mode (flat and Gouraud keep each light's terms apart
    // per triangle, over many more triangles than the shader's cache holds).
    let (p, idx) = sphere(96, 192);
    let mesh = RasterMesh {
        texture: None,
        positions: &p,
        indices: &idx,
        normals: Some(&p),
        colors: None,
        flat_normals: None,
        flat_points: None,
    };
    let camera = Camera::looking_at(
        Vec3::new(0.0, 0.0, 4.0),
        Vec3::ZERO,
        Vec3::Y,
        Projection::Orthographic { height: 2.2 },
        Vec3::ZERO,
        1.0,
    );
    let from = Vec3::new(1.0, 0.3, 0.6).normalize();
    let lights = [
        Light::directional(-from),
        Light::point(from * 3.0),
        Light::spot(from * 3.0, -from, 40.0, 1.0),
    ];
    let modes = [ShadingMode::Phong, ShadingMode::Flat, ShadingMode::Gouraud];
    for (l, shading) in lights.into_iter().flat_map(|l| modes.map(|m| (l, m))) {
        let mut s = settings(light(l), 1);
        s.camera = camera;
        s.shading = shading;
        // Phong's sample is the same sum; flat and Gouraud interpolate each
        // term on its own, which may round to the next level.
        let tolerance = u8::from(shading != ShadingMode::Phong);
        s.shadows.as_mut().unwrap().bounds = (Vec3::ZERO, 1.0);
        let shadowed = render(&mesh, &s).expect("render");
        s.shadows = None;
        let plain = render(&mesh, &s).expect("render");
        let mut checked = 0;
        for y in 0..SIZE {
            for x in 0..SIZE {
                let u = (x as f32 + 0.5) / SIZE as f32 * 2.2 - 1.1;
                let v = 1.1 - (y as f32 + 0.5) / SIZE as f32 * 2.2;
                let r2 = u * u + v * v;
                if r2 > 0.95 {
                    continue;
                }
                let m = Vec3::new(u, v, (1.0 - r2).sqrt());
                let to = match l.kind {
                    meshlight_shading::LightKind::Directional { .. } => from,
                    _ => (from * 3.0 - m).normalize(),
                };
                if m.dot(to) > 0.2 {
                    checked += 1;
                    let (a, b) = (shadowed.pixel(x, y), plain.pixel(x, y));
                    let off = (0..4).map(|k| a[k].abs_diff(b[k])).max().unwrap_or(0);
                    assert!(
                        off <= tolerance,
                        "{:?}, {shading:?}: pixel ({x}, {y}), s·m = {}: {a:?} against {b:?}",
                        l.kind,
                        m.dot(to)
                    );
                }
            }
        }
        assert!(checked > 5000, "{checked}");
    }
}

/// Two closed spheres, a small one (radius 0.4 at (0.9, 0.9, 0.5)) beside a
/// unit one at the origin, with their exact normals.
fn two_spheres() -> (Vec<Vec3>, Vec<u32>, Vec<Vec3>) {
    const AT: Vec3 = Vec3::new(0.9, 0.9, 0.5);
    let (mut p, mut idx) = sphere(48, 96);
    let mut normals = p.clone();
    let (q, qi) = sphere(48, 96);
    let base = p.len() as u32;
    p.extend(q.iter().map(|v| *v * 0.4 + AT));
    normals.extend(q);
    idx.extend(qi.iter().map(|i| i + base));
    (p, idx, normals)
}

#[test]
fn skipping_back_faces_of_closed_casters_changes_nothing() {
    // Two closed spheres, one shadowing the other: along every ray from
    // the light the nearest surface is a front face, so the maps without
    // the back faces hold the same depths, and the image is the same. The
    // point light sees the small sphere towards a cube face's corner, where
    // a near plane at the sphere's nearest distance would cut it open.
    let (p, idx, normals) = two_spheres();
    let mesh = RasterMesh {
        texture: None,
        positions: &p,
        indices: &idx,
        normals: Some(&normals),
        colors: None,
        flat_normals: None,
        flat_points: None,
    };
    let camera = Camera::looking_at(
        Vec3::new(0.0, 0.0, 5.0),
        Vec3::new(0.3, 0.3, 0.0),
        Vec3::Y,
        Projection::Perspective {
            fov_y_degrees: 40.0,
        },
        Vec3::new(0.3, 0.3, 0.2),
        1.8,
    );
    for l in [
        Light::directional(Vec3::new(-0.6, -0.7, -0.4)),
        Light::point(Vec3::new(2.0, 2.5, 2.0)),
    ] {
        let mut s = settings(light(l), 1);
        s.camera = camera;
        let sh = s.shadows.as_mut().unwrap();
        sh.bounds = (Vec3::new(0.3, 0.3, 0.2), 1.8);
        let all = render(&mesh, &s).expect("render");
        s.shadows.as_mut().unwrap().closed = true;
        let culled = render(&mesh, &s).expect("render");
        assert!(all == culled, "{:?}", l.kind);
        // And the small sphere does shadow the big one.
        s.shadows = None;
        let plain = render(&mesh, &s).expect("render");
        assert!(plain != all);
    }
}

#[test]
fn culling_a_closed_mesh_changes_no_pixel() {
    // Seen from outside, the nearest surface of a closed mesh is a front
    // face: culling the back faces changes nothing, also through a 90-degree
    // perspective looking past the mesh (as a cube map face looks).
    let (p, idx, normals) = two_spheres();
    let mesh = RasterMesh {
        texture: None,
        positions: &p,
        indices: &idx,
        normals: Some(&normals),
        colors: None,
        flat_normals: None,
        flat_points: None,
    };
    let eye = Vec3::new(2.0, 2.5, 2.0);
    for (dir, up) in [
        (Vec3::NEG_X, Vec3::NEG_Y),
        (Vec3::NEG_Y, Vec3::NEG_Z),
        (Vec3::NEG_Z, Vec3::NEG_Y),
    ] {
        let camera = Camera::looking_at(
            eye,
            eye + dir,
            up,
            Projection::Perspective {
                fov_y_degrees: 90.0,
            },
            Vec3::new(0.3, 0.3, 0.2),
            1.8,
        );
        let mut s = settings(light(Light::directional(Vec3::NEG_Z)), 1);
        s.shadows = None;
        s.camera = camera;
        let a = render(&mesh, &s).expect("render");
        s.cull = true;
        let b = render(&mesh, &s).expect("render");
        assert!(a == b, "looking along {dir}");
    }
}

#[test]
fn a_point_light_outside_the_casters_bounds_casts_the_similar_triangles_shadow() {
    // The light at (4, 2.5, 0), beyond the casters' bounding sphere (centre
    // (0, 0.5, 0), radius 3): its map looks at the sphere from outside. On
    // the row z = 0 the shadow runs from the plane's edge at x = -2 to where
    // the ray past the box's lower edge (0.25, 0.5) meets the plane: by
    // similar triangles, x = 4 - (4 - 0.25) * 2.5 / (2.5 - 0.5) = -0.6875.
    let at = Vec3::new(4.0, 2.5, 0.0);
    assert!(at.distance(Vec3::new(0.0, 0.5, 0.0)) > 3.0);
    for softness in [0, 1] {
        let row = check(light(Light::point(at)), |_| at, softness, SIZE / 2);
        let px = |x: f32| (x + HALF) / (2.0 * HALF) * SIZE as f32;
        let edge = 4.0 - (4.0 - 0.25) * 2.5 / (2.5 - 0.5);
        let (first, last) = (row[0] as f32, *row.last().unwrap() as f32);
        assert!(
            first <= 1.0,
            "softness {softness}: the shadow starts at pixel {first}"
        );
        assert!(
            (last + 1.0 - px(edge)).abs() <= 2.0,
            "softness {softness}: the shadow ends at pixel {last}, want {}",
            px(edge)
        );
    }
}

/// A 3.6 x 3.6 plane through the origin whose normal is tilted by `theta`
/// degrees from +y (about x), seen from above with a directional light
/// straight down and nothing else: the pixels that the shadow map darkens
/// (against the same render without shadows), for a filter radius and a
/// bias (`None`: slope-scaled). A coarse map (256 texels over 6 units,
/// about 5 pixels a texel) makes any acne wide.
fn acne(theta: f32, softness: u32, bias: Option<f32>) -> usize {
    let (sin, cos) = theta.to_radians().sin_cos();
    let n = Vec3::new(0.0, cos, -sin);
    let t = Vec3::new(0.0, sin, cos) * 1.8;
    let x = Vec3::X * 1.8;
    let p = vec![-x - t, x - t, x + t, -x + t];
    let (idx, normals) = (vec![0, 1, 2, 0, 2, 3], vec![n; 4]);
    let mesh = RasterMesh {
        texture: None,
        positions: &p,
        indices: &idx,
        normals: Some(&normals),
        colors: None,
        flat_normals: None,
        flat_points: None,
    };
    let mut s = settings(light(Light::directional(Vec3::NEG_Y)), softness);
    let sh = s.shadows.as_mut().unwrap();
    sh.map_size = 256;
    sh.bounds = (Vec3::ZERO, 3.0);
    sh.bias = bias;
    let shadowed = render(&mesh, &s).expect("render");
    s.shadows = None;
    let plain = render(&mesh, &s).expect("render");
    (0..SIZE)
        .flat_map(|y| (0..SIZE).map(move |x| (x, y)))
        .filter(|&(x, y)| shadowed.pixel(x, y) != plain.pixel(x, y))
        .count()
}

/// The bias in texels a plane tilted by `theta` degrees needs against acne
/// with filter radius `r`, from the geometry: the receiver point moves a
/// texel's `sin theta` along its normal, which puts it `tan theta` texels
/// nearer the light than the plane behind it; the filter's farthest taps
/// read the texels whose centres lie up to `r + 1/2` texels across, where
/// the plane is `(r + 1/2) tan theta` nearer. So the bias must exceed
/// `(r - 1/2) tan theta`.
fn bias_needed(theta: f32, r: u32) -> f32 {
    (r as f32 - 0.5) * theta.to_radians().tan()
}

#[test]
fn acne_starts_where_the_geometry_says_and_the_slope_bias_stays_clear_of_it() {
    // At the threshold: a fixed bias 15% under the need shows acne, 0.6
    // texels over it none (measured over 0 to 5 texels in steps of 0.5: the
    // first clean bias is the first step at or past the need, at every
    // angle and radius here).
    for (theta, r) in [(45.0, 2), (60.0, 2), (70.0, 1), (70.0, 2)] {
        let need = bias_needed(theta, r);
        let under = acne(theta, r, Some(0.85 * need));
        assert!(
            under > 0,
            "tilted {theta}, radius {r}: no acne under the need {need}"
        );
        let over = acne(theta, r, Some(need + 0.6));
        assert_eq!(
            over, 0,
            "tilted {theta}, radius {r}: acne over the need {need}"
        );
    }
    // The slope-scaled bias min(1 + (1 + r) tan theta, 8 + 4r) is clear of
    // it wherever its cap does not bite (78 degrees, r = 2: the need is
    // 7.1 texels, the bias 15.1; the cap 16), at every angle and radius.
    for theta in [0.0f32, 20.0, 45.0, 60.0, 70.0, 78.0] {
        for r in [0, 1, 2] {
            assert!(bias_needed(theta, r) < 8.0 + 4.0 * r as f32);
            let n = acne(theta, r, None);
            assert_eq!(n, 0, "tilted {theta}, radius {r}: {n} pixels shadowed");
        }
    }
}
