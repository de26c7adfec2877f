//! The pipeline on the lecture cube: what `prepare` makes for each normals
//! setting, the frame it is seen in, and the names and scenes it writes.

use std::path::Path;

use glam::Vec3;
use meshlight_pipeline::{
    PipelineError, Timings, effective, frame_path, prepare, read_poly, render_frame, world_frame,
};
use meshlight_scene::{ProjectionKind, Scene, ShadingKind};

const CUBE: &[u8] = include_bytes!("../../../testdata/ply/lecture_cube.ply");

fn cube_scene(f: impl FnOnce(&mut Scene)) -> meshlight_pipeline::Prepared {
    let (poly, warnings, skipped) =
        read_poly(CUBE, &meshlight_ply::ReadOptions::new()).expect("cube");
    assert_eq!(skipped.vertices, 0);
    assert!(warnings.is_empty());
    let mut scene = Scene::default();
    f(&mut scene);
    prepare(poly, &scene, &mut Timings::new()).expect("prepare")
}

#[test]
fn a_sharp_crease_splits_the_cube_into_six_flat_faces() {
    // 60 degrees (the default) is below the cube's 90: every corner splits
    // into three, one per face, each with its face's axis normal.
    let p = cube_scene(|_| {});
    assert_eq!(p.tri.positions.len(), 24);
    assert_eq!(p.tri.triangle_count(), 12);
    let n = p.normals.as_ref().expect("normals");
    for t in p.tri.triangles() {
        let [a, b, c] = t.map(|i| p.tri.positions[i as usize]);
        let face = (b - a).cross(c - a).normalize();
        for &i in t {
            assert!(
                (n[i as usize] - face).length() < 1e-6,
                "{} vs {face}",
                n[i as usize]
            );
        }
    }
    // The cube spans [-1, 1]^3: its bounding sphere holds every corner.
    let r = p.sphere.radius;
    assert!(r >= 3f32.sqrt() - 1e-4 && r < 3f32.sqrt() * 1.05, "{r}");
}

#[test]
fn no_crease_averages_the_three_faces_at_each_corner() {
    let p = cube_scene(|s| s.normals.crease = 180.0);
    assert_eq!(p.tri.positions.len(), 8);
    let n = p.normals.as_ref().expect("normals");
    for (pos, n) in p.tri.positions.iter().zip(n) {
        assert!((*n - pos.normalize()).length() < 1e-6, "{n} at {pos}");
    }
}

#[test]
fn flat_shading_alone_takes_each_quads_own_normal_and_centre() {
    let p = cube_scene(|s| s.render.shading = ShadingKind::Flat);
    assert!(p.normals.is_none(), "no vertex normals for flat shading");
    let (normals, centres) = p.flat.as_ref().expect("polygon data");
    assert_eq!(normals.len(), 12);
    for (t, (n, c)) in p.tri.triangles().iter().zip(normals.iter().zip(centres)) {
        // Both triangles of a quad carry the quad's centre, a face centre of
        // the cube: the axis point the normal points along.
        assert!((*c - *n).length() < 1e-6, "centre {c}, normal {n}");
        let [a, b, c] = t.map(|i| p.tri.positions[i as usize]);
        assert!(((b - a).cross(c - a).normalize() - *n).length() < 1e-6);
    }
}

#[test]
fn a_fitted_scene_puts_the_mesh_in_the_unit_sphere() {
    let p = cube_scene(|_| {});
    let scene = Scene::default();
    assert!(scene.camera.fit);
    let (model, center, radius) = world_frame(&p, &scene);
    assert_eq!((center, radius), (Vec3::ZERO, 1.0));
    for q in &p.tri.positions {
        assert!(model.transform_point3(*q).length() <= 1.0 + 1e-5);
    }
    let mut unfitted = scene.clone();
    unfitted.camera.fit = false;
    let (model, center, radius) = world_frame(&p, &unfitted);
    assert_eq!(model, glam::Mat4::IDENTITY);
    assert_eq!((center, radius), (p.sphere.center, p.sphere.radius));
}

