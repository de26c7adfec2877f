//! Orientation at load: consistent winding in every piece, pieces facing out.

mod common;

use glam::Vec3;
use meshlight_mesh::{FaceList, PolyMesh, VertexAttributes, closure, plan_orientation};

/// A closed torus (major radius 1, minor 0.35) of `nu` x `nv` quads split
/// into triangles, wound counter-clockwise seen from outside, with its exact
/// outward normals.
fn torus(nu: u32, nv: u32) -> (Vec<Vec3>, Vec<u32>, Vec<Vec3>) {
    let (big, small) = (1.0f32, 0.35f32);
    let mut p = Vec::new();
    let mut n = Vec::new();
    for i in 0..nu {
        let u = i as f32 / nu as f32 * std::f32::consts::TAU;
        for j in 0..nv {
            let v = j as f32 / nv as f32 * std::f32::consts::TAU;
            let dir = Vec3::new(u.cos() * v.cos(), u.sin() * v.cos(), v.sin());
            let ring = Vec3::new(u.cos(), u.sin(), 0.0) * big;
            p.push(ring + dir * small);
            n.push(dir);
        }
    }
    let at = |i: u32, j: u32| (i % nu) * nv + (j % nv);
    let mut t = Vec::new();
    for i in 0..nu {
        for j in 0..nv {
            let (a, b, c, d) = (at(i, j), at(i + 1, j), at(i + 1, j + 1), at(i, j + 1));
            t.extend_from_slice(&[a, b, c, a, c, d]);
        }
    }
    (p, t, n)
}

/// Signed volume of a triangle soup (fans from the origin).
fn volume(p: &[Vec3], t: &[u32]) -> f32 {
    t.chunks_exact(3)
        .map(|f| {
            let (a, b, c) = (p[f[0] as usize], p[f[1] as usize], p[f[2] as usize]);
            a.dot(b.cross(c)) / 6.0
        })
        .sum()
}

fn flip(t: &mut [u32], f: usize) {
    t.swap(3 * f + 1, 3 * f + 2);
}

/// A small deterministic generator (xorshift), so the flipped faces are the
/// same on every run.
fn pick(seed: &mut u64) -> u64 {
    *seed ^= *seed << 13;
    *seed ^= *seed >> 7;
    *seed ^= *seed << 17;
    *seed
}

#[test]
fn a_reversed_torus_is_turned_outwards_face_by_face() {
    let (p, good, _) = torus(24, 12);
    assert!(volume(&p, &good) > 0.0);
    let mut bad = good.clone();
    for f in 0..good.len() / 3 {
        flip(&mut bad, f);
    }
    let plan = plan_orientation(&p, FaceList::triangles(&bad), None);
    assert_eq!(plan.report.pieces, 1);
    assert_eq!(plan.report.flipped_faces, good.len() / 3);
    assert_eq!(plan.report.inconsistent_pieces, 0);
    plan.apply(None, &mut bad);
    assert_eq!(bad, good);
    assert!(plan.closure.back_faces_hidden());
    assert_eq!(plan.closure, {
        let mut c = closure(&p, FaceList::triangles(&good));
        // closure counts vertex-connected pieces; one here too.
        c.volume = plan.closure.volume;
        c
    });
    assert!((plan.closure.volume as f32 - volume(&p, &good)).abs() < 1e-4);
}

#[test]
fn thirty_percent_flipped_at_random_comes_back_exactly() {
    let (p, good, _) = torus(32, 16);
    let nf = good.len() / 3;
    let mut bad = good.clone();
    let mut seed = 0x9e37_79b9_7f4a_7c15u64;
    let mut flipped = 0;
    for f in 0..nf {
        if pick(&mut seed) % 100 < 30 {
            flip(&mut bad, f);
            flipped += 1;
        }
    }
    assert!(flipped > nf / 4);
    // The file as it is: not closed (neighbours disagree).
    assert!(!closure(&p, FaceList::triangles(&bad)).closed);
    let plan = plan_orientation(&p, FaceList::triangles(&bad), None);
    assert_eq!(plan.report.flipped_faces, flipped);
    plan.apply(None, &mut bad);
    assert_eq!(bad, good);
    assert!(plan.closure.back_faces_hidden());
}

#[test]
fn the_majority_winding_loses_to_the_volume_of_a_closed_piece() {
    // 70% flipped: the majority is inward, the volume decides.
    let (p, good, _) = torus(16, 8);
    let nf = good.len() / 3;
    let mut bad = good.clone();
    let mut seed = 12345u64;
    let mut kept = 0;
    for f in 0..nf {
        if pick(&mut seed) % 100 < 70 {
            flip(&mut bad, f);
        } else {
            kept += 1;
        }
    }
    let plan = plan_orientation(&p, FaceList::triangles(&bad), None);
    assert_eq!(plan.report.flipped_faces, nf - kept);
    plan.apply(None, &mut bad);
    assert_eq!(bad, good);
}

