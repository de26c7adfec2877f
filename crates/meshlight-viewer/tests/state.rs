//! The viewer's state and transitions, driven as a front end drives them but
//! with no window: loading through the background jobs, keys, clicks and
//! double clicks, light drags, the wheel, scenes saved and loaded, normals
//! recomputed when the crease changes.

use std::time::{Duration, Instant};

use glam::Vec3;
use meshlight_scene::{LightType, ProjectionKind, Scene, ShadingKind, SpecularKind};
use meshlight_viewer::{
    Actions, Button, Effect, Handle, Key, MAX_LIGHTS, Source, Viewer, project_to_pixel,
};

const CUBE: &[u8] = include_bytes!("../../../testdata/ply/lecture_cube.ply");

/// Polls the jobs until none is in flight (at most 20 s).
fn settle(v: &mut Viewer) {
    let start = Instant::now();
    loop {
        let _ = v.poll_jobs();
        if !v.jobs.pending() {
            // One more poll: a finished job may have queued a recompute.
            let _ = v.poll_jobs();
            if !v.jobs.pending() {
                return;
            }
        }
        assert!(
            start.elapsed() < Duration::from_secs(20),
            "jobs never finished"
        );
        std::thread::sleep(Duration::from_millis(5));
    }
}

/// A 200 x 150 viewer showing the lecture cube.
fn cube_viewer() -> Viewer {
    let mut scene = Scene::default();
    scene.render.width = 200;
    scene.render.height = 150;
    let mut v = Viewer::new(&scene, "meshlight".into(), false, false);
    v.open(Source::Static("example:cube".into(), CUBE));
    assert!(v.jobs.pending());
    settle(&mut v);
    assert!(v.mesh.is_some(), "{:?}", v.message);
    v
}

fn char_key(c: &str) -> Key {
    Key::Char(c.into())
}

#[test]
fn a_load_shows_the_mesh_framed_by_the_scenes_camera() {
    let v = cube_viewer();
    assert_eq!(v.title, "meshlight - example:cube");
    assert!(v.ready());
    let m = v.mesh.as_ref().unwrap();
    // The default crease (60 degrees) splits the cube into 24 vertices.
    assert_eq!(m.loaded.prepared.tri.positions.len(), 24);
    assert!(m.loaded.closure.back_faces_hidden());
    // The orbit starts where the scene's camera is: azimuth 30, elevation 20.
    let (az, el) = v.orbit.angles();
    assert!(
        (az - 30.0).abs() < 1e-3 && (el - 20.0).abs() < 1e-3,
        "{az} {el}"
    );
    // Closed and seen from outside: the view culls back faces.
    let s = v.settings().expect("settings");
    assert!(s.cull);
    assert_eq!((s.width, s.height), (200, 150));
}

#[test]
fn a_failed_load_is_a_message_and_no_mesh() {
    let mut v = Viewer::new(&Scene::default(), "t".into(), false, true);
    v.open(Source::Static(
        "broken".into(),
        b"ply\nformat ascii 1.0\nelement vertex 1\n",
    ));
    settle(&mut v);
    assert!(v.mesh.is_none());
    let m = v.message.as_deref().expect("a message");
    assert!(m.contains("broken"), "{m}");
    assert!(v.settings().is_none());
}

#[test]
fn keys_switch_modes_and_toggles() {
    let mut v = cube_viewer();
    assert_eq!(v.scene.render.shading, ShadingKind::Phong);
    for want in [ShadingKind::Flat, ShadingKind::Gouraud, ShadingKind::Phong] {
        assert_eq!(v.key(&char_key("f")), Effect::Redraw);
        assert_eq!(v.scene.render.shading, want);
    }
    assert_eq!(v.scene.render.specular_model, SpecularKind::BlinnPhong);
    v.key(&char_key("B"));
    assert_eq!(v.scene.render.specular_model, SpecularKind::Phong);
    v.key(&char_key("o"));
    assert_eq!(v.projection_kind, ProjectionKind::Orthographic);
    assert!(matches!(
        v.settings().unwrap().camera.projection,
        meshlight_shading::Projection::Orthographic { .. }
    ));
    let before = v.show;
    for k in ["w", "n", "g", "h", "l"] {
        v.key(&char_key(k));
    }
    assert_eq!(
        (
            v.show.wire,
            v.show.normals,
            v.show.gizmos,
            v.show.help,
            v.show.panel
        ),
        (
            !before.wire,
            !before.normals,
            !before.gizmos,
            !before.help,
            !before.panel
        )
    );
    assert_eq!(v.key(&Key::Escape), Effect::Quit);
    assert_eq!(v.key(&char_key("q")), Effect::None);
    // Screenshots are numbered by what was saved.
    let Effect::Screenshot(p) = v.key(&char_key("s")) else {
        panic!("no screenshot")
    };
    assert_eq!(p.to_str(), Some("meshlight-screenshot-000.png"));
    v.saved_screenshot(&p);
    assert_eq!(
        v.key(&Key::F12),
        Effect::Screenshot("meshlight-screenshot-001.png".into())
    );
    assert_eq!(v.status, "saved meshlight-screenshot-000.png");
    // And a notice over the view says so (the front end takes it to show).
    assert_eq!(
        v.notice.take().as_deref(),
        Some("saved meshlight-screenshot-000.png")
    );
}

