//! Point clouds against closed forms: splat coverage and colours, a sphere
//! cloud lit like the sphere, depth order, determinism.

use glam::{Mat4, Vec3};
use meshlight_raster::{Image, PointSize, RasterPoints, RenderSettings, render_points};
use meshlight_shading::{Camera, Light, Material, Projection};

/// An orthographic camera on +z looking at the origin; `height` world units
/// fill the image's height.
fn ortho(height: f32) -> Camera {
    Camera::looking_at(
        Vec3::new(0.0, 0.0, 5.0),
        Vec3::ZERO,
        Vec3::Y,
        Projection::Orthographic { height },
        Vec3::ZERO,
        2.0,
    )
}

fn settings(camera: Camera, lights: Vec<Light>, w: u32, h: u32) -> RenderSettings {
    RenderSettings {
        lights,
        ..RenderSettings::plain(w, h, camera)
    }
}

fn rgb(img: &Image, x: u32, y: u32) -> [u8; 3] {
    let p = img.pixel(x, y);
    [p[0], p[1], p[2]]
}

/// The world point at the centre of pixel (x, y) of a w x h orthographic image.
fn world(x: u32, y: u32, w: u32, h: u32, height: f32) -> (f32, f32) {
    let width = height * w as f32 / h as f32;
    (
        ((x as f32 + 0.5) / w as f32 - 0.5) * width,
        (0.5 - (y as f32 + 0.5) / h as f32) * height,
    )
}

#[test]
fn unlit_splats_cover_the_disc_rule_in_their_colours() {
    // A 4 x 3 grid of points, 10 pixels apart on a 64 x 48 image (one world
    // unit is 48 / 4.8 = 10 pixels), each its own colour, no normals.
    let (w, h, height) = (64u32, 48u32, 4.8f32);
    let mut positions = Vec::new();
    let mut colors = Vec::new();
    for j in 0..3 {
        for i in 0..4 {
            // Centres on pixel centres: x = -1.5 .. 1.5, y = -1 .. 1, shifted
            // by half a pixel (0.05 units) so a centre is a pixel's centre.
            positions.push(Vec3::new(i as f32 - 1.5 + 0.05, j as f32 - 1.0 + 0.05, 0.0));
            colors.push([40 * i as u8 + 20, 60 * j as u8 + 30, 200, 255]);
        }
    }
    let pts = RasterPoints {
        positions: &positions,
        normals: None,
        colors: Some(&colors),
    };
    let s = settings(ortho(height), vec![Light::directional(Vec3::NEG_Z)], w, h);
    let d = 5.0; // pixels: radius 2.5
    let (img, _) = render_points(&pts, &s, PointSize::Pixels(d)).unwrap();
    let mut covered = 0;
    for y in 0..h {
        for x in 0..w {
            let (wx, wy) = world(x, y, w, h, height);
            // The nearest point, and the distance in pixels to its centre.
            let (k, dist) = positions
                .iter()
                .enumerate()
                .map(|(k, p)| (k, ((p.x - wx).hypot(p.y - wy)) * 10.0))
                .min_by(|a, b| a.1.total_cmp(&b.1))
                .unwrap();
            let got = rgb(&img, x, y);
            if dist <= d / 2.0 - 1e-3 {
                let c = colors[k];
                assert_eq!(got, [c[0], c[1], c[2]], "pixel ({x}, {y}), point {k}");
                covered += 1;
            } else if dist > d / 2.0 + 1e-3 {
                assert_eq!(got, [0, 0, 0], "pixel ({x}, {y}) outside every splat");
            }
        }
    }
    // A radius-2.5 disc on the pixel grid with a centre on a pixel centre
    // covers 21 pixel centres (1 + 4 + 4 + 4 + 8 at distances 0, 1, 2,
    // sqrt 2, sqrt 5).
    assert_eq!(covered, 12 * 21);
}