#[test]
fn a_mirrored_piece_inside_a_closed_mesh_is_turned_alone() {
    // Two tori side by side; the second is wound inwards.
    let (p, t, _) = torus(16, 8);
    let nv = p.len() as u32;
    let mut pos = p.clone();
    pos.extend(p.iter().map(|v| *v + Vec3::new(5.0, 0.0, 0.0)));
    let mut good = t.clone();
    good.extend(t.iter().map(|i| i + nv));
    let mut bad = good.clone();
    let nf = t.len() / 3;
    for f in nf..2 * nf {
        flip(&mut bad, f);
    }
    // The file as it is is closed, and the mirrored piece shows back faces.
    let before = closure(&pos, FaceList::triangles(&bad));
    assert!(before.closed && !before.back_faces_hidden());
    let plan = plan_orientation(&pos, FaceList::triangles(&bad), None);
    assert_eq!(plan.report.pieces, 2);
    assert_eq!(plan.report.flipped_faces, nf);
    plan.apply(None, &mut bad);
    assert_eq!(bad, good);
    assert!(plan.closure.back_faces_hidden());
}

/// A flat grid of `n` x `n` quads in z = 0 as triangles, wound clockwise
/// seen from +z (its computed normals point to -z).
fn grid(n: u32) -> (Vec<Vec3>, Vec<u32>) {
    let mut p = Vec::new();
    for j in 0..=n {
        for i in 0..=n {
            p.push(Vec3::new(i as f32, j as f32, 0.0));
        }
    }
    let at = |i: u32, j: u32| j * (n + 1) + i;
    let mut t = Vec::new();
    for j in 0..n {
        for i in 0..n {
            let (a, b, c, d) = (at(i, j), at(i + 1, j), at(i + 1, j + 1), at(i, j + 1));
            t.extend_from_slice(&[a, c, b, a, d, c]);
        }
    }
    (p, t)
}

#[test]
fn an_open_piece_follows_the_file_normals_or_stays_as_it_is() {
    let (p, cw) = grid(6);
    let nf = cw.len() / 3;
    // Normals towards +z vote against the clockwise winding: every face flips.
    let up = vec![Vec3::Z; p.len()];
    let plan = plan_orientation(&p, FaceList::triangles(&cw), Some(&up));
    assert_eq!(plan.report.flipped_faces, nf);
    assert_eq!(plan.report.normals_disagree, 0);
    assert!(!plan.closure.closed);
    let mut t = cw.clone();
    plan.apply(None, &mut t);
    let n = meshlight_mesh::face_normal(&p, &t[0..3]);
    assert!(n.z > 0.0);
    // Normals towards -z agree: nothing flips.
    let down = vec![-Vec3::Z; p.len()];
    let plan = plan_orientation(&p, FaceList::triangles(&cw), Some(&down));
    assert_eq!(plan.report.flipped_faces, 0);
    assert!(plan.flip.is_empty());
    // No normals: an open piece keeps its winding.
    let plan = plan_orientation(&p, FaceList::triangles(&cw), None);
    assert_eq!(plan.report.flipped_faces, 0);
    // No normals, one face flipped: it alone comes back.
    let mut one = cw.clone();
    flip(&mut one, 7);
    let plan = plan_orientation(&p, FaceList::triangles(&one), None);
    assert_eq!(plan.report.flipped_faces, 1);
    assert!(plan.flip[7]);
    plan.apply(None, &mut one);
    assert_eq!(one, cw);
}

#[test]
fn a_closed_piece_with_inward_normals_is_reported() {
    let (p, t, n) = torus(12, 6);
    let inward: Vec<Vec3> = n.iter().map(|v| -*v).collect();
    let plan = plan_orientation(&p, FaceList::triangles(&t), Some(&inward));
    assert_eq!(plan.report.flipped_faces, 0);
    assert_eq!(plan.report.normals_disagree, 1);
    let plan = plan_orientation(&p, FaceList::triangles(&t), Some(&n));
    assert_eq!(plan.report.normals_disagree, 0);
}

#[test]
fn a_moebius_strip_is_left_as_it_is_and_reported() {
    // A strip of quads (as triangle pairs) whose ends join with a half twist.
    let k = 24u32;
    let mut p = Vec::new();
    for i in 0..k {
        let u = i as f32 / k as f32 * std::f32::consts::TAU;
        let (c, s) = (u.cos(), u.sin());
        for w in [-0.3f32, 0.3] {
            let h = u / 2.0;
            let r = 1.0 + w * h.cos();
            p.push(Vec3::new(r * c, r * s, w * h.sin()));
        }
    }
    let mut t = Vec::new();
    for i in 0..k {
        let (a, b) = (2 * i, 2 * i + 1);
        // The last quad joins the first column the other way round.
        let (c, d) = if i + 1 == k {
            (1, 0)
        } else {
            (2 * i + 2, 2 * i + 3)
        };
        t.extend_from_slice(&[a, c, d, a, d, b]);
    }
    let plan = plan_orientation(&p, FaceList::triangles(&t), None);
    assert_eq!(plan.report.pieces, 1);
    assert_eq!(plan.report.inconsistent_pieces, 1);
    assert_eq!(plan.report.flipped_faces, 0);
    assert!(!plan.closure.closed);
    // Cut open, the same strip is orientable.
    let open = &t[..t.len() - 6];
    let plan = plan_orientation(&p, FaceList::triangles(open), None);
    assert_eq!(plan.report.inconsistent_pieces, 0);
}