#[test]
fn screenshots_take_the_next_free_number_and_never_overwrite() {
    let mut v = cube_viewer();
    let dir = tempfile::tempdir().unwrap();
    let at = |k: u32, ext: &str| {
        dir.path()
            .join(format!("meshlight-screenshot-{k:03}.{ext}"))
    };
    assert_eq!(v.next_screenshot_in(dir.path()), at(0, "png"));
    // An earlier session's pair, and a scene file whose PNG is gone.
    std::fs::write(at(0, "png"), b"earlier").unwrap();
    std::fs::write(at(0, "toml"), b"earlier").unwrap();
    std::fs::write(at(1, "toml"), b"earlier").unwrap();
    let next = v.next_screenshot_in(dir.path());
    assert_eq!(next, at(2, "png"));
    std::fs::write(next.with_extension("toml"), b"its scene").unwrap();
    v.saved_screenshot(&next);
    let notice = v.notice.clone().expect("a notice");
    assert!(
        notice.contains("meshlight-screenshot-002.png") && notice.contains("002.toml"),
        "{notice}"
    );
    std::fs::write(&next, b"this session").unwrap();
    assert_eq!(v.next_screenshot_in(dir.path()), at(3, "png"));
    assert_eq!(std::fs::read(at(0, "png")).unwrap(), b"earlier");
    // The scene beside it is written in full, with no temporary left.
    v.write_scene(&at(2, "toml")).unwrap();
    assert!(
        std::fs::read_to_string(at(2, "toml"))
            .unwrap()
            .contains("[camera]")
    );
    assert_eq!(std::fs::read_dir(dir.path()).unwrap().count(), 5);
}

#[test]
fn standard_views_and_reset() {
    let mut v = cube_viewer();
    v.key(&char_key("4"));
    let (az, el) = v.orbit.angles();
    assert!((az - 90.0).abs() < 1e-3 && el.abs() < 1e-3, "{az} {el}");
    // From the right, the eye is on +x.
    assert!(v.orbit.eye().x > 0.0 && v.orbit.eye().z.abs() < 1e-3);
    v.orbit.drag(40.0, 10.0);
    v.key(&char_key("r"));
    assert_eq!(v.orbit.angles(), v.home.angles());
}

/// Puts the cursor at a point of the 3-D view and clicks (press, release).
fn click_at(v: &mut Viewer, (x, y): (f32, f32), now_ms: f64) {
    v.cursor_moved(x, y);
    v.button(Button::Left, true, now_ms);
    v.button(Button::Left, false, now_ms + 50.0);
}

#[test]
fn a_click_inspects_a_double_click_centres_and_the_background_clears() {
    let mut v = cube_viewer();
    v.show.gizmos = false;
    click_at(&mut v, (100.0, 75.0), 1000.0);
    let p = v.picked.expect("the cube is under the centre");
    assert_eq!(p.pixel, (100.5, 75.5));
    let (i, segs) = v.inspection(&v.settings().unwrap()).expect("inspection");
    assert_eq!(
        segs.len(),
        2 + 2 * i.lights.iter().filter(|l| l.s.is_some()).count()
    );
    // The point is on the fitted cube's surface: one coordinate at +-1/sqrt(3).
    let (model, _, _) = v.frame().unwrap();
    let on_file = model.inverse().transform_point3(i.point);
    assert!(
        (on_file.abs().max_element() - 1.0).abs() < 1e-4,
        "{on_file}"
    );
    // A second click within the double-click time centres the view there.
    let target = v.orbit.target;
    click_at(&mut v, (100.0, 75.0), 1200.0);
    assert!((v.orbit.target - target).length() > 1e-3);
    assert!((v.orbit.target - i.point).length() < 1e-4);
    // The same place 1.5 s later: a new single click, which inspects and
    // does not move the view.
    let target = v.orbit.target;
    v.picked = None;
    click_at(&mut v, (100.0, 75.0), 2700.0);
    assert!(v.picked.is_some());
    assert_eq!(v.orbit.target, target);
    // Clicking the background, much later: the inspector clears.
    click_at(&mut v, (2.0, 2.0), 5000.0);
    assert!(v.picked.is_none());
    assert_eq!(v.orbit.target, target);
    // A press outside the 3-D view is not the view's.
    v.viewport = [50.0, 0.0, 150.0, 150.0];
    v.cursor_moved(10.0, 10.0);
    assert_eq!(v.button(Button::Left, true, 9000.0), Effect::None);
    assert!(!v.pointer.buttons[0]);
}