#[test]
fn a_tiny_splat_still_shows_and_off_image_points_do_not_wrap() {
    let positions = [Vec3::new(0.0, 0.0, 0.0), Vec3::new(100.0, 0.0, 0.0)];
    let pts = RasterPoints {
        positions: &positions,
        normals: None,
        colors: None,
    };
    let mut s = settings(ortho(4.0), vec![], 40, 40);
    s.material.diffuse = Vec3::new(0.2, 0.4, 0.6);
    let (img, _) = render_points(&pts, &s, PointSize::Pixels(0.1)).unwrap();
    let lit: Vec<(u32, u32)> = (0..40)
        .flat_map(|y| (0..40).map(move |x| (x, y)))
        .filter(|&(x, y)| rgb(&img, x, y) != [0, 0, 0])
        .collect();
    // The origin falls on the corner of four pixels: it takes the one its
    // centre falls in (x 20, y 20), unlit in the material's diffuse colour.
    assert_eq!(lit, vec![(20, 20)]);
    assert_eq!(rgb(&img, 20, 20), [51, 102, 153]);
}

#[test]
fn the_nearer_splat_wins_whatever_the_order() {
    let red = [255, 0, 0, 255];
    let blue = [0, 0, 255, 255];
    for (positions, colors) in [
        ([Vec3::new(0.0, 0.0, 1.0), Vec3::ZERO], [red, blue]),
        ([Vec3::ZERO, Vec3::new(0.0, 0.0, 1.0)], [blue, red]),
    ] {
        let pts = RasterPoints {
            positions: &positions,
            normals: None,
            colors: Some(&colors),
        };
        let s = settings(ortho(4.0), vec![], 40, 40);
        let (img, _) = render_points(&pts, &s, PointSize::Pixels(8.0)).unwrap();
        assert_eq!(
            rgb(&img, 20, 20),
            [255, 0, 0],
            "z = 1 is nearer the eye at z = 5"
        );
    }
}

use meshlight_testkit::sphere_cloud;

#[test]
fn a_sphere_cloud_with_exact_normals_is_lit_like_the_sphere() {
    // 200K points on the unit sphere, normals = positions, one directional
    // light and Phong specular, seen orthographically from +z. Each pixel
    // well inside the disc shows a point near the sphere point under it, so
    // it must be close to the equation there (written out by hand).
    let positions = sphere_cloud(300_000);
    let pts = RasterPoints {
        positions: &positions,
        normals: Some(&positions),
        colors: None,
    };
    let light = Light {
        ambient: Vec3::splat(0.1),
        ..Light::directional(Vec3::new(-0.4, -0.5, -1.0))
    };
    let s_dir = -Vec3::new(-0.4, -0.5, -1.0).normalize();
    let (w, h, height) = (96u32, 96u32, 2.4f32);
    let s = settings(ortho(height), vec![light], w, h);
    let (img, _) = render_points(&pts, &s, PointSize::Pixels(1.0)).unwrap();
    let m = Material::default();
    let (mut checked, mut worst, mut total) = (0, 0i32, 0i64);
    for y in 0..h {
        for x in 0..w {
            let (wx, wy) = world(x, y, w, h, height);
            let r2 = wx * wx + wy * wy;
            if r2 > 0.8 {
                continue;
            }
            let n = Vec3::new(wx, wy, (1.0 - r2).sqrt());
            let sm = s_dir.dot(n);
            let mut want = 0.1 * m.ambient;
            if sm > 0.0 {
                want += m.diffuse * sm;
                let rv = (2.0 * sm * n - s_dir).z;
                if rv > 0.0 {
                    want += m.specular * rv.powf(m.shininess);
                }
            }
            let want = (want.clamp(Vec3::ZERO, Vec3::ONE) * 255.0).round();
            let got = rgb(&img, x, y);
            let d = (0..3)
                .map(|k| (i32::from(got[k]) - want[k] as i32).abs())
                .max()
                .unwrap();
            worst = worst.max(d);
            total += i64::from(d);
            checked += 1;
        }
    }
    assert!(checked > 3500, "{checked}");
    // A splat is one colour, and the frontmost splat over a pixel's centre
    // sits up to its radius (half a pixel, 0.0125) from the pixel's sphere
    // point: where the diffuse term changes by about 1 per world unit that
    // is up to 0.0125 * 0.8 * 255 = 2.5 units, more on the f = 32
    // highlight's slopes.
    let mean = total as f64 / f64::from(checked);
    assert!(
        worst <= 12 && mean < 3.0,
        "largest difference {worst}/255, mean {mean:.2}"
    );
    // Outside the sphere: the background.
    assert_eq!(rgb(&img, 0, 0), [0, 0, 0]);
}

