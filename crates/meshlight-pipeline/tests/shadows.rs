//! Shadows and the ground plane through the whole pipeline (issue 17): a
//! cube resting on the ground, seen from straight above, lit at 45 degrees.
//! Its shadow starts right at its base (no peter-panning: no lit gap between
//! the cube and its shadow), is as long as the cube is high (similar
//! triangles), is the ambient term exactly, and the ground outside it is
//! lit. Without `shadows` the same ground is lit everywhere.

use meshlight_pipeline::{Timings, prepare, read_poly, render_frame};
use meshlight_scene::Scene;

const CUBE: &str = "ply\nformat ascii 1.0\nelement vertex 8\nproperty float x\nproperty float y\nproperty float z\n\
element face 6\nproperty list uchar int vertex_indices\nend_header\n\
-1 -1 -1\n1 -1 -1\n1 1 -1\n-1 1 -1\n-1 -1 1\n1 -1 1\n1 1 1\n-1 1 1\n\
4 0 3 2 1\n4 4 5 6 7\n4 0 1 5 4\n4 2 3 7 6\n4 1 2 6 5\n4 0 4 7 3\n";

fn scene(shadows: bool) -> Scene {
    let toml = format!(
        r#"
[render]
width = 480
height = 480
ground = true
ground_color = [0.5, 0.25, 0.125]
shading = "phong"
[camera]
projection = "orthographic"
ortho_height = 5.0
elevation = 90.0
azimuth = 0.0
[material]
ambient = [1.0, 1.0, 1.0]
diffuse = [0.7, 0.7, 0.7]
specular = [0.0, 0.0, 0.0]
[[light]]
type = "directional"
direction = [1.0, -1.0, 0.0]
intensity = [0.8, 0.8, 0.8]
ambient = [0.2, 0.2, 0.2]
shadows = {shadows}
"#
    );
    Scene::from_toml(&toml).expect("scene")
}

fn render(shadows: bool) -> meshlight_raster::Image {
    let (poly, _, _) =
        read_poly(CUBE.as_bytes(), &meshlight_ply::ReadOptions::new()).expect("cube");
    let sc = scene(shadows);
    let prepared = prepare(poly, &sc, &mut Timings::new()).expect("prepare");
    assert!(prepared.ground_from.is_some());
    render_frame(&prepared, &sc, sc.camera.azimuth)
        .expect("render")
        .0
}

#[test]
fn a_cube_on_the_ground_casts_a_contact_shadow_as_long_as_it_is_high() {
    let shadowed = render(true);
    let plain = render(false);
    let q = |v: f32| (v * 255.0 + 0.5) as u8;
    // In shadow: I_a ρ_a with ρ_a the ground colour.
    let ambient = [q(0.2 * 0.5), q(0.2 * 0.25), q(0.2 * 0.125), 255];
    // The cube's top is grey; the ground is not.
    let grey = |p: [u8; 4]| p[0] == p[1] && p[1] == p[2] && p[0] > 30;
    // Rows through the middle of the cube: the light travels along +x,
    // which is one of the image's axes seen from above.
    let y = shadowed.height / 2;
    let row: Vec<[u8; 4]> = (0..shadowed.width).map(|x| shadowed.pixel(x, y)).collect();
    let col: Vec<[u8; 4]> = (0..shadowed.height).map(|x| shadowed.pixel(y, x)).collect();
    // Whichever of the two runs along the light (the other has no shadow on
    // either side of the cube).
    // (the cube's width, the shadow's length, a shadow pixel next to the
    // cube, a ground pixel 10 pixels off the cube's other side).
    let run = |line: &[[u8; 4]]| -> Option<(usize, usize, usize, usize)> {
        let first = line.iter().position(|&p| grey(p))?;
        let last = line.iter().rposition(|&p| grey(p))?;
        let after = line[last + 1..]
            .iter()
            .take_while(|&&p| p == ambient)
            .count();
        let before = line[..first]
            .iter()
            .rev()
            .take_while(|&&p| p == ambient)
            .count();
        Some(if after >= before {
            (last + 1 - first, after, last + 1, first - 10)
        } else {
            (last + 1 - first, before, first - 1, last + 10)
        })
    };
    let (a, b) = (
        run(&row).expect("cube in row"),
        run(&col).expect("cube in column"),
    );
    let along_row = a.1 > b.1;
    let (width, length, next, other) = if along_row { a } else { b };
    let at = |img: &meshlight_raster::Image, k: usize| {
        if along_row {
            img.pixel(k as u32, y)
        } else {
            img.pixel(y, k as u32)
        }
    };
    assert!(width > 40, "the cube's top is {width} pixels wide");
    // Shadow as long as the cube is high (2, as it is wide) at 45 degrees,
    // starting at once: the run of ambient pixels begins next to the cube.
    assert!(
        length.abs_diff(width) <= 2,
        "shadow {length} pixels long for a cube {width} wide"
    );
    // Without shadows, the same pixel is lit.
    let lit = at(&plain, next);
    assert!(lit[0] > ambient[0] + 20, "lit ground {lit:?}");
    // On the cube's other side the ground is lit in both.
    assert_eq!(at(&shadowed, other), at(&plain, other));
    assert_eq!(at(&shadowed, other), lit);
}

