//! Real models look right on first open (issue 15): winding fixed at load,
//! two-sided lighting that trusts the normals, the up axis, and stray or
//! non-finite vertices that change nothing. Each model goes the whole way:
//! PLY bytes, `read_poly`, `prepare`, `render_frame`.

use std::fmt::Write as _;

use glam::{Quat, Vec3};
use meshlight_pipeline::{Timings, prepare, read_poly, render_frame};
use meshlight_scene::{OrientKind, Scene, ShadingKind};

/// A bumpy closed torus (so its shading has detail), counter-clockwise seen
/// from outside, and its exact outward normals.
fn torus(nu: u32, nv: u32) -> (Vec<Vec3>, Vec<[u32; 3]>, Vec<Vec3>) {
    let t = meshlight_testkit::torus(nu, nv, 0.4);
    (t.positions, t.triangles, t.normals)
}

/// An ascii PLY of these vertices (NaN written as `nan`) and triangles.
fn ply(p: &[Vec3], t: &[[u32; 3]], n: Option<&[Vec3]>) -> Vec<u8> {
    let mut s = String::new();
    let _ = writeln!(s, "ply\nformat ascii 1.0\nelement vertex {}", p.len());
    s.push_str("property float x\nproperty float y\nproperty float z\n");
    if n.is_some() {
        s.push_str("property float nx\nproperty float ny\nproperty float nz\n");
    }
    let _ = writeln!(
        s,
        "element face {}\nproperty list uchar int vertex_indices\nend_header",
        t.len()
    );
    for (i, v) in p.iter().enumerate() {
        let _ = write!(s, "{} {} {}", v.x, v.y, v.z);
        if let Some(n) = n {
            let _ = write!(s, " {} {} {}", n[i].x, n[i].y, n[i].z);
        }
        s.push('\n');
    }
    for f in t {
        let _ = writeln!(s, "3 {} {} {}", f[0], f[1], f[2]);
    }
    s.into_bytes()
}

fn render(bytes: &[u8], f: impl FnOnce(&mut Scene)) -> Vec<u8> {
    let (poly, _, _) = read_poly(bytes, &meshlight_ply::ReadOptions::new()).expect("read");
    let mut scene = Scene::default();
    scene.render.width = 160;
    scene.render.height = 120;
    scene.camera.elevation = 35.0;
    f(&mut scene);
    let prepared = prepare(poly, &scene, &mut Timings::new()).expect("prepare");
    let (image, _) = render_frame(&prepared, &scene, scene.camera.azimuth).expect("render");
    image.rgba
}

/// The largest difference of any channel, and how many pixels differ.
fn diff(a: &[u8], b: &[u8]) -> (u8, usize) {
    assert_eq!(a.len(), b.len());
    let max = a
        .iter()
        .zip(b)
        .map(|(x, y)| x.abs_diff(*y))
        .max()
        .unwrap_or(0);
    let pixels = a
        .chunks_exact(4)
        .zip(b.chunks_exact(4))
        .filter(|(x, y)| x != y)
        .count();
    (max, pixels)
}

/// The object's pixels (not the background's) in an image.
fn covered(a: &[u8], background: &[u8]) -> usize {
    a.chunks_exact(4)
        .filter(|p| p[..3] != background[..3])
        .count()
}

fn reversed(t: &[[u32; 3]]) -> Vec<[u32; 3]> {
    t.iter().map(|f| [f[0], f[2], f[1]]).collect()
}

const MODES: [ShadingKind; 3] = [ShadingKind::Flat, ShadingKind::Gouraud, ShadingKind::Phong];

#[test]
fn a_clockwise_model_with_outward_normals_renders_as_the_counter_clockwise_one() {
    let (p, t, n) = torus(48, 24);
    let good = ply(&p, &t, Some(&n));
    let bad = ply(&p, &reversed(&t), Some(&n));
    for mode in MODES {
        let want = render(&good, |s| s.render.shading = mode);
        // Orientation at load turns every face back.
        let got = render(&bad, |s| s.render.shading = mode);
        assert!(
            diff(&want, &got).0 <= 1,
            "{mode:?}: {:?}",
            diff(&want, &got)
        );
        // Kept as it is, the normals still decide what is lit: two-sided
        // lighting never turns a normal that faces the eye away from it.
        let kept = render(&bad, |s| {
            s.render.shading = mode;
            s.normals.orient = OrientKind::Keep;
        });
        assert!(
            diff(&want, &kept).0 <= 1,
            "{mode:?} kept: {:?}",
            diff(&want, &kept)
        );
    }
}

#[test]
fn thirty_percent_of_faces_flipped_at_random_render_as_the_clean_torus() {
    let (p, t, _) = torus(48, 24);
    let mut seed = 0x2545_f491_4f6c_dd1du64;
    let mut flipped = 0;
    let messy: Vec<[u32; 3]> = t
        .iter()
        .map(|f| {
            seed ^= seed << 13;
            seed ^= seed >> 7;
            seed ^= seed << 17;
            if seed % 10 < 3 {
                flipped += 1;
                [f[0], f[2], f[1]]
            } else {
                *f
            }
        })
        .collect();
    assert!(flipped > t.len() / 4);
    let clean = ply(&p, &t, None);
    let messy = ply(&p, &messy, None);
    for mode in [ShadingKind::Gouraud, ShadingKind::Phong] {
        let want = render(&clean, |s| s.render.shading = mode);
        let got = render(&messy, |s| s.render.shading = mode);
        assert!(
            diff(&want, &got).0 <= 2,
            "{mode:?}: {:?}",
            diff(&want, &got)
        );
        // Without the orientation the computed normals cancel: blotches.
        let kept = render(&messy, |s| {
            s.render.shading = mode;
            s.normals.orient = OrientKind::Keep;
        });
        let (max, pixels) = diff(&want, &kept);
        assert!(max >= 20 && pixels > 500, "{mode:?} kept: {max} {pixels}");
    }
}