#[test]
fn effective_scenes_say_what_was_drawn() {
    let mut scene = Scene::default();
    scene.camera.projection = ProjectionKind::Orthographic;
    assert!(scene.lights.is_none());
    let e = effective(&scene, Some(5.0));
    assert_eq!(
        e.lights.as_ref().map(Vec::len),
        Some(scene.light_sections().len())
    );
    // Fitted: the unit sphere, so a height of 2 whatever the mesh's radius.
    assert_eq!(e.camera.ortho_height, Some(2.0));
    scene.camera.fit = false;
    assert_eq!(effective(&scene, Some(5.0)).camera.ortho_height, Some(10.0));
    assert_eq!(effective(&scene, None).camera.ortho_height, None);
}

#[test]
fn turntable_frames_are_numbered_with_enough_digits() {
    let out = Path::new("dir/spin.png");
    assert_eq!(frame_path(out, 7, 12), Path::new("dir/spin-007.png"));
    assert_eq!(frame_path(out, 7, 1001), Path::new("dir/spin-0007.png"));
    assert_eq!(frame_path(Path::new("x"), 0, 2), Path::new("x-000.png"));
}

#[test]
fn bad_input_is_a_typed_error() {
    let err = read_poly(
        b"ply\nformat ascii 1.0\nelement vertex 1\nproperty float x\nend_header\nq\n",
        &meshlight_ply::ReadOptions::new(),
    )
    .expect_err("bad float");
    assert!(matches!(err, PipelineError::Ply(_)), "{err:?}");
    // A face that names a vertex the file does not have.
    let bad = b"ply\nformat ascii 1.0\nelement vertex 3\nproperty float x\nproperty float y\nproperty float z\nelement face 1\nproperty list uchar int vertex_indices\nend_header\n0 0 0\n1 0 0\n0 1 0\n3 0 1 7\n";
    match read_poly(bad, &meshlight_ply::ReadOptions::new()) {
        Err(PipelineError::Mesh(_) | PipelineError::Ply(_)) => {}
        other => panic!("{:?}", other.map(|_| ())),
    }
    // A zero-sized image is the rasterizer's error, passed on.
    let p = cube_scene(|_| {});
    let mut scene = Scene::default();
    scene.render.width = 0;
    assert!(matches!(
        render_frame(&p, &scene, 0.0),
        Err(PipelineError::Render(_))
    ));
}

/// The cube with a uv per vertex and a 2 by 2 texture on every face.
fn textured_cube() -> meshlight_mesh::PolyMesh {
    let (mut poly, _, _) = read_poly(CUBE, &meshlight_ply::ReadOptions::new()).expect("cube");
    let n = poly.positions().len();
    poly.attributes.uvs = Some(
        (0..n)
            .map(|i| glam::Vec2::new(i as f32 / n as f32, 0.5))
            .collect(),
    );
    poly.textures = meshlight_ply::Textures {
        images: vec![std::sync::Arc::new(meshlight_ply::TextureImage {
            name: "t.png".into(),
            width: 2,
            height: 2,
            rgba: vec![255; 16],
            v_up: true,
        })],
        per_face: None,
        corner_uvs: None,
    };
    poly
}

#[test]
fn textures_get_their_mipmaps_once_and_a_recompute_keeps_them() {
    let poly = textured_cube();
    let scene = Scene::default();
    let first = meshlight_pipeline::prepare_with(
        std::borrow::Cow::Borrowed(&poly),
        &scene,
        true,
        true,
        meshlight_pipeline::Reuse::default(),
        &mut Timings::new(),
    )
    .expect("prepare");
    let set = first.textures.clone().expect("textures");
    assert_eq!(set.textures[0].levels.len(), 2, "2x2, then 1x1");
    // Every triangle (12) has the one texture.
    assert!((0..first.tri.triangle_count()).all(|t| set.index_of(t) == Some(0)));
    let again = meshlight_pipeline::prepare_with(
        std::borrow::Cow::Borrowed(&poly),
        &Scene {
            normals: meshlight_scene::NormalsSection {
                crease: 30.0,
                ..scene.normals.clone()
            },
            ..scene.clone()
        },
        true,
        true,
        meshlight_pipeline::Reuse {
            textures: Some(&set),
            ..Default::default()
        },
        &mut Timings::new(),
    )
    .expect("recompute");
    assert!(
        std::sync::Arc::ptr_eq(&set, again.textures.as_ref().expect("kept")),
        "the kept set, not a new one"
    );
}