#[test]
fn world_radius_splats_shrink_with_distance() {
    // Two points, one twice as far from a perspective eye: its splat covers
    // about a quarter of the pixels.
    let positions = [Vec3::new(-0.5, 0.0, 3.0), Vec3::new(0.5, 0.0, -1.0)];
    let pts = RasterPoints {
        positions: &positions,
        normals: None,
        colors: Some(&[[255, 0, 0, 255], [0, 255, 0, 255]]),
    };
    let cam = Camera::looking_at(
        Vec3::new(0.0, 0.0, 7.0),
        Vec3::ZERO,
        Vec3::Y,
        Projection::Perspective {
            fov_y_degrees: 40.0,
        },
        Vec3::ZERO,
        4.0,
    );
    let s = settings(cam, vec![], 200, 200);
    let (img, _) = render_points(&pts, &s, PointSize::World(0.1)).unwrap();
    let count = |c: [u8; 3]| {
        (0..200)
            .flat_map(|y| (0..200).map(move |x| (x, y)))
            .filter(|&(x, y)| rgb(&img, x, y) == c)
            .count() as f32
    };
    let (near, far) = (count([255, 0, 0]), count([0, 255, 0]));
    // Radius in pixels: 0.1 * (100 / tan 20) / distance: 6.87 at 4, 3.43 at 8.
    let disc = |d: f32| std::f32::consts::PI * (0.1 * 100.0 / 20f32.to_radians().tan() / d).powi(2);
    assert!(
        (near - disc(4.0)).abs() < 0.15 * disc(4.0),
        "{near} vs {}",
        disc(4.0)
    );
    assert!(
        (far - disc(8.0)).abs() < 0.2 * disc(8.0),
        "{far} vs {}",
        disc(8.0)
    );
}

#[test]
fn the_same_bytes_for_any_thread_count() {
    let positions = sphere_cloud(50_000);
    let colors: Vec<[u8; 4]> = (0..positions.len())
        .map(|i| [(i % 251) as u8, 90, 200, 255])
        .collect();
    let pts = RasterPoints {
        positions: &positions,
        normals: Some(&positions),
        colors: Some(&colors),
    };
    let mut s = settings(ortho(2.4), vec![Light::directional(Vec3::NEG_Z)], 150, 100);
    s.samples = 2;
    let run = |threads| {
        rayon::ThreadPoolBuilder::new()
            .num_threads(threads)
            .build()
            .unwrap()
            .install(|| render_points(&pts, &s, PointSize::Pixels(1.5)).unwrap().0)
    };
    let one = run(1);
    assert_eq!(one, run(3));
    assert_eq!(one, run(5));
}

#[test]
fn bad_inputs_are_errors() {
    let positions = [Vec3::ZERO];
    let s = settings(ortho(2.0), vec![], 10, 10);
    let short = RasterPoints {
        positions: &positions,
        normals: Some(&[]),
        colors: None,
    };
    assert!(render_points(&short, &s, PointSize::Pixels(2.0)).is_err());
    let ok = RasterPoints {
        positions: &positions,
        normals: None,
        colors: None,
    };
    assert!(render_points(&ok, &s, PointSize::Pixels(0.0)).is_err());
    assert!(render_points(&ok, &s, PointSize::World(f32::NAN)).is_err());
    let mut empty = s.clone();
    empty.width = 0;
    assert!(render_points(&ok, &empty, PointSize::Pixels(2.0)).is_err());
}

