//! Closed, outward-facing surfaces (whose back faces a renderer may skip).

use glam::Vec3;
use meshlight_mesh::{FaceList, closure};

/// The unit cube as six counter-clockwise (outward) quads.
fn cube() -> (Vec<Vec3>, Vec<u32>) {
    let p = (0..8)
        .map(|i| Vec3::new((i & 1) as f32, ((i >> 1) & 1) as f32, ((i >> 2) & 1) as f32))
        .collect();
    let quads = vec![
        0, 2, 3, 1, // z = 0, seen from -z
        4, 5, 7, 6, // z = 1
        0, 1, 5, 4, // y = 0
        2, 6, 7, 3, // y = 1
        0, 4, 6, 2, // x = 0
        1, 3, 7, 5, // x = 1
    ];
    (p, quads)
}

fn offsets(n: usize, k: u32) -> Vec<u32> {
    (0..=n as u32).map(|i| i * k).collect()
}

#[test]
fn a_cube_is_closed_outwards_with_volume_one() {
    let (p, q) = cube();
    let o = offsets(6, 4);
    let c = closure(&p, FaceList::polygons(&o, &q));
    assert!(c.closed && c.back_faces_hidden());
    assert!((c.volume - 1.0).abs() < 1e-9, "{}", c.volume);
    // Fanned into triangles it is the same surface.
    let tris: Vec<u32> = q
        .chunks(4)
        .flat_map(|f| [f[0], f[1], f[2], f[0], f[2], f[3]])
        .collect();
    let t = closure(&p, FaceList::triangles(&tris));
    assert!(t.back_faces_hidden() && (t.volume - 1.0).abs() < 1e-9);
}

#[test]
fn open_flipped_inconsistent_and_non_manifold_meshes_are_not() {
    let (p, q) = cube();
    // A face missing: open.
    let o5 = offsets(5, 4);
    assert!(!closure(&p, FaceList::polygons(&o5, &q[..20])).closed);
    // Every face reversed: closed, but facing inwards.
    let rev: Vec<u32> = q.chunks(4).flat_map(|f| f.iter().rev().copied()).collect();
    let o = offsets(6, 4);
    let c = closure(&p, FaceList::polygons(&o, &rev));
    assert!(c.closed && c.volume < 0.0 && !c.back_faces_hidden());
    // One face reversed: its edges run the same way as their neighbours'.
    let mut one = q.clone();
    one[..4].reverse();
    assert!(!closure(&p, FaceList::polygons(&o, &one)).closed);
    // A face added twice (both ways): edges shared by more than two faces.
    let mut extra = q.clone();
    extra.extend([0, 2, 3, 1, 1, 3, 2, 0]);
    let o8 = offsets(8, 4);
    assert!(!closure(&p, FaceList::polygons(&o8, &extra)).closed);
    // A degenerate face (a repeated corner) is not a closed surface's.
    let mut degenerate = q;
    degenerate[3] = degenerate[2];
    assert!(!closure(&p, FaceList::polygons(&o, &degenerate)).closed);
    // Nothing at all.
    assert!(!closure(&p, FaceList::triangles(&[])).closed);
}
