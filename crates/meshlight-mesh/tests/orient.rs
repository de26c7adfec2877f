//! Orientation at load: consistent winding in every piece, pieces facing out.

mod common;

use glam::Vec3;
use meshlight_mesh::{FaceList, OrientPlan, PolyMesh, VertexAttributes, closure, plan_orientation};

/// A closed torus (major radius 1, minor 0.35) of `nu` x `nv` quads split
/// into triangles, wound counter-clockwise seen from outside, with its exact
/// outward normals.
fn torus(nu: u32, nv: u32) -> (Vec<Vec3>, Vec<u32>, Vec<Vec3>) {
    let t = meshlight_testkit::torus(nu, nv, 0.35);
    let indices = t.indices();
    (t.positions, indices, t.normals)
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

/// A strip of `k` x `m` quads (as triangle pairs) whose ends join with a
/// half twist, and the number of triangles that close it.
fn moebius(k: u32, m: u32) -> (Vec<Vec3>, Vec<u32>, usize) {
    let id = |i: u32, j: u32| (m + 1) * i + j;
    let mut p = Vec::new();
    for i in 0..k {
        let u = i as f32 / k as f32 * std::f32::consts::TAU;
        let (c, s) = (u.cos(), u.sin());
        for j in 0..=m {
            let w = -0.3 + 0.6 * j as f32 / m as f32;
            let h = u / 2.0;
            let r = 1.0 + w * h.cos();
            p.push(Vec3::new(r * c, r * s, w * h.sin()));
        }
    }
    let mut t = Vec::new();
    for i in 0..k {
        for j in 0..m {
            let (a, b) = (id(i, j), id(i, j + 1));
            // The last quads join the first column the other way round.
            let (c, d) = if i + 1 == k {
                (id(0, m - j), id(0, m - j - 1))
            } else {
                (id(i + 1, j), id(i + 1, j + 1))
            };
            t.extend_from_slice(&[a, c, d, a, d, b]);
        }
    }
    (p, t, 2 * m as usize)
}

#[test]
fn a_moebius_strip_is_left_as_it_is_and_reported() {
    // Two quads wide, so that one cycle of faces can show the twist before
    // the rest of the strip has joined.
    let (p, t, closing) = moebius(24, 2);
    let plan = plan_orientation(&p, FaceList::triangles(&t), None);
    assert_eq!(plan.report.pieces, 1);
    assert_eq!(plan.report.inconsistent_pieces, 1);
    assert_eq!(plan.report.flipped_faces, 0);
    assert!(!plan.closure.closed);
    // Cut open, the same strip is orientable.
    let open = &t[..t.len() - 3 * closing];
    let plan = plan_orientation(&p, FaceList::triangles(open), None);
    assert_eq!(plan.report.inconsistent_pieces, 0);
    // Whatever the order of the faces and the numbers of the vertices: the
    // twist may show before the piece has reached its first face.
    let mut seed = 0x5eed_u64;
    for trial in 0..2000 {
        let mut faces: Vec<[u32; 3]> = t.chunks_exact(3).map(|f| [f[0], f[1], f[2]]).collect();
        let mut label: Vec<u32> = (0..p.len() as u32).collect();
        for i in (1..faces.len()).rev() {
            faces.swap(i, (pick(&mut seed) % (i as u64 + 1)) as usize);
        }
        for i in (1..label.len()).rev() {
            label.swap(i, (pick(&mut seed) % (i as u64 + 1)) as usize);
        }
        let mut q = vec![Vec3::ZERO; p.len()];
        for (v, &l) in label.iter().enumerate() {
            q[l as usize] = p[v];
        }
        let u: Vec<u32> = faces.iter().flatten().map(|&v| label[v as usize]).collect();
        let plan = plan_orientation(&q, FaceList::triangles(&u), None);
        assert_eq!(plan.report.pieces, 1);
        assert_eq!(
            plan.report.inconsistent_pieces, 1,
            "trial {trial}: faces {faces:?}"
        );
        assert_eq!(plan.report.flipped_faces, 0);
        // Left as it is, so its volume is its faces' as they are, whatever
        // the order the union-find met them in.
        let want = f64::from(volume(&q, &u));
        assert!(
            (plan.closure.volume - want).abs() <= 1e-4 * want.abs(),
            "trial {trial}: volume {} against {want}",
            plan.closure.volume
        );
    }
    assert!(
        f64::from(volume(&p, &t)).abs() > 0.05,
        "a strip with a volume to check"
    );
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

/// The plan by the module's rules, the slow way: edges in a map, pieces by
/// a search from each piece's smallest face. Per face: flip; and the
/// report's pieces, flipped faces, inconsistent and non-manifold pieces.
fn reference_plan(p: &[Vec3], faces: &[Vec<u32>]) -> (Vec<bool>, [usize; 4]) {
    use std::collections::HashMap;
    let nf = faces.len();
    let mut uses: HashMap<(u32, u32), Vec<(usize, bool)>> = HashMap::new();
    let (mut open, mut non_manifold) = (vec![false; nf], vec![false; nf]);
    for (f, face) in faces.iter().enumerate() {
        for k in 0..face.len() {
            let (a, b) = (face[k], face[(k + 1) % face.len()]);
            if a == b {
                open[f] = true;
            } else {
                uses.entry((a.min(b), a.max(b)))
                    .or_default()
                    .push((f, a < b));
            }
        }
    }
    // Per face: (neighbour, whether one of the two must flip).
    let mut joins: Vec<Vec<(usize, bool)>> = vec![Vec::new(); nf];
    for u in uses.values() {
        match u[..] {
            [(f, _)] => open[f] = true,
            [(f, df), (g, dg)] => {
                if f != g {
                    joins[f].push((g, df == dg));
                    joins[g].push((f, df == dg));
                }
            }
            _ => {
                for &(f, _) in u {
                    open[f] = true;
                    non_manifold[f] = true;
                }
            }
        }
    }
    let volume = |f: usize| {
        let face = &faces[f];
        let q = |k: usize| p[face[k] as usize].as_dvec3();
        (1..face.len() - 1)
            .map(|k| q(0).dot(q(k).cross(q(k + 1))))
            .sum::<f64>()
    };
    let (mut flip, mut seen, mut parity) = (vec![false; nf], vec![false; nf], vec![false; nf]);
    let mut report = [0usize; 4];
    for root in 0..nf {
        if seen[root] {
            continue;
        }
        report[0] += 1;
        seen[root] = true;
        let (mut stack, mut members, mut twisted) = (vec![root], Vec::new(), false);
        while let Some(f) = stack.pop() {
            members.push(f);
            for &(g, rel) in &joins[f] {
                let want = parity[f] ^ rel;
                if !seen[g] {
                    seen[g] = true;
                    parity[g] = want;
                    stack.push(g);
                } else if parity[g] != want {
                    twisted = true;
                }
            }
        }
        report[3] += usize::from(members.iter().any(|&f| non_manifold[f]));
        if twisted {
            report[2] += 1;
            continue;
        }
        let odd = members.iter().filter(|&&f| parity[f]).count();
        let sign = |t: bool| if t { -1.0 } else { 1.0 };
        let mut turn = 2 * odd > members.len();
        let v: f64 = members.iter().map(|&f| sign(parity[f]) * volume(f)).sum();
        if !members.iter().any(|&f| open[f]) && v * sign(turn) < 0.0 {
            turn = !turn;
        }
        for &f in &members {
            flip[f] = parity[f] != turn;
            report[1] += usize::from(flip[f]);
        }
    }
    (flip, report)
}

/// A plan as [`reference_plan`] gives it: the counts, and a flag per face.
fn as_reference(plan: &OrientPlan, faces: usize) -> ([usize; 4], Vec<bool>) {
    let r = plan.report;
    let counts = [
        r.pieces,
        r.flipped_faces,
        r.inconsistent_pieces,
        r.non_manifold_pieces,
    ];
    if plan.flip.is_empty() {
        (counts, vec![false; faces])
    } else {
        (counts, plan.flip.clone())
    }
}

#[test]
fn the_full_plan_agrees_with_a_search_over_an_edge_map() {
    // A soup that takes every path: a closed torus and an open fan of 40
    // triangles round one vertex (more corners than a vertex's local
    // arrays hold), 30% of their faces flipped, a few faces at random
    // across both (non-manifold edges, joins, one face twice), some faces
    // as quads; in random order, with random vertex numbers.
    let (tp, tt, _) = torus(6, 4);
    let mut seed = 0xfa11_u64;
    for trial in 0..300 {
        let mut p = tp.clone();
        let mut faces: Vec<Vec<u32>> = tt.chunks_exact(3).map(<[u32]>::to_vec).collect();
        let apex = p.len() as u32;
        p.push(Vec3::new(0.0, 0.0, 2.0));
        for i in 0..40 {
            let a = i as f32 / 40.0 * std::f32::consts::TAU;
            p.push(Vec3::new(a.cos(), a.sin(), 1.5));
        }
        let ring = |i: u32| apex + 1 + i % 40;
        for i in 0..40 {
            // Every fifth pair of the fan as one quad.
            if i % 5 == 0 && trial % 2 == 1 {
                faces.push(vec![apex, ring(i), ring(i + 1), ring(i + 2)]);
            } else if !(i % 5 == 1 && trial % 2 == 1) {
                faces.push(vec![apex, ring(i), ring(i + 1)]);
            }
        }
        for f in faces.iter_mut() {
            if pick(&mut seed) % 10 < 3 {
                f.reverse();
            }
        }
        let n = p.len() as u64;
        for _ in 0..pick(&mut seed) % 5 {
            let a = (pick(&mut seed) % n) as u32;
            let b = (a + 1 + (pick(&mut seed) % (n - 1)) as u32) % n as u32;
            let c = (b + 1 + (pick(&mut seed) % (n - 2)) as u32) % n as u32;
            if c != a {
                faces.push(vec![a, b, c]);
            }
        }
        // One face twice, the same way: the full plan, whatever the rest.
        let twice = faces[(pick(&mut seed) % faces.len() as u64) as usize].clone();
        faces.push(twice);
        for i in (1..faces.len()).rev() {
            faces.swap(i, (pick(&mut seed) % (i as u64 + 1)) as usize);
        }
        let mut label: Vec<u32> = (0..p.len() as u32).collect();
        for i in (1..label.len()).rev() {
            label.swap(i, (pick(&mut seed) % (i as u64 + 1)) as usize);
        }
        let mut q = vec![Vec3::ZERO; p.len()];
        for (v, &l) in label.iter().enumerate() {
            q[l as usize] = p[v];
        }
        for f in faces.iter_mut() {
            for v in f.iter_mut() {
                *v = label[*v as usize];
            }
        }
        let (want_flip, want) = reference_plan(&q, &faces);
        let indices: Vec<u32> = faces.iter().flatten().copied().collect();
        let plan = if trial % 2 == 0 {
            plan_orientation(&q, FaceList::triangles(&indices), None)
        } else {
            let mut offsets = vec![0u32];
            for f in &faces {
                offsets.push(offsets.last().unwrap() + f.len() as u32);
            }
            plan_orientation(&q, FaceList::polygons(&offsets, &indices), None)
        };
        let (got, got_flip) = as_reference(&plan, faces.len());
        assert_eq!(
            got, want,
            "trial {trial}: pieces, flipped, twisted, non-manifold"
        );
        assert_eq!(got_flip, want_flip, "trial {trial}");
    }
}

#[test]
fn the_full_plan_in_ranges_of_faces_agrees_with_the_search() {
    // Enough faces for several ranges of the union-find: a torus of 40960
    // triangles, 30% flipped, then a Moebius strip and a flipped copy of a
    // small torus; once in order (nearly every edge inside a range), once
    // shuffled (nearly every edge across ranges).
    let (mut p, mut t, _) = torus(160, 128);
    let add = |q: &[Vec3], u: &[u32], p: &mut Vec<Vec3>, t: &mut Vec<u32>| {
        let base = p.len() as u32;
        p.extend_from_slice(q);
        t.extend(u.iter().map(|&v| v + base));
    };
    let (q, u, _) = moebius(24, 2);
    add(&q, &u, &mut p, &mut t);
    let (q, mut u, _) = torus(8, 6);
    for f in 0..u.len() / 3 {
        flip(&mut u, f);
    }
    add(&q, &u, &mut p, &mut t);
    let mut seed = 0xbead_u64;
    let mut faces: Vec<Vec<u32>> = t.chunks_exact(3).map(<[u32]>::to_vec).collect();
    for f in faces.iter_mut() {
        if pick(&mut seed) % 10 < 3 {
            f.reverse();
        }
    }
    for shuffled in [false, true] {
        if shuffled {
            for i in (1..faces.len()).rev() {
                faces.swap(i, (pick(&mut seed) % (i as u64 + 1)) as usize);
            }
        }
        let (want_flip, want) = reference_plan(&p, &faces);
        assert_eq!(
            (want[0], want[2]),
            (3, 1),
            "the scene: three pieces, one twisted"
        );
        let indices: Vec<u32> = faces.iter().flatten().copied().collect();
        let plan = plan_orientation(&p, FaceList::triangles(&indices), None);
        let (got, got_flip) = as_reference(&plan, faces.len());
        assert_eq!(got, want, "shuffled {shuffled}");
        assert_eq!(got_flip, want_flip, "shuffled {shuffled}");
        assert!(!plan.closure.closed, "the strip has a border");
    }
}

#[test]
fn an_open_grid_with_most_faces_flipped_comes_out_wound_with_its_normals() {
    // A 40 x 40 grid, counter-clockwise seen from +z, with +z normals at
    // every vertex, and 70% of its faces flipped at random: a winding
    // inconsistent at most edges, so the full plan (union-find with parity)
    // runs. An open piece has no volume to decide by; the file's normals
    // vote, each face's vote counted with its parity. Every face must come
    // out wound with the normals (its geometric normal +z), and the report
    // must say the normals agree.
    let (p, cw) = grid(40);
    let mut t = cw.clone();
    let nf = t.len() / 3;
    for f in 0..nf {
        // Clockwise as built: flip the 30% to make the rest the 70%.
        let mut s = f as u64 * 0x9e37_79b9 + 1;
        if pick(&mut s) % 10 < 3 {
            flip(&mut t, f);
        }
    }
    let ccw_before = (0..nf)
        .filter(|&f| meshlight_mesh::face_normal(&p, &t[3 * f..3 * f + 3]).z > 0.0)
        .count();
    assert!(
        (nf * 6 / 10..nf * 8 / 10).contains(&(nf - ccw_before)),
        "{} of {nf} faces wound against +z",
        nf - ccw_before
    );
    let up = vec![Vec3::Z; p.len()];
    let plan = plan_orientation(&p, FaceList::triangles(&t), Some(&up));
    assert_eq!(plan.report.normals_disagree, 0);
    assert_eq!(plan.report.inconsistent_pieces, 0);
    assert_eq!(plan.report.flipped_faces, nf - ccw_before);
    plan.apply(None, &mut t);
    for f in 0..nf {
        let n = meshlight_mesh::face_normal(&p, &t[3 * f..3 * f + 3]);
        assert!(n.z > 0.0, "face {f} is wound against its normals: {n}");
    }
    // The same grid with -z normals: every face wound towards -z.
    let down = vec![-Vec3::Z; p.len()];
    let mut t2 = t.clone();
    let plan = plan_orientation(&p, FaceList::triangles(&t2), Some(&down));
    assert_eq!(plan.report.normals_disagree, 0);
    assert_eq!(plan.report.flipped_faces, nf);
    plan.apply(None, &mut t2);
    assert!((0..nf).all(|f| meshlight_mesh::face_normal(&p, &t2[3 * f..3 * f + 3]).z < 0.0));
}