#[test]
fn no_shadows_and_no_ground_leave_the_image_as_it_was() {
    // The defaults: the keys absent give the image of a scene without them.
    let (poly, _, _) =
        read_poly(CUBE.as_bytes(), &meshlight_ply::ReadOptions::new()).expect("cube");
    let mut sc = scene(false);
    sc.render.ground = false;
    sc.render.ground_color = None;
    let prepared = prepare(poly.clone(), &sc, &mut Timings::new()).expect("prepare");
    let a = render_frame(&prepared, &sc, 0.0).expect("render").0;
    // The scene written out with every key, then read back with the shadow
    // and ground keys left out.
    let toml = sc.to_toml();
    assert!(
        toml.lines().any(|l| l.starts_with("shadow_map_size")),
        "{toml}"
    );
    let without: String = toml
        .lines()
        .filter(|l| !(l.starts_with("shadow") || l.starts_with("ground")))
        .map(|l| format!("{l}\n"))
        .collect();
    assert_ne!(without, toml);
    let back = Scene::from_toml(&without).expect("scene");
    assert_eq!(back, sc);
    let prepared = prepare(poly, &back, &mut Timings::new()).expect("prepare");
    assert_eq!(render_frame(&prepared, &back, 0.0).expect("render").0, a);
}

/// Every buffer of a prepared mesh that the ground touches.
#[allow(clippy::type_complexity)]
fn buffers(
    p: &meshlight_pipeline::Prepared,
) -> (
    Vec<glam::Vec3>,
    Vec<u32>,
    Option<Vec<[u8; 4]>>,
    Option<Vec<glam::Vec3>>,
    Option<(Vec<glam::Vec3>, Vec<glam::Vec3>)>,
    Option<Vec<u32>>,
) {
    (
        p.tri.positions.clone(),
        p.tri.indices.clone(),
        p.tri.attributes.colors.clone(),
        p.normals.clone(),
        p.flat.clone(),
        p.tri.source_face.clone(),
    )
}

/// The viewer's ground toggle: the ground goes onto a mesh prepared for
/// every shading mode (its colour in the vertex colours), and taking it off
/// again gives the mesh as it was, in every buffer (colours, normals, flat
/// data, sources).
#[test]
fn the_ground_comes_off_as_it_went_on() {
    // The cube with a colour on every vertex.
    let (head, body) = CUBE.split_once("end_header\n").unwrap();
    let head = head.replace(
        "property float z\n",
        "property float z\nproperty uchar red\nproperty uchar green\nproperty uchar blue\n",
    );
    let mut rows = body.lines();
    let mut text = format!("{head}end_header\n");
    for k in 0..8 {
        text.push_str(&format!("{} {} 20 30\n", rows.next().unwrap(), 10 * k));
    }
    for r in rows {
        text.push_str(r);
        text.push('\n');
    }
    let opts = meshlight_ply::ReadOptions::new();
    let mut sc = scene(true);
    sc.render.ground = false;
    let (poly, _, _) = read_poly(text.as_bytes(), &opts).expect("coloured cube");
    // As the viewer prepares: for every shading mode.
    let all = |poly: &meshlight_mesh::PolyMesh, sc: &Scene| {
        meshlight_pipeline::prepare_with(
            std::borrow::Cow::Borrowed(poly),
            sc,
            true,
            true,
            meshlight_pipeline::Reuse::default(),
            &mut Timings::new(),
        )
        .expect("prepare")
    };
    let mut p = all(&poly, &sc);
    assert!(p.tri.attributes.colors.is_some() && p.flat.is_some() && p.normals.is_some());
    let before = buffers(&p);
    sc.render.ground = true;
    meshlight_pipeline::add_ground(&mut p, &sc);
    assert_eq!(p.ground_from, Some(12));
    assert_eq!(p.tri.positions.len(), before.0.len() + 4);
    assert_eq!(p.tri.indices.len(), before.1.len() + 6);
    let colors = p.tri.attributes.colors.as_ref().unwrap();
    assert_eq!(colors.len(), p.tri.positions.len());
    assert_eq!(colors[colors.len() - 1], [128, 64, 32, 255], "ground_color");
    assert_eq!(p.flat.as_ref().unwrap().0.len(), 14);
    meshlight_pipeline::remove_ground(&mut p);
    assert_eq!(p.ground_from, None);
    let after = buffers(&p);
    assert_eq!(after, before);
}