#[test]
fn a_drag_orbits_and_is_not_a_click() {
    let mut v = cube_viewer();
    v.show.gizmos = false;
    let before = v.orbit.angles();
    v.cursor_moved(100.0, 75.0);
    v.button(Button::Left, true, 0.0);
    assert_eq!(v.cursor_moved(130.0, 75.0), Effect::Redraw);
    v.button(Button::Left, false, 10.0);
    assert!(v.picked.is_none(), "a drag does not inspect");
    let after = v.orbit.angles();
    assert!((after.0 - before.0).abs() > 1.0, "{before:?} -> {after:?}");
    // Without a button, moving does nothing.
    assert_eq!(v.cursor_moved(10.0, 10.0), Effect::None);
}

#[test]
fn dragging_a_lights_handle_moves_the_light() {
    let mut v = cube_viewer();
    v.add_spot();
    let i = v.scene.lights.as_ref().unwrap().len() - 1;
    let s = v.settings().unwrap();
    let (handles, _) = v.gizmos(&s);
    let (_, _, at) = handles
        .iter()
        .find(|(k, h, _)| *k == i && *h == Handle::Position)
        .copied()
        .expect("the spot's handle");
    let (x, y) = project_to_pixel(&s.camera, at, 200.0, 150.0);
    assert!(
        (0.0..200.0).contains(&x) && (0.0..150.0).contains(&y),
        "in view"
    );
    let before = v.scene.lights.as_ref().unwrap()[i].position;
    v.cursor_moved(x, y);
    v.button(Button::Left, true, 0.0);
    assert_eq!(v.dragging, Some((i, Handle::Position)));
    v.cursor_moved(x + 20.0, y + 10.0);
    v.button(Button::Left, false, 10.0);
    assert_eq!(v.dragging, None);
    assert!(v.picked.is_none(), "releasing a drag is not a click");
    let after = v.scene.lights.as_ref().unwrap()[i].position;
    assert_ne!(before, after);
    // The handle followed the cursor.
    let moved = v.gizmos(&v.settings().unwrap()).0[handles
        .iter()
        .position(|(k, h, _)| *k == i && *h == Handle::Position)
        .unwrap()]
    .2;
    let (mx, my) = project_to_pixel(&v.settings().unwrap().camera, moved, 200.0, 150.0);
    assert!(
        (mx - x - 20.0).abs() < 0.5 && (my - y - 10.0).abs() < 0.5,
        "{mx} {my}"
    );
}

#[test]
fn spot_lights_are_added_up_to_the_limit() {
    let mut v = cube_viewer();
    let start = v.scene.lights.as_ref().unwrap().len();
    let effect = v.act(&Actions {
        add_spot: true,
        ..Actions::default()
    });
    assert_eq!(effect, Effect::Redraw);
    let lights = v.scene.lights.as_ref().unwrap();
    assert_eq!(lights.len(), start + 1);
    let spot = lights.last().unwrap();
    assert_eq!(spot.kind, LightType::Spot);
    // Aimed at the orbit's target.
    let aim = Vec3::from_array(spot.direction);
    let to_target = (v.orbit.target - Vec3::from_array(spot.position)).normalize();
    assert!((aim - to_target).length() < 1e-5);
    while v.scene.lights.as_ref().unwrap().len() < MAX_LIGHTS {
        v.add_spot();
    }
    v.add_spot();
    assert_eq!(v.scene.lights.as_ref().unwrap().len(), MAX_LIGHTS);
    assert_eq!(v.status, format!("at most {MAX_LIGHTS} lights"));
    assert_eq!(v.act(&Actions::default()), Effect::None);
}

#[test]
fn the_wheel_zooms_towards_the_cursor() {
    let mut v = cube_viewer();
    let d = v.orbit.distance;
    v.cursor_moved(100.0, 75.0);
    assert_eq!(v.wheel(2.0), Effect::Redraw);
    assert!(v.orbit.distance < d * 0.8, "{} -> {}", d, v.orbit.distance);
    v.cursor_moved(-5.0, 10.0);
    assert_eq!(v.wheel(2.0), Effect::None, "outside the view");
}

