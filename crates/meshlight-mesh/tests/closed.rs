//! Closed, outward-facing surfaces (whose back faces a renderer may skip).

use glam::Vec3;
use meshlight_mesh::{FaceList, closure, plan_orientation};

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
    assert_eq!((c.pieces, c.inward_pieces), (1, 0));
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
    assert_eq!((c.pieces, c.inward_pieces), (1, 1));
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

/// Two cubes apart, one wound inwards: the total volume is positive when the
/// outward one is bigger, but the inward one shows its back faces from
/// outside, so back faces are not hidden. Both outwards, they are.
#[test]
fn a_piece_wound_inwards_keeps_back_faces_visible_whatever_the_total() {
    let (p, q) = cube();
    let o = offsets(12, 4);
    // Piece A: the unit cube; piece B: a cube three times as big, far away,
    // on vertices 8..16.
    let mut pts = p.clone();
    pts.extend(p.iter().map(|v| *v * 3.0 + Vec3::new(10.0, 0.0, 0.0)));
    let big: Vec<u32> = q.iter().map(|i| i + 8).collect();
    let both_out: Vec<u32> = q.iter().copied().chain(big.iter().copied()).collect();
    let c = closure(&pts, FaceList::polygons(&o, &both_out));
    assert!(c.closed && c.back_faces_hidden(), "{c:?}");
    assert_eq!((c.pieces, c.inward_pieces), (2, 0));
    assert!((c.volume - 28.0).abs() < 1e-9);
    // The small cube reversed: total 27 - 1 = 26 > 0, yet not hidden.
    let small_in: Vec<u32> = q
        .chunks(4)
        .flat_map(|f| f.iter().rev().copied())
        .chain(big.iter().copied())
        .collect();
    let c = closure(&pts, FaceList::polygons(&o, &small_in));
    assert!(c.closed && c.volume > 0.0, "{c:?}");
    assert_eq!((c.pieces, c.inward_pieces), (2, 1));
    assert!(!c.back_faces_hidden());
    // An unused vertex between the pieces changes nothing.
    let mut gap = p.clone();
    gap.push(Vec3::splat(-5.0));
    gap.extend(p.iter().map(|v| *v * 3.0 + Vec3::new(10.0, 0.0, 0.0)));
    let shifted: Vec<u32> = small_in
        .iter()
        .map(|&i| if i >= 8 { i + 1 } else { i })
        .collect();
    let c = closure(&gap, FaceList::polygons(&o, &shifted));
    assert_eq!((c.pieces, c.inward_pieces), (2, 1));
}

/// Whether every edge is shared by exactly two faces that run it opposite
/// ways, with a map of directed edges: the plain definition.
fn reference_closed(faces: &[Vec<u32>]) -> bool {
    let mut seen = std::collections::HashMap::new();
    for f in faces {
        for k in 0..f.len() {
            let (a, b) = (f[k], f[(k + 1) % f.len()]);
            if a == b {
                return false;
            }
            *seen.entry((a, b)).or_insert(0) += 1;
        }
    }
    !seen.is_empty()
        && seen
            .iter()
            .all(|(&(a, b), &k)| k == 1 && seen.get(&(b, a)) == Some(&1))
}

/// A closed torus of quads and triangles, then faces removed, flipped,
/// doubled, made degenerate or glued to a third face: `closed` agrees with
/// the plain definition every time.
#[test]
fn closed_agrees_with_a_map_of_directed_edges() {
    let (rows, cols) = (12u32, 17u32);
    let at = |i: u32, j: u32| (i % rows) * cols + j % cols;
    let p: Vec<Vec3> = (0..rows * cols)
        .map(|k| {
            let (i, j) = (k / cols, k % cols);
            let (u, v) = (
                i as f32 / rows as f32 * std::f32::consts::TAU,
                j as f32 / cols as f32 * std::f32::consts::TAU,
            );
            Vec3::new(
                (2.0 + v.cos()) * u.cos(),
                (2.0 + v.cos()) * u.sin(),
                v.sin(),
            )
        })
        .collect();
    let mut base: Vec<Vec<u32>> = Vec::new();
    for i in 0..rows {
        for j in 0..cols {
            let q = [at(i, j), at(i + 1, j), at(i + 1, j + 1), at(i, j + 1)];
            if (i + j) % 3 == 0 {
                base.push(vec![q[0], q[1], q[2]]);
                base.push(vec![q[0], q[2], q[3]]);
            } else {
                base.push(q.to_vec());
            }
        }
    }
    let check = |faces: &[Vec<u32>], what: &str| {
        let offsets: Vec<u32> = std::iter::once(0)
            .chain(faces.iter().scan(0, |s, f| {
                *s += f.len() as u32;
                Some(*s)
            }))
            .collect();
        let flat: Vec<u32> = faces.iter().flatten().copied().collect();
        let c = closure(&p, FaceList::polygons(&offsets, &flat));
        assert_eq!(c.closed, reference_closed(faces), "{what}");
        c.closed
    };
    assert!(check(&base, "whole"));
    let mut open = 0;
    for k in (0..base.len()).step_by(7) {
        let mut m = base.clone();
        m.remove(k);
        open += usize::from(!check(&m, "removed"));
        let mut m = base.clone();
        m[k].reverse();
        open += usize::from(!check(&m, "flipped"));
        let mut m = base.clone();
        m.push(base[k].clone());
        open += usize::from(!check(&m, "doubled"));
        let mut m = base.clone();
        m[k][1] = m[k][0];
        open += usize::from(!check(&m, "degenerate"));
        let mut m = base.clone();
        m.push(vec![base[k][0], base[k][1], 0]);
        check(&m, "a third face on an edge");
    }
    assert!(open > 100, "the broken meshes are open: {open}");
}

