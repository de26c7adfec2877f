//! Eye-dome lighting by value, on a synthetic depth step: a grid of unlit
//! points, one on every pixel centre, the left half at view depth 5 and
//! the right half at view depth 10 (an orthographic view, so the halves
//! meet at a column). The formula (the `edl` module, docs/scene.md):
//! shade = exp(-300 s (1/8) Σ max(0, log2 d(p) - log2 d(q))) over the eight
//! neighbours at 1.4 pixels, which round to the eight adjacent pixels.

use glam::Vec3;
use meshlight_raster::{Edl, Image, PointSize, RasterPoints, RenderSettings, render_points};
use meshlight_shading::{Camera, Projection};

const W: u32 = 32;
const H: u32 = 16;
/// The first column of the far half.
const STEP: u32 = 16;
const GREY: u8 = 200;

fn step_cloud() -> (Vec<Vec3>, Vec<[u8; 4]>) {
    let positions = meshlight_testkit::depth_step(W, H, STEP);
    let colors = vec![[GREY, GREY, GREY, 255]; positions.len()];
    (positions, colors)
}

fn render(edl: Option<Edl>, gamma: f32) -> Image {
    let (positions, colors) = step_cloud();
    let camera = Camera::looking_at(
        Vec3::new(0.0, 0.0, 5.0),
        Vec3::ZERO,
        Vec3::Y,
        Projection::Orthographic { height: H as f32 },
        Vec3::new(0.0, 0.0, -2.5),
        4.0,
    );
    let s = RenderSettings {
        edl,
        gamma,
        ..RenderSettings::plain(W, H, camera)
    };
    let pts = RasterPoints {
        positions: &positions,
        normals: None,
        colors: Some(&colors),
    };
    render_points(&pts, &s, PointSize::Pixels(1.0)).unwrap().0
}

/// The 8-bit value of GREY darkened by `near` nearer neighbours, each a
/// factor of 2 nearer (log2 difference 1), with strength `s`.
fn expected(near: u32, s: f32, gamma: f32) -> u8 {
    let shade = (-300.0 * s * near as f32 / 8.0).exp();
    let c = f32::from(GREY) / 255.0 * shade;
    (c.powf(1.0 / gamma) * 255.0).round() as u8
}

#[test]
fn the_far_side_of_a_depth_step_darkens_by_the_formula() {
    let s = 0.006;
    let img = render(
        Some(Edl {
            strength: s,
            radius: 1.4,
        }),
        1.0,
    );
    for y in 0..H {
        // Inside the image, three of the far column's neighbours are on the
        // near side; on the top and bottom rows, two (the third is outside).
        let near = if y == 0 || y == H - 1 { 2 } else { 3 };
        assert_eq!(img.pixel(STEP, y)[0], expected(near, s, 1.0), "row {y}");
        // One column on, and everywhere on the near side: unchanged.
        assert_eq!(img.pixel(STEP + 1, y)[0], GREY, "row {y}");
        assert_eq!(img.pixel(STEP - 1, y)[0], GREY, "row {y}");
        assert_eq!(img.pixel(0, y)[0], GREY, "row {y}");
    }
    // The darkening is well away from rounding: about half.
    assert!((95..110).contains(&expected(3, s, 1.0)));
}

#[test]
fn the_shade_darkens_linear_values_before_gamma() {
    let s = 0.006;
    let img = render(
        Some(Edl {
            strength: s,
            radius: 1.4,
        }),
        2.2,
    );
    assert_eq!(img.pixel(STEP, 5)[0], expected(3, s, 2.2));
    assert_eq!(img.pixel(STEP + 2, 5)[0], expected(0, s, 2.2));
}

#[test]
fn without_edl_the_step_does_not_show() {
    let img = render(None, 1.0);
    for x in 0..W {
        assert_eq!(img.pixel(x, 7)[0], GREY, "column {x}");
    }
}

#[test]
fn edl_is_the_same_on_any_thread_count() {
    let one = rayon::ThreadPoolBuilder::new()
        .num_threads(1)
        .build()
        .unwrap()
        .install(|| render(Some(Edl::default()), 1.0));
    assert_eq!(one, render(Some(Edl::default()), 1.0));
}