#[test]
fn a_saved_scene_loads_back_to_the_same_view() {
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("view.toml");
    let mut v = cube_viewer();
    v.key(&char_key("3"));
    v.key(&char_key("f"));
    v.show.gizmos = false;
    click_at(&mut v, (100.0, 75.0), 0.0);
    v.scene_path = path.display().to_string();
    v.act(&Actions {
        save_scene: true,
        ..Actions::default()
    });
    assert_eq!(v.status, format!("saved {}", path.display()));
    let text = std::fs::read_to_string(&path).unwrap();
    assert!(text.contains("# The lighting inspector"), "{text}");
    let saved = v.scene_now();
    let mut w = cube_viewer();
    w.dropped(path.clone());
    assert!(w.message.is_none(), "{:?}", w.message);
    assert_eq!(w.scene.render.shading, ShadingKind::Flat);
    let (a, b) = (w.orbit.angles(), v.orbit.angles());
    assert!(
        (a.0 - b.0).abs() < 1e-3 && (a.1 - b.1).abs() < 1e-3,
        "{a:?} {b:?}"
    );
    // The window keeps its own size.
    assert_eq!((w.scene.render.width, w.scene.render.height), (200, 150));
    assert_eq!(saved.render.width, 200);
    // A broken scene is a message naming the file, and changes nothing.
    std::fs::write(&path, "[camera]\nazimuth = \"left\"\n").unwrap();
    w.load_scene(&path);
    let m = w.message.clone().expect("message");
    assert!(m.contains("view.toml"), "{m}");
    assert_eq!(w.scene.render.shading, ShadingKind::Flat);
}

#[test]
fn a_new_crease_recomputes_the_normals_in_the_background() {
    let mut v = cube_viewer();
    let generation = v.mesh.as_ref().unwrap().generation;
    v.scene.normals.crease = 180.0;
    let polled = v.poll_jobs();
    assert!(polled.changed && v.jobs.normals, "a recompute starts");
    settle(&mut v);
    let m = v.mesh.as_ref().unwrap();
    assert!(m.generation > generation);
    assert_eq!(m.loaded.normals, v.scene.normals);
    // Fully smooth: the 8 corners, each normal pointing out of its corner.
    let p = &m.loaded.prepared;
    assert_eq!(p.tri.positions.len(), 8);
    for (q, n) in p.tri.positions.iter().zip(p.normals.as_ref().unwrap()) {
        assert!((*n - q.normalize()).length() < 1e-5);
    }
    // Nothing more to do.
    assert!(!v.poll_jobs().changed);
}

/// A PLY cloud of `n` points on the unit sphere (a Fibonacci lattice), with
/// exact normals when `normals`.
fn sphere_cloud_ply(n: usize, normals: bool) -> &'static [u8] {
    use std::fmt::Write;
    let mut s = format!(
        "ply\nformat ascii 1.0\nelement vertex {n}\nproperty float x\nproperty float y\nproperty float z\n"
    );
    if normals {
        s.push_str("property float nx\nproperty float ny\nproperty float nz\n");
    }
    s.push_str("end_header\n");
    let golden = std::f32::consts::PI * (3.0 - 5f32.sqrt());
    for i in 0..n {
        let y = 1.0 - 2.0 * (i as f32 + 0.5) / n as f32;
        let r = (1.0 - y * y).sqrt();
        let t = golden * i as f32;
        let (x, z) = (r * t.cos(), r * t.sin());
        let _ = if normals {
            writeln!(s, "{x} {y} {z} {x} {y} {z}")
        } else {
            writeln!(s, "{x} {y} {z}")
        };
    }
    Box::leak(s.into_bytes().into_boxed_slice())
}

fn cloud_viewer(normals: bool) -> Viewer {
    let mut scene = Scene::default();
    scene.render.width = 200;
    scene.render.height = 150;
    let mut v = Viewer::new(&scene, "meshlight".into(), false, false);
    v.open(Source::Static(
        "cloud".into(),
        sphere_cloud_ply(20_000, normals),
    ));
    settle(&mut v);
    assert!(v.mesh.is_some(), "{:?}", v.message);
    v.show.gizmos = false;
    v
}

#[test]
fn a_click_on_a_cloud_picks_the_nearest_point_and_inspects_it() {
    let mut v = cloud_viewer(true);
    let m = v.mesh.as_ref().unwrap();
    assert_eq!(
        m.loaded.prepared.primitive,
        meshlight_pipeline::Primitive::Points
    );
    click_at(&mut v, (100.0, 75.0), 0.0);
    let p = v.picked.expect("a point under the centre");
    let (model, _, _) = v.frame().unwrap();
    let point =
        model.transform_point3(v.mesh.as_ref().unwrap().loaded.prepared.tri.positions[p.triangle]);
    // On the near side of the (fitted) sphere: facing the eye.
    let eye = v.orbit.eye();
    assert!(point.dot(eye) > 0.0, "{point} seen from {eye}");
    // The nearest of the points under the cursor: none under it is nearer.
    let (i, _) = v
        .inspection(&v.settings().unwrap())
        .expect("lit: the equation there");
    assert!((i.point - point).length() < 1e-5);
    assert!(i.lights.iter().any(|l| l.s.is_some()));
    // The background clears it.
    click_at(&mut v, (2.0, 2.0), 5000.0);
    assert!(v.picked.is_none());
}