/// Two apexes of twelve edges each (more than the few that are tested side
/// by side), numbered first so that their edges run up: a closed double
/// cone, then every pair of its faces removed, and faces flipped. Both the
/// closure check and the orientation's one-pass plan agree with the plain
/// definition every time.
#[test]
fn vertices_with_many_edges_agree_with_a_map_of_directed_edges() {
    let k = 12u32;
    let ring = |i: u32| 2 + i % k;
    let mut p = vec![Vec3::Z, -Vec3::Z];
    p.extend((0..k).map(|i| {
        let a = i as f32 / k as f32 * std::f32::consts::TAU;
        Vec3::new(a.cos(), a.sin(), 0.0)
    }));
    let mut base: Vec<Vec<u32>> = Vec::new();
    for i in 0..k {
        base.push(vec![0, ring(i), ring(i + 1)]);
        base.push(vec![1, ring(i + 1), ring(i)]);
    }
    // The plan's closure is the oriented surface's: a flipped face is
    // turned back, so only the removals are asked of it.
    let check = |faces: &[Vec<u32>], what: &str, plan_too: bool| {
        let flat: Vec<u32> = faces.iter().flatten().copied().collect();
        let want = reference_closed(faces);
        let c = closure(&p, FaceList::triangles(&flat));
        assert_eq!(c.closed, want, "{what}: closure");
        if plan_too {
            let plan = plan_orientation(&p, FaceList::triangles(&flat), None);
            assert_eq!(plan.closure.closed, want, "{what}: orientation");
        }
        want
    };
    assert!(check(&base, "whole", true));
    let mut open = 0;
    for a in 0..base.len() {
        for b in a + 1..base.len() {
            let mut m = base.clone();
            m.remove(b);
            m.remove(a);
            open += usize::from(!check(&m, &format!("without {a} and {b}"), true));
        }
        let mut m = base.clone();
        m[a].reverse();
        open += usize::from(!check(&m, &format!("{a} flipped"), false));
    }
    assert_eq!(open, 276 + 24, "every broken cone is open");

    // Five tetrahedra sharing the edge 0 - 1: each is closed, but together
    // they use that edge five times each way, seen only at its two ends
    // (fifteen edges each; the others have three).
    let mut q = vec![Vec3::ZERO, Vec3::X];
    let mut book: Vec<Vec<u32>> = Vec::new();
    for j in 0..5u32 {
        let a = j as f32;
        q.push(Vec3::new(0.5, a.cos(), a.sin()));
        q.push(Vec3::new(0.5, a.cos() + 0.1, a.sin() - 0.2));
        let (t2, t3) = (2 + 2 * j, 3 + 2 * j);
        book.extend([
            vec![0, 1, t2],
            vec![0, t3, 1],
            vec![0, t2, t3],
            vec![1, t3, t2],
        ]);
    }
    let flat: Vec<u32> = book.iter().flatten().copied().collect();
    assert!(!reference_closed(&book));
    assert!(reference_closed(&book[..4]));
    assert!(!closure(&q, FaceList::triangles(&flat)).closed, "the book");
    assert!(
        closure(&q, FaceList::triangles(&flat[..12])).closed,
        "one tetrahedron"
    );
}
