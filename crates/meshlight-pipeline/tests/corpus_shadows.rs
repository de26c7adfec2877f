//! No shadow acne on the corpus's closed models (issue 17): each one
//! prepared with the default scene and every light casting shadows, its
//! shadow maps checked at the mesh's own vertices against an exact ray cast
//! to the light. A vertex the light reaches (nothing between it and the
//! light, its normal well towards the light) must be lit by its map; acne is
//! the surface shadowing itself there. The reverse (a ray that hits
//! something, a map that says lit) is light leaking through, checked too.
//! Near a real shadow's edge the filter may fall either way, so a small
//! share of disagreements is allowed; acne darkens whole lit sides.

use glam::Vec3;
use meshlight_pipeline::{Timings, frame_settings, prepare, read_poly};
use meshlight_raster::{ShadowSource, build_maps};
use meshlight_scene::Scene;
use rayon::prelude::*;

use meshlight_testkit::corpus_dir;

/// The ray `o + t d` (t in (tmin, tmax)) hits triangle `abc` (Moller-Trumbore).
fn hits(o: Vec3, d: Vec3, [a, b, c]: [Vec3; 3], tmin: f32, tmax: f32) -> bool {
    let (e1, e2) = (b - a, c - a);
    let p = d.cross(e2);
    let det = e1.dot(p);
    if det.abs() < 1e-12 {
        return false;
    }
    let inv = 1.0 / det;
    let s = o - a;
    let u = s.dot(p) * inv;
    if !(0.0..=1.0).contains(&u) {
        return false;
    }
    let q = s.cross(e1);
    let v = d.dot(q) * inv;
    if v < 0.0 || u + v > 1.0 {
        return false;
    }
    let t = e2.dot(q) * inv;
    t > tmin && t < tmax
}

#[test]
fn the_corpus_closed_models_have_no_shadow_acne() {
    let dir = corpus_dir();
    let manifest = std::fs::read_to_string(dir.join("MANIFEST.tsv")).unwrap();
    let mut scene = Scene::default();
    let mut lights = scene.light_sections();
    for l in &mut lights {
        l.shadows = true;
    }
    scene.lights = Some(lights);
    let mut report = Vec::new();
    let mut models = 0;
    for line in manifest.lines().skip(1) {
        let file = line.split('\t').next().unwrap();
        if file.starts_with("malformed/") {
            continue;
        }
        let Ok(bytes) = std::fs::read(dir.join(file)) else {
            continue;
        };
        let Ok((poly, _, _)) = read_poly(&bytes, &meshlight_ply::ReadOptions::new()) else {
            continue;
        };
        // The brute-force rays cost vertices x triangles: the corpus's
        // closed models are small enough, the bunny-sized ones too.
        if poly.face_count() == 0 || poly.face_count() > 120_000 {
            continue;
        }
        let Ok(prepared) = prepare(poly, &scene, &mut Timings::new()) else {
            continue;
        };
        if !prepared.closed_outward || prepared.tri.triangle_count() < 4 {
            continue;
        }
        let Some(normals) = prepared.normals.as_ref() else {
            continue;
        };
        models += 1;
        let s = frame_settings(&prepared, &scene, scene.camera.azimuth);
        let sh = s.shadows.as_ref().expect("every light casts shadows");
        let tri = &prepared.tri;
        let maps = build_maps(&tri.positions, &tri.indices, s.model, &s.lights, sh);
        let world: Vec<Vec3> = tri
            .positions
            .iter()
            .map(|&p| s.model.transform_point3(p))
            .collect();
        let triangles: Vec<[Vec3; 3]> = tri
            .triangles()
            .iter()
            .map(|t| t.map(|i| world[i as usize]))
            .collect();
        let normal_matrix = s.normal_matrix();
        let radius = sh.bounds.1;
        // Up to 400 vertices that faces use, spread over the mesh.
        let mut used = vec![false; world.len()];
        for &i in &tri.indices {
            used[i as usize] = true;
        }
        let used: Vec<usize> = (0..world.len()).filter(|&i| used[i]).collect();
        let step = used.len().div_ceil(400).max(1);
        let samples: Vec<usize> = used.iter().copied().step_by(step).collect();
        let (acne, leaks, checked) = samples
            .par_iter()
            .map(|&i| {
                let p = world[i];
                let n = (normal_matrix * normals[i]).normalize_or_zero();
                let (mut acne, mut leaks, mut checked) = (0u32, 0u32, 0u32);
                for map in maps.iter().flatten() {
                    let frame = map.frame();
                    let light = frame.source_at(p);
                    if light.dot(n) < 0.3 {
                        continue;
                    }
                    let far = match frame.source {
                        ShadowSource::Direction(_) => f32::INFINITY,
                        ShadowSource::Position(at) => at.distance(p),
                    };
                    let blocked = triangles
                        .iter()
                        .any(|&t| hits(p, light, t, 1e-3 * radius, far));
                    let v = map.visibility(p, n);
                    checked += 1;
                    if !blocked && v < 0.5 {
                        acne += 1;
                    }
                    if blocked && v > 0.5 {
                        leaks += 1;
                    }
                }
                (acne, leaks, checked)
            })
            .reduce(|| (0, 0, 0), |a, b| (a.0 + b.0, a.1 + b.1, a.2 + b.2));
        report.push(format!(
            "{file}: {} triangles, {checked} lit vertex-lights, {acne} acne, {leaks} leaks",
            tri.triangle_count()
        ));
        // At most 2% either way (edges of real shadows), and never none checked.
        assert!(
            checked > 0 && acne * 50 <= checked && leaks * 50 <= checked,
            "{}",
            report.join("\n")
        );
    }
    eprintln!("{}", report.join("\n"));
    // Six today: ant, big_dodge, cow, footbones, tommygun, the Draco cube.
    assert!(
        models >= 6,
        "{models} closed models:\n{}",
        report.join("\n")
    );
}