/// The estimates point outwards on the sphere cloud.
fn outward(v: &Viewer) -> bool {
    let m = v.mesh.as_ref().unwrap();
    let Some(n) = m.loaded.prepared.normals.as_ref() else {
        return false;
    };
    let p = &m.loaded.prepared.tri.positions;
    let good = p
        .iter()
        .zip(n)
        .filter(|(p, n)| p.normalize().dot(**n) > 0.98)
        .count();
    good as f64 > 0.98 * p.len() as f64
}

/// A cloud without normals or colours is lit by estimates from the start
/// ("auto"); `estimate = false` draws it unlit, `true` estimates again, in
/// the background.
#[test]
fn a_cloud_without_normals_is_lit_by_estimates_by_default() {
    use meshlight_scene::Auto;
    let mut v = cloud_viewer(false);
    assert!(outward(&v), "estimated at load");
    assert!(
        v.mesh
            .as_ref()
            .unwrap()
            .loaded
            .prepared
            .report
            .estimated_normals
    );
    click_at(&mut v, (100.0, 75.0), 0.0);
    assert!(v.picked.is_some());
    assert!(
        v.inspection(&v.settings().unwrap()).is_some(),
        "lit: an equation"
    );
    v.scene.normals.estimate = Auto::Off;
    assert!(v.poll_jobs().changed);
    settle(&mut v);
    assert!(v.mesh.as_ref().unwrap().loaded.prepared.normals.is_none());
    assert!(
        v.inspection(&v.settings().unwrap()).is_none(),
        "unlit: no equation"
    );
    v.scene.normals.estimate = Auto::On;
    v.scene.normals.neighbours = 12;
    assert!(v.poll_jobs().changed);
    settle(&mut v);
    assert!(outward(&v), "estimated again");
}

#[test]
fn u_cycles_the_up_axis_and_the_view_turns_with_it() {
    let mut v = cube_viewer();
    let before = v.camera();
    assert_eq!(v.up_name(), Some("+y"));
    assert_eq!(v.key(&char_key("u")), Effect::Redraw);
    assert_eq!(v.scene.camera.up, [0.0, 0.0, 1.0]);
    assert_eq!(v.up_name(), Some("+z"));
    // The same turntable angles, now around +z: the camera's up is +z's
    // part across the view, and the eye sits 20 degrees above the xy plane.
    let (az, el) = v.orbit.angles();
    assert!(
        (az - 30.0).abs() < 1e-3 && (el - 20.0).abs() < 1e-3,
        "{az} {el}"
    );
    let cam = v.camera();
    let d = (cam.eye - cam.target).normalize();
    assert!((d.z - 20f32.to_radians().sin()).abs() < 1e-4, "{d}");
    assert!(cam.view().inverse().transform_vector3(Vec3::Y).z > 0.9);
    assert!((cam.eye - before.eye).length() > 0.5);
    // A drag to the side turns around +z: the eye's height stays.
    v.orbit.drag(50.0, 0.0);
    let e = v.camera();
    let d2 = (e.eye - e.target).normalize();
    assert!((d2.z - d.z).abs() < 1e-4 && (d2 - d).length() > 0.1);
    // A saved scene keeps the choice, and loads back to the same view.
    let saved = v.scene_now();
    assert_eq!(saved.camera.up, [0.0, 0.0, 1.0]);
    // Five more presses come back to +y.
    for _ in 0..5 {
        v.key(&char_key("U"));
    }
    assert_eq!(v.up_name(), Some("+y"));
}

#[test]
fn the_inspector_waits_out_the_double_click_time() {
    let mut v = cube_viewer();
    v.show.gizmos = false;
    // On the right half, where the inspector window opens.
    click_at(&mut v, (130.0, 80.0), 1000.0);
    assert!(v.picked.is_some());
    assert!(!v.inspector_shown(1100.0));
    let due = v.inspector_due_in(1100.0).expect("waiting");
    assert!((due - 350.0).abs() < 1e-9, "{due}");
    // The second click of a double click reaches the view, centres it, and
    // leaves the inspector as it was before the pair (none).
    let target = v.orbit.target;
    click_at(&mut v, (130.0, 80.0), 1250.0);
    assert!((v.orbit.target - target).length() > 1e-3);
    assert!(v.picked.is_none());
    assert!(v.inspector_due_in(1300.0).is_none());
    // A single click shows the inspector once the time has passed.
    click_at(&mut v, (100.0, 75.0), 5000.0);
    assert!(!v.inspector_shown(5100.0));
    assert!(v.inspector_shown(5050.0 + 400.0));
    // Then a double click elsewhere keeps that inspector.
    let kept = v.picked;
    click_at(&mut v, (130.0, 80.0), 8000.0);
    click_at(&mut v, (130.0, 80.0), 8200.0);
    assert_eq!(v.picked, kept);
}