/// Four points 100 model units from the origin in the plane z = 0, in four
/// colours (no normals: unlit), under the model matrix that fits them in the
/// unit sphere (scale 0.01, as the pipeline fits a model of radius 100),
/// drawn with a world radius of 10 model units at 300 x 300 from an eye 5
/// units up +z, 40 degrees high; `f` changes the settings first. The image
/// and the colours.
fn scaled_four(f: impl FnOnce(&mut RenderSettings)) -> (Image, [[u8; 4]; 4]) {
    let positions = [
        Vec3::new(100.0, 0.0, 0.0),
        Vec3::new(-100.0, 0.0, 0.0),
        Vec3::new(0.0, 100.0, 0.0),
        Vec3::new(0.0, -100.0, 0.0),
    ];
    let colors = [
        [255, 0, 0, 255],
        [0, 255, 0, 255],
        [0, 0, 255, 255],
        [255, 255, 0, 255],
    ];
    let pts = RasterPoints {
        positions: &positions,
        normals: None,
        colors: Some(&colors),
    };
    let camera = Camera::looking_at(
        Vec3::new(0.0, 0.0, 5.0),
        Vec3::ZERO,
        Vec3::Y,
        Projection::Perspective {
            fov_y_degrees: 40.0,
        },
        Vec3::ZERO,
        2.0,
    );
    let mut s = RenderSettings {
        model: Mat4::from_scale(Vec3::splat(0.01)),
        ..RenderSettings::plain(300, 300, camera)
    };
    f(&mut s);
    (
        render_points(&pts, &s, PointSize::World(10.0)).unwrap().0,
        colors,
    )
}

#[test]
fn a_world_radius_is_in_the_models_units_and_scales_with_it() {
    // Radius 10 in the model's units on a model scaled by s = 0.01, seen
    // from d = 5 with a focal length of f = (h / 2) / tan 20 pixels: each
    // splat is a disc of radius r s f / d = 10 * 0.01 * 412.1 / 5 = 8.24
    // pixels, so it covers about pi (r s f / d)^2 = 213 pixel centres.
    // (Ignoring the model's scale would give a radius of 824.)
    let (img, colors) = scaled_four(|_| {});
    let (w, h) = (300u32, 300u32);
    let f = (h as f32 / 2.0) / 20f32.to_radians().tan();
    let want = std::f32::consts::PI * (10.0 * 0.01 * f / 5.0).powi(2);
    for c in colors {
        let n = (0..h)
            .flat_map(|y| (0..w).map(move |x| (x, y)))
            .filter(|&(x, y)| rgb(&img, x, y) == [c[0], c[1], c[2]])
            .count() as f32;
        assert!(
            (n - want).abs() < 0.05 * want,
            "{c:?}: {n} pixels, not {want}"
        );
    }
}

#[test]
fn unlit_points_without_vertex_colours_are_the_materials_diffuse_colour() {
    // The same four points with colours in the file but `vertex_colors =
    // false`: every covered pixel is rho_d (gamma 1), nothing of the file's
    // colours, and the rest the background.
    let (img, _) = scaled_four(|s| {
        s.vertex_colors = false;
        s.material.diffuse = Vec3::new(0.2, 0.6, 0.4);
        s.background = Vec3::new(0.0, 0.0, 0.1);
    });
    let (w, h) = (300u32, 300u32);
    let (rho, bg) = ([51, 153, 102], [0, 0, 26]);
    let mut covered = 0;
    for y in 0..h {
        for x in 0..w {
            let got = rgb(&img, x, y);
            assert!(got == rho || got == bg, "pixel ({x}, {y}) is {got:?}");
            covered += usize::from(got == rho);
        }
    }
    assert!(covered > 4 * 200, "{covered} pixels covered");
}