#[test]
fn a_mirrored_piece_inside_a_closed_mesh_is_turned_back() {
    let (p, t, _) = torus(32, 16);
    let k = p.len() as u32;
    let mut p2 = p.clone();
    // A second torus standing upright through the first one's hole side.
    let turn = Quat::from_rotation_x(std::f32::consts::FRAC_PI_2);
    p2.extend(p.iter().map(|v| turn * *v + Vec3::new(2.6, 0.0, 0.0)));
    let second: Vec<[u32; 3]> = t.iter().map(|f| f.map(|i| i + k)).collect();
    let mut good = t.clone();
    good.extend(second.iter().copied());
    let mut bad = t.clone();
    bad.extend(reversed(&second));
    let want = render(&ply(&p2, &good, None), |_| {});
    let got = render(&ply(&p2, &bad, None), |_| {});
    assert_eq!(diff(&want, &got), (0, 0));
    // Kept as it is, the inward piece's computed normals point inwards too;
    // two-sided lighting turns them to the eye, so only its silhouette
    // differs, but it does.
    let kept = render(&ply(&p2, &bad, None), |s| {
        s.normals.orient = OrientKind::Keep
    });
    assert!(diff(&want, &kept).1 > 0, "{:?}", diff(&want, &kept));
}

#[test]
fn the_up_axis_turns_the_view() {
    // The torus lies in z = 0 around +z. Written Z-up, it is seen from the
    // side with `up = +z` exactly as its Y-up copy is with the default up.
    let (p, t, n) = torus(48, 24);
    // Y-up copy: the file's +z becomes +y (x kept, y -> -z).
    let to_y = Quat::from_rotation_x(-std::f32::consts::FRAC_PI_2);
    let py: Vec<Vec3> = p.iter().map(|v| to_y * *v).collect();
    let ny: Vec<Vec3> = n.iter().map(|v| to_y * *v).collect();
    let y_up = render(&ply(&py, &t, Some(&ny)), |_| {});
    let z_file = ply(&p, &t, Some(&n));
    let z_up = render(&z_file, |s| s.camera.up = [0.0, 0.0, 1.0]);
    let (max, _) = diff(&y_up, &z_up);
    assert!(max <= 2, "{:?}", diff(&y_up, &z_up));
    // Without it the ring is seen from another side: a different picture.
    let lying = render(&z_file, |_| {});
    assert!(diff(&y_up, &lying).1 > 1000);
    // Upside down (-y) is the Y-up picture turned half around the view
    // axis: the same set of pixel values, mirrored both ways.
    let down: Vec<Vec3> = py.iter().map(|v| Vec3::new(-v.x, -v.y, v.z)).collect();
    let nd: Vec<Vec3> = ny.iter().map(|v| Vec3::new(-v.x, -v.y, v.z)).collect();
    let flipped = render(&ply(&down, &t, Some(&nd)), |s| {
        s.camera.up = [0.0, -1.0, 0.0]
    });
    assert!(diff(&y_up, &flipped).0 <= 2, "{:?}", diff(&y_up, &flipped));
}

#[test]
fn a_stray_vertex_far_away_and_a_nan_vertex_change_nothing() {
    let (p, t, n) = torus(40, 20);
    let want = render(&ply(&p, &t, Some(&n)), |_| {});
    let mut p2 = p.clone();
    let mut n2 = n.clone();
    p2.push(Vec3::new(1e6, -1e6, 1e6));
    n2.push(Vec3::Z);
    p2.push(Vec3::new(f32::NAN, 0.0, 0.0));
    n2.push(Vec3::Z);
    let got = render(&ply(&p2, &t, Some(&n2)), |_| {});
    assert_eq!(diff(&want, &got), (0, 0));
    // The model fills the view (framing every vertex would shrink it to a
    // dot and change every pixel).
    let bg = &want[..4];
    assert!(covered(&want, bg) > 3000, "{}", covered(&want, bg));
}

/// A mesh whose file normals are (0, 0, 0) at some vertices (issue 37):
/// those take the normal computed from the faces (what a file without
/// normals gets), the others keep the file's.
#[test]
fn partly_zero_normals_take_the_computed_normal_there() {
    let (p, t, exact) = torus(48, 24);
    // Every third vertex zero; the others the exact normal turned a little
    // (so "kept" and "computed" differ everywhere).
    let tilt = Quat::from_rotation_x(0.2);
    let file: Vec<Vec3> = exact
        .iter()
        .enumerate()
        .map(|(i, n)| if i % 3 == 0 { Vec3::ZERO } else { tilt * *n })
        .collect();
    let (poly, _, _) = read_poly(
        &ply(&p, &t, Some(&file)),
        &meshlight_ply::ReadOptions::new(),
    )
    .expect("read");
    let computed = meshlight_mesh::vertex_normals(
        &p,
        poly.faces(),
        meshlight_pipeline::weighting(Scene::default().normals.weighting),
    )
    .normals;
    let scene = Scene::default();
    let prepared = prepare(poly, &scene, &mut Timings::new()).expect("prepare");
    let n = prepared.normals.as_ref().expect("normals");
    assert_eq!(n.len(), p.len(), "no vertex split or added");
    for (i, v) in n.iter().enumerate() {
        let want = if i % 3 == 0 { computed[i] } else { file[i] };
        assert!(v.distance(want) < 1e-5, "vertex {i}: {v} against {want}");
    }
}