#[test]
fn a_non_manifold_edge_joins_nothing() {
    // Three triangles on the edge 0-1, one of them wound the other way.
    let p = vec![
        Vec3::ZERO,
        Vec3::X,
        Vec3::new(0.5, 1.0, 0.0),
        Vec3::new(0.5, -1.0, 0.0),
        Vec3::new(0.5, 0.0, 1.0),
    ];
    let t = vec![0, 1, 2, 1, 0, 3, 0, 1, 4];
    let plan = plan_orientation(&p, FaceList::triangles(&t), None);
    assert_eq!(plan.report.pieces, 3);
    assert_eq!(plan.report.non_manifold_pieces, 3);
    assert_eq!(plan.report.flipped_faces, 0);
}

#[test]
fn polygons_flip_keeping_their_first_corner() {
    // The unit cube as six quads, all wound inwards.
    let p: Vec<Vec3> = (0..8)
        .map(|i| Vec3::new((i & 1) as f32, ((i >> 1) & 1) as f32, ((i >> 2) & 1) as f32))
        .collect();
    let out = vec![
        0, 2, 3, 1, 4, 5, 7, 6, 0, 1, 5, 4, 2, 6, 7, 3, 0, 4, 6, 2, 1, 3, 7, 5,
    ];
    let inward: Vec<u32> = out
        .chunks_exact(4)
        .flat_map(|q| [q[0], q[3], q[2], q[1]])
        .collect();
    let offsets: Vec<u32> = (0..=6).map(|i| i * 4).collect();
    let mut mesh = PolyMesh::from_buffers(
        p.clone(),
        offsets.clone(),
        inward,
        VertexAttributes::default(),
    )
    .unwrap();
    let plan = mesh.orient();
    assert_eq!(plan.report.flipped_faces, 6);
    assert_eq!(mesh.face_indices(), &out[..]);
    assert!(plan.closure.back_faces_hidden());
    assert!((plan.closure.volume - 1.0).abs() < 1e-9);
    // Orienting again changes nothing.
    assert_eq!(mesh.orient().report.flipped_faces, 0);
}

#[test]
fn the_closure_it_reports_matches_the_closure_check() {
    // Closed, open, and closed-but-mirrored meshes: after the plan, the
    // closure equals what the separate check says of the oriented faces.
    let (p, t, _) = torus(10, 7);
    let (g, gt) = grid(4);
    let cases: Vec<(Vec<Vec3>, Vec<u32>)> = vec![(p.clone(), t.clone()), (g, gt), {
        let mut r = t.clone();
        for f in (0..t.len() / 3).step_by(3) {
            flip(&mut r, f);
        }
        (p.clone(), r)
    }];
    for (p, mut t) in cases {
        let plan = plan_orientation(&p, FaceList::triangles(&t), None);
        plan.apply(None, &mut t);
        let c = closure(&p, FaceList::triangles(&t));
        assert_eq!(plan.closure.closed, c.closed);
        assert_eq!(plan.closure.back_faces_hidden(), c.back_faces_hidden());
        assert!((plan.closure.volume - c.volume).abs() < 1e-6);
    }
}

#[test]
fn the_corpus_closed_outward_models_are_never_flipped() {
    // Every corpus mesh that reads: a closed model whose pieces all face
    // out keeps every face; an oriented mesh is stable (orienting twice
    // flips nothing more), and a closed one ends facing outwards.
    let dir = common::corpus_dir();
    let manifest = std::fs::read_to_string(dir.join("MANIFEST.tsv")).unwrap();
    let (mut closed_ok, mut meshes) = (0, 0);
    for line in manifest.lines().skip(1) {
        let file = line.split('\t').next().unwrap();
        if file.starts_with("malformed/") {
            continue;
        }
        let Ok(bytes) = std::fs::read(dir.join(file)) else {
            continue;
        };
        let Ok((_, ply, _)) = meshlight_ply::read_mesh(&bytes, &meshlight_ply::ReadOptions::new())
        else {
            continue;
        };
        let Ok((mut mesh, _)) = PolyMesh::from_ply_skipping_non_finite(ply) else {
            continue;
        };
        if mesh.face_count() == 0 {
            continue;
        }
        meshes += 1;
        let before = closure(mesh.positions(), mesh.faces());
        let plan = mesh.orient();
        if before.back_faces_hidden() {
            closed_ok += 1;
            assert_eq!(plan.report.flipped_faces, 0, "{file}");
            assert!(plan.flip.is_empty(), "{file}");
        }
        assert_eq!(mesh.orient().report.flipped_faces, 0, "{file}: not stable");
        let after = closure(mesh.positions(), mesh.faces());
        assert_eq!(after.closed, plan.closure.closed, "{file}");
        if plan.closure.closed && plan.report.inconsistent_pieces == 0 {
            assert!(after.volume > 0.0, "{file}: {after:?}");
        }
    }
    assert!(
        meshes > 80 && closed_ok > 10,
        "{meshes} meshes, {closed_ok} closed"
    );
}