#[test]
fn the_default_lights_handles_start_where_they_can_be_grabbed() {
    let v = cube_viewer();
    let s = v.settings().unwrap();
    let (w, h) = (v.viewport[2], v.viewport[3]);
    let (handles, _) = v.gizmos(&s);
    let (_, center, radius) = v.frame().unwrap();
    let mut off_before = 0;
    for (i, _, p) in &handles {
        let (x, y) = project_to_pixel(&s.camera, *p, w, h);
        assert!(
            (0.0..w).contains(&x) && (0.0..h).contains(&y),
            "light {i}'s handle at ({x}, {y}) in a {w} x {h} view"
        );
        // The light's direction is what its handle says.
        let l = &s.lights[*i];
        if let meshlight_shading::LightKind::Directional { direction } = l.kind {
            assert!(((center - *p).normalize() - direction.normalize()).length() < 1e-4);
            let old = meshlight_viewer::light_handle(l, center, radius);
            let (ox, oy) = project_to_pixel(&s.camera, old, w, h);
            let view_z = s.camera.view().transform_point3(old).z;
            if !((0.0..w).contains(&ox) && (0.0..h).contains(&oy)) || view_z >= 0.0 {
                off_before += 1;
            }
        }
    }
    // At the full reach, the key light's handle is beside the eye.
    assert!(off_before >= 1);
    // Grabbed where it is drawn, it moves.
    let (i, _, p) = handles[0];
    let (x, y) = project_to_pixel(&s.camera, p, w, h);
    let mut v = v;
    v.cursor_moved(x, y);
    assert_eq!(v.handle_under_cursor().map(|(k, _)| k), Some(i));
}

#[test]
fn a_scene_with_a_ground_puts_it_under_the_mesh_at_load_and_a_loaded_scene_takes_it_off() {
    // The window draws shadows and the ground now: nothing to warn about.
    let mut sc = Scene::default();
    sc.render.ground = true;
    sc.lights = Some(sc.light_sections());
    sc.lights.as_mut().unwrap()[0].shadows = true;
    let mut v = Viewer::new(&sc, "t".into(), false, true);
    assert_eq!(v.notice, None);
    v.open(Source::Static("example:cube".into(), CUBE));
    settle(&mut v);
    let ground = |v: &Viewer| v.mesh.as_ref().unwrap().loaded.prepared.ground_from;
    assert_eq!(ground(&v), Some(12));
    let s = v.settings().unwrap();
    assert!(
        s.shadows
            .is_some_and(|sh| sh.casting[0] && sh.casters == 12)
    );
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("s.toml");
    std::fs::write(&path, "[render]\nground = false\n").unwrap();
    v.load_scene(&path);
    let _ = v.poll_jobs();
    assert_eq!(ground(&v), None);
    assert!(v.settings().unwrap().shadows.is_none());
}

#[test]
fn the_ground_under_a_coloured_mesh_follows_the_materials_diffuse_colour() {
    use meshlight_scene::Rgb;
    // A coloured tetrahedron: its ground's vertices carry the colour.
    let ply: &[u8] = b"ply\nformat ascii 1.0\nelement vertex 4\nproperty float x\nproperty float y\nproperty float z\nproperty uchar red\nproperty uchar green\nproperty uchar blue\nelement face 4\nproperty list uchar int vertex_indices\nend_header\n0 0 0 255 0 0\n1 0 0 0 255 0\n0 1 0 0 0 255\n0 0 1 255 255 0\n3 0 2 1\n3 0 1 3\n3 0 3 2\n3 1 2 3\n";
    let mut scene = Scene::default();
    scene.render.width = 200;
    scene.render.height = 150;
    scene.render.ground = true;
    scene.material.diffuse = Rgb([0.2, 0.4, 0.6]);
    let mut v = Viewer::new(&scene, "meshlight".into(), false, false);
    v.open(Source::Static("tetra".into(), ply));
    settle(&mut v);
    let ground_colours = |v: &Viewer| {
        let p = &v.mesh.as_ref().expect("loaded").loaded.prepared;
        assert_eq!(p.ground_from, Some(4));
        let c = p.tri.attributes.colors.as_ref().expect("vertex colours");
        c[c.len() - 4..].to_vec()
    };
    // 0.2, 0.4 and 0.6 of 255, rounded.
    assert_eq!(ground_colours(&v), vec![[51, 102, 153, 255]; 4]);
    // A new diffuse colour (the panel's slider): the ground again, in it.
    v.scene.material.diffuse = Rgb([1.0, 0.5, 0.0]);
    assert!(v.poll_jobs().changed);
    assert_eq!(ground_colours(&v), vec![[255, 128, 0, 255]; 4]);
    // A ground colour of its own wins, and the material no longer matters.
    v.scene.render.ground_color = Some(Rgb([0.0, 0.0, 1.0]));
    assert!(v.poll_jobs().changed);
    assert_eq!(ground_colours(&v), vec![[0, 0, 255, 255]; 4]);
    v.scene.material.diffuse = Rgb([0.3, 0.3, 0.3]);
    assert!(!v.poll_jobs().changed);
}

