//! The GPU's point splats by value, not against the CPU's: a world radius in
//! the model's units (a model of radius 100 fitted by a scale of 0.01), and
//! unlit points in the material's colour when vertex colours are off.
//!
//! Needs a wgpu adapter (CI installs Mesa's lavapipe); fails without one.

use glam::{Mat4, Vec3};
use meshlight_gpu::{GpuMesh, GpuRenderer, Overlay};
use meshlight_raster::{Image, PointSize, RasterPoints, RenderSettings};
use meshlight_shading::{Camera, Material, Projection};

const COLORS: [[u8; 4]; 4] = [
    [255, 0, 0, 255],
    [0, 255, 0, 255],
    [0, 0, 255, 255],
    [255, 255, 0, 255],
];

/// Four points 100 model units from the origin in the plane z = 0 (one
/// colour each, no normals: unlit), drawn with a world radius of 10 model
/// units under a model scale of 0.01, from an eye 5 units up +z, 40 degrees
/// high, at 300 x 300.
fn draw(vertex_colors: bool, diffuse: Vec3) -> Image {
    let gpu = GpuRenderer::new().expect("a wgpu adapter (CI installs Mesa's lavapipe)");
    let positions = [
        Vec3::new(100.0, 0.0, 0.0),
        Vec3::new(-100.0, 0.0, 0.0),
        Vec3::new(0.0, 100.0, 0.0),
        Vec3::new(0.0, -100.0, 0.0),
    ];
    let pts = RasterPoints {
        positions: &positions,
        normals: None,
        colors: Some(&COLORS),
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
    let s = RenderSettings {
        model: Mat4::from_scale(Vec3::splat(0.01)),
        material: Material {
            diffuse,
            ..Material::default()
        },
        vertex_colors,
        background: Vec3::new(0.0, 0.0, 0.12),
        ..RenderSettings::plain(300, 300, camera)
    };
    let mesh = GpuMesh::upload_points(gpu.device(), &pts).unwrap();
    gpu.render_points(&mesh, &s, &Overlay::default(), PointSize::World(10.0))
        .unwrap()
        .0
}

fn pixels(img: &Image) -> impl Iterator<Item = [u8; 3]> + '_ {
    img.rgba.chunks_exact(4).map(|p| [p[0], p[1], p[2]])
}

#[test]
fn a_world_radius_is_in_the_models_units_and_scales_with_it() {
    // Each splat is a disc of radius r s f / d = 10 * 0.01 * f / 5 pixels,
    // f = 150 / tan 20 = 412.1 the focal length in pixels: 8.24 pixels,
    // about pi (r s f / d)^2 = 213 pixel centres. (Leaving out the model's
    // scale would make it 824 pixels.)
    let img = draw(true, Vec3::splat(0.8));
    let f = 150.0 / 20f32.to_radians().tan();
    let want = std::f32::consts::PI * (10.0 * 0.01 * f / 5.0).powi(2);
    for c in COLORS {
        let n = pixels(&img).filter(|p| p[..] == c[..3]).count() as f32;
        assert!(
            (n - want).abs() < 0.05 * want,
            "{c:?}: {n} pixels, not {want}"
        );
    }
}

#[test]
fn unlit_points_without_vertex_colours_are_the_materials_diffuse_colour() {
    // vertex_colors = false: every covered pixel is rho_d = (0.2, 0.6,
    // 0.4) (gamma 1), nothing of the points' own colours; the rest is the
    // background (0.12: 30.6, away from a rounding boundary, which the f16
    // target of OpenGL could cross).
    let img = draw(false, Vec3::new(0.2, 0.6, 0.4));
    let (rho, bg) = ([51, 153, 102], [0, 0, 31]);
    let mut covered = 0;
    for p in pixels(&img) {
        assert!(p == rho || p == bg, "a pixel is {p:?}");
        covered += usize::from(p == rho);
    }
    assert!(covered > 4 * 200, "{covered} pixels covered");
}