#[test]
fn the_ground_toggles_and_the_inspector_shows_each_lights_visibility() {
    use meshlight_scene::{LightSection, Rgb, SpaceKind};
    let mut v = cube_viewer();
    v.show.gizmos = false;
    let (triangles, vertices, generation) = {
        let m = v.mesh.as_ref().unwrap();
        (
            m.loaded.prepared.tri.triangle_count(),
            m.loaded.prepared.tri.positions.len(),
            m.generation,
        )
    };
    // One light straight down, in world space, casting shadows; a second
    // one without.
    v.scene.lights = Some(vec![
        LightSection {
            kind: LightType::Directional,
            direction: [0.0, -1.0, 0.0],
            space: SpaceKind::World,
            shadows: true,
            ambient: Rgb([0.1, 0.1, 0.1]),
            ..LightSection::default()
        },
        LightSection {
            kind: LightType::Directional,
            direction: [0.0, -1.0, -1.0],
            space: SpaceKind::World,
            ..LightSection::default()
        },
    ]);
    // The ground goes on: two more triangles, a new generation (the window
    // uploads again), its own material, and no culling (it is open).
    v.scene.render.ground = true;
    v.scene.render.ground_color = Some(Rgb([0.5, 0.25, 0.125]));
    assert!(v.poll_jobs().changed);
    let m = v.mesh.as_ref().unwrap();
    assert_eq!(m.loaded.prepared.tri.triangle_count(), triangles + 2);
    assert_ne!(m.generation, generation);
    assert_eq!(m.loaded.prepared.ground_from, Some(triangles));
    let s = v.settings().unwrap();
    assert!(!s.cull);
    assert!(s.ground.is_some() && s.shadows.is_some());
    // A point at the ground's centre lies under the cube: light 1 does not
    // reach it (v = 0: its diffuse term is gone), light 2 casts no shadows.
    let ground = triangles;
    let inspect = |v: &mut Viewer, bary: Vec3| {
        v.picked = Some(meshlight_viewer::Picked {
            triangle: ground,
            bary,
            pixel: (0.0, 0.0),
        });
        // The maps are built in the background: the inspector says so
        // (terms without v) until they are there, as the window shows it.
        let start = Instant::now();
        loop {
            let i = v.inspection(&v.settings().unwrap()).expect("inspection").0;
            if !i.shadows_pending {
                return i;
            }
            assert!(i.lights.iter().all(|l| l.visible.is_none()));
            assert!(v.shadows_pending());
            assert!(
                start.elapsed() < Duration::from_secs(20),
                "the maps never came"
            );
            std::thread::sleep(Duration::from_millis(5));
        }
    };
    // New settings (the first look at the ground): the first inspection
    // starts the maps and cannot have them yet.
    v.picked = Some(meshlight_viewer::Picked {
        triangle: ground,
        bary: Vec3::new(0.5, 0.0, 0.5),
        pixel: (0.0, 0.0),
    });
    let first = v.inspection(&v.settings().unwrap()).expect("inspection").0;
    assert!(first.shadows_pending);
    assert!(
        first.lights[0].terms.diffuse.max_element() > 0.0,
        "no v yet"
    );
    let under = inspect(&mut v, Vec3::new(0.5, 0.0, 0.5));
    assert!(!v.shadows_pending());
    assert_eq!(under.lights[0].visible, Some(0.0));
    assert_eq!(under.lights[0].terms.diffuse, Vec3::ZERO);
    assert!(under.lights[0].terms.ambient.max_element() > 0.0);
    assert_eq!(under.lights[1].visible, None);
    assert!(under.lights[1].terms.diffuse.max_element() > 0.0);
    // The ground's own colour is the material there.
    assert_eq!(under.material.diffuse, Vec3::new(0.5, 0.25, 0.125));
    // Near a corner, beyond the cube's shadow: fully lit, the sum as without shadows.
    let out = inspect(&mut v, Vec3::new(0.02, 0.02, 0.96));
    assert_eq!(out.lights[0].visible, Some(1.0));
    assert!(out.lights[0].terms.diffuse.max_element() > 0.1);
    let terms: Vec3 = out.lights.iter().map(|l| l.terms.sum()).sum();
    assert_eq!(out.sum, terms);
    assert!(v.inspector_comments().contains("visibility = 1"));
    // A light turned (a drag, or an orbit with lights that follow the
    // camera): new maps, in the background again; a saved scene waits for
    // them and records the visibility.
    if let Some(l) = v.scene.lights.as_mut() {
        l[0].direction = [0.0, -1.0, 0.1];
    }
    v.picked = Some(meshlight_viewer::Picked {
        triangle: ground,
        bary: Vec3::new(0.5, 0.0, 0.5),
        pixel: (0.0, 0.0),
    });
    assert!(
        v.inspection(&v.settings().unwrap())
            .expect("inspection")
            .0
            .shadows_pending
    );
    assert!(v.inspector_comments().contains("visibility = 0,"));
    assert!(!v.shadows_pending());
    assert!(
        !v.inspection(&v.settings().unwrap())
            .expect("inspection")
            .0
            .shadows_pending
    );
    // A build in flight shares the mesh with its thread (no copy of it):
    // taking the ground off meanwhile waits for the build, then changes
    // the mesh in place. A big map keeps the build going long enough.
    v.scene.render.shadow_map_size = 4096;
    if let Some(l) = v.scene.lights.as_mut() {
        l[0].direction = [0.0, -1.0, 0.2];
    }
    assert!(
        v.inspection(&v.settings().unwrap())
            .expect("inspection")
            .0
            .shadows_pending
    );
    let shared = std::sync::Arc::as_ptr(&v.mesh.as_ref().unwrap().loaded.prepared);
    // The ground comes off again: the mesh as it was.
    v.scene.render.ground = false;
    assert!(v.poll_jobs().changed);
    let m = v.mesh.as_ref().unwrap();
    assert!(
        std::sync::Arc::as_ptr(&m.loaded.prepared) == shared,
        "the mesh was copied"
    );
    assert_eq!(std::sync::Arc::strong_count(&m.loaded.prepared), 1);
    assert!(!v.shadows_pending());
    assert_eq!(m.loaded.prepared.tri.triangle_count(), triangles);
    assert_eq!(m.loaded.prepared.tri.positions.len(), vertices);
    assert!(v.settings().unwrap().cull);
}

/// A 3D Gaussian Splatting capture (the corpus's train-1000): the viewer
/// keeps its splats to draw in place of the cloud, frames it as `render`
/// does (its robust sphere), turns its up to -y unless the scene or a
/// flag named one, and W A S D Q E fly instead of toggling overlays and
/// adding lights.
#[test]
fn a_splat_scene_is_shown_as_splats_and_flown_through() {
    let bytes = std::fs::read(meshlight_testkit::corpus(
        "loaders_gl/gaussian_train-1000.ply",
    ))
    .unwrap();
    let open = |up_given: bool| {
        let mut scene = Scene::default();
        scene.render.width = 200;
        scene.render.height = 150;
        let mut v = Viewer::new(&scene, "meshlight".into(), false, false);
        v.up_given = up_given;
        v.open(Source::Bytes(
            "train.ply".into(),
            std::sync::Arc::new(bytes.clone()),
        ));
        settle(&mut v);
        assert!(v.mesh.is_some(), "{:?}", v.message);
        v
    };
    let mut v = open(false);
    let g = v.splats().expect("the splats are kept").clone();
    assert_eq!((g.len(), g.sh_degree), (1000, 3));
    assert_eq!(v.scene.camera.up, [0.0, -1.0, 0.0]);
    let m = &v.mesh.as_ref().unwrap().loaded;
    assert_eq!(
        m.prepared.sphere,
        meshlight_pipeline::splats::splat_sphere(&g)
    );
    // No normals are estimated for the centres (they would not be used).
    assert_eq!(m.normals.estimate, meshlight_scene::Auto::Off);
    assert_eq!(open(true).scene.camera.up, [0.0, 1.0, 0.0]);

    let lights = v.scene.light_sections().len();
    let (eye, target) = (v.orbit.eye(), v.orbit.target);
    let forward = (target - eye).normalize();
    let step = 0.1 * v.orbit.distance;
    assert_eq!(v.key(&char_key("w")), Effect::Redraw);
    assert!((v.orbit.eye() - (eye + forward * step)).length() < 1e-4 * step.max(1.0));
    assert!(!v.show.wire, "W flies, it does not toggle the wireframe");
    v.key(&char_key("d"));
    let right = forward.cross(v.orbit.up()).normalize();
    assert!((v.orbit.eye() - (eye + (forward + right) * step)).length() < 1e-4 * step.max(1.0));
    v.key(&char_key("a"));
    v.key(&char_key("s"));
    assert!((v.orbit.eye() - eye).length() < 1e-4 * step.max(1.0));
    assert_eq!(
        v.scene.light_sections().len(),
        lights,
        "A flies, it adds no light"
    );
    v.key(&char_key("e"));
    assert!(((v.orbit.eye() - eye).dot(v.orbit.up()) - step).abs() < 1e-4 * step.max(1.0));
}
