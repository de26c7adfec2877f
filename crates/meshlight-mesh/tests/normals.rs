//! Normals against the lecture's worked examples and closed forms.

use glam::Vec3;
use meshlight_mesh::{
    CreaseSetup, FALLBACK_NORMAL, FaceList, NormalWeighting, PolyMesh, VertexAttributes,
    crease_normals, face_normal, flat_normals, newell, tessellate, triangle_normal, vertex_normals,
};

fn close(a: Vec3, b: Vec3, eps: f32) -> bool {
    (a - b).length() <= eps
}

#[test]
fn lecture_exercise_triangle_normal() {
    // A=(0,0,1), B=(1,0,1), C=(1,1,0): n = (B - A) x (C - A) = (0, 1, 1) before normalising.
    let (a, b, c) = (
        Vec3::new(0.0, 0.0, 1.0),
        Vec3::new(1.0, 0.0, 1.0),
        Vec3::new(1.0, 1.0, 0.0),
    );
    assert_eq!(triangle_normal(a, b, c), Vec3::new(0.0, 1.0, 1.0));
    assert_eq!(newell([a, b, c]), Vec3::new(0.0, 1.0, 1.0));
    // The lecture's (P[i+1] - P[i]) x (P[i-1] - P[i]) at every i gives the same vector.
    let p = [a, b, c];
    for i in 0..3 {
        assert_eq!(
            (p[(i + 1) % 3] - p[i]).cross(p[(i + 2) % 3] - p[i]),
            Vec3::new(0.0, 1.0, 1.0)
        );
    }
}

/// A regular n-gon of radius r in the plane spanned by u, v, around c.
fn polygon(n: usize, c: Vec3, u: Vec3, v: Vec3, r: f32) -> Vec<Vec3> {
    (0..n)
        .map(|k| {
            let t = k as f32 / n as f32 * std::f32::consts::TAU;
            c + (u * t.cos() + v * t.sin()) * r
        })
        .collect()
}

#[test]
fn newell_agrees_with_the_cross_product_on_planar_convex_polygons() {
    let u = Vec3::new(1.0, 2.0, 0.5).normalize();
    let v = u.cross(Vec3::new(0.3, -1.0, 2.0)).normalize();
    for n in 3..12 {
        let pts = polygon(n, Vec3::new(5.0, -3.0, 100.0), u, v, 2.0);
        let nw = newell(pts.iter().copied());
        // Sum of fan triangles' cross products = twice the area along the normal.
        let fan: Vec3 = (1..n - 1)
            .map(|k| triangle_normal(pts[0], pts[k], pts[k + 1]))
            .sum();
        assert!(close(nw, fan, 1e-3 * fan.length()), "{n}: {nw} vs {fan}");
        assert!(close(nw.normalize(), u.cross(v), 1e-5), "{n}");
        let area = 0.5 * n as f32 * 4.0 * (std::f32::consts::TAU / n as f32).sin();
        assert!((nw.length() * 0.5 - area).abs() < 1e-3 * area, "{n}: area");
    }
}

#[test]
fn newell_on_non_planar_quads_is_the_diagonal_cross_product() {
    for h in [0.0f32, 0.25, 1.0, -2.0] {
        let q = [Vec3::ZERO, Vec3::X, Vec3::new(1.0, 1.0, h), Vec3::Y];
        let nw = newell(q);
        // For any quad, Newell's normal is (P2 - P0) x (P3 - P1).
        let diag = (q[2] - q[0]).cross(q[3] - q[1]);
        assert!(close(nw, diag, 1e-5), "h={h}: {nw} vs {diag}");
        assert!(nw.z > 0.0, "still facing +z");
    }
}

/// A UV sphere: `rings` latitude rings of `segs` vertices plus two poles, as quads and pole triangles.
fn uv_sphere(rings: usize, segs: usize) -> PolyMesh {
    let mut p = vec![Vec3::Y];
    for r in 1..=rings {
        let phi = r as f32 / (rings + 1) as f32 * std::f32::consts::PI;
        for s in 0..segs {
            let th = s as f32 / segs as f32 * std::f32::consts::TAU;
            p.push(Vec3::new(
                phi.sin() * th.cos(),
                phi.cos(),
                -phi.sin() * th.sin(),
            ));
        }
    }
    p.push(-Vec3::Y);
    let at = |r: usize, s: usize| (1 + (r - 1) * segs + s % segs) as u32;
    let (mut off, mut idx) = (vec![0u32], Vec::new());
    let mut face = |f: &[u32]| {
        idx.extend_from_slice(f);
        off.push(idx.len() as u32);
    };
    let south = p.len() as u32 - 1;
    for s in 0..segs {
        face(&[0, at(1, s), at(1, s + 1)]);
        for r in 1..rings {
            face(&[at(r, s), at(r + 1, s), at(r + 1, s + 1), at(r, s + 1)]);
        }
        face(&[at(rings, s), south, at(rings, s + 1)]);
    }
    PolyMesh::from_buffers(p, off, idx, VertexAttributes::default()).expect("sphere")
}

/// Worst angle (degrees) between vertex normals and the radial direction.
fn worst_radial_error(sphere: &PolyMesh, w: NormalWeighting) -> f32 {
    let n = vertex_normals(sphere.positions(), sphere.faces(), w);
    assert_eq!(n.fallbacks, 0);
    // Outward: counter-clockwise faces seen from outside.
    assert!(
        sphere
            .positions()
            .iter()
            .zip(&n.normals)
            .all(|(p, n)| p.dot(*n) > 0.99)
    );
    sphere
        .positions()
        .iter()
        .zip(&n.normals)
        .map(|(p, n)| p.normalize().angle_between(*n).to_degrees())
        .fold(0.0, f32::max)
}

#[test]
fn sphere_vertex_normals_are_radial() {
    // A UV sphere is not symmetric between a vertex's upper and lower faces, so
    // the normals are off radial by a fraction of the ring spacing; the error
    // must shrink as the sphere gets finer (it is a discretisation error, not a bias).
    let coarse = uv_sphere(60, 120); // rings 2.95 degrees apart
    let fine = uv_sphere(240, 480); // rings 0.75 degrees apart
    for w in [
        NormalWeighting::Area,
        NormalWeighting::Angle,
        NormalWeighting::Uniform,
    ] {
        let (c, f) = (worst_radial_error(&coarse, w), worst_radial_error(&fine, w));
        assert!(c < 1.0, "{w:?}: {c} degrees off radial");
        assert!(
            f < 0.3 && (f < c / 3.0 || f < 0.05),
            "{w:?}: {f} degrees off radial on the fine sphere ({c} coarse)"
        );
    }
    // The same through tessellation.
    let (tri, _) = tessellate(fine.clone());
    let n = vertex_normals(&tri.positions, tri.faces(), NormalWeighting::Area);
    let worst = tri
        .positions
        .iter()
        .zip(&n.normals)
        .map(|(p, n)| p.normalize().angle_between(*n).to_degrees())
        .fold(0.0, f32::max);
    assert!(worst < 0.3, "{worst}");
}

fn cube() -> PolyMesh {
    let p = [
        [-1., -1., 1.],
        [1., -1., 1.],
        [1., 1., 1.],
        [-1., 1., 1.],
        [-1., -1., -1.],
        [1., -1., -1.],
        [1., 1., -1.],
        [-1., 1., -1.],
    ]
    .map(Vec3::from_array)
    .to_vec();
    let faces = [
        [0, 1, 2, 3],
        [1, 5, 6, 2],
        [5, 4, 7, 6],
        [4, 0, 3, 7],
        [3, 2, 6, 7],
        [4, 5, 1, 0],
    ];
    let idx: Vec<u32> = faces.iter().flatten().copied().collect();
    PolyMesh::from_buffers(
        p,
        (0..=6).map(|i| 4 * i).collect(),
        idx,
        VertexAttributes::default(),
    )
    .expect("cube")
}

#[test]
fn cube_faces_point_outwards() {
    let c = cube();
    let flat = flat_normals(c.positions(), c.faces());
    let expected = [Vec3::Z, Vec3::X, -Vec3::Z, -Vec3::X, Vec3::Y, -Vec3::Y];
    assert_eq!(flat, expected);
}

#[test]
fn cube_crease_30_keeps_six_flat_faces() {
    let c = cube();
    for w in [
        NormalWeighting::Area,
        NormalWeighting::Angle,
        NormalWeighting::Uniform,
    ] {
        let s = crease_normals(c.positions(), c.faces(), w, 30.0);
        assert_eq!(
            s.normals.len(),
            24,
            "{w:?}: every corner of the cube is split three ways"
        );
        assert_eq!(s.fallbacks, 0);
        let flat = flat_normals(c.positions(), c.faces());
        for (f, face_normal) in flat.iter().enumerate() {
            for &v in &s.indices(c.face_indices())[4 * f..4 * f + 4] {
                assert!(
                    close(s.normals[v as usize], *face_normal, 1e-6),
                    "{w:?}: face {f}"
                );
                assert!((s.source_vertex()[v as usize] as usize) < 8);
            }
        }
    }
    // Tessellated first, the same: coplanar triangles of a face stay joined.
    let (tri, _) = tessellate(c);
    let s = crease_normals(&tri.positions, tri.faces(), NormalWeighting::Area, 30.0);
    assert_eq!(s.normals.len(), 24);
    let s = crease_normals(&tri.positions, tri.faces(), NormalWeighting::Area, 0.0);
    assert_eq!(
        s.normals.len(),
        24,
        "0 degrees: flat, with each face's two triangles shared"
    );
}

#[test]
fn cube_crease_180_averages_the_corners() {
    let c = cube();
    for w in [
        NormalWeighting::Area,
        NormalWeighting::Angle,
        NormalWeighting::Uniform,
    ] {
        let s = crease_normals(c.positions(), c.faces(), w, 180.0);
        assert_eq!(s.normals.len(), 8, "{w:?}");
        for (v, n) in s.normals.iter().enumerate() {
            let p = c.positions()[s.source_vertex()[v] as usize];
            assert!(close(*n, p.normalize(), 1e-6), "{w:?}: {n} at {p}");
        }
        // And it agrees with the plain smooth normals.
        let smooth = vertex_normals(c.positions(), c.faces(), w);
        assert_eq!(smooth.normals.len(), 8);
        for v in 0..8 {
            assert!(close(
                smooth.normals[s.source_vertex()[v] as usize],
                s.normals[v],
                1e-6
            ));
        }
    }
}

#[test]
fn polygon_weighting_counts_each_face_once_per_corner() {
    // After tessellation a quad's diagonal corners touch two triangles; the
    // polygon-level normals still weight every cube face equally at every corner.
    let c = cube();
    let n = vertex_normals(c.positions(), c.faces(), NormalWeighting::Area);
    for (p, n) in c.positions().iter().zip(&n.normals) {
        assert!(close(*n, p.normalize(), 1e-6));
    }
}

#[test]
fn the_three_weightings_give_three_hand_worked_answers() {
    // Vertex 0 at the origin is shared by two triangles:
    // - 0 1 2, in the plane z = 0: cross product (0, 0, 1), corner angle 45 degrees;
    // - 0 3 1, in the plane y = 0: cross product (0, 3, 0), corner angle 90 degrees.
    // Area sums the cross products: (0, 3, 1)/sqrt(10). Uniform sums the
    // unit normals: (0, 1, 1)/sqrt(2). Angle sums unit normals times angles:
    // (0, pi/2, pi/4), that is (0, 2, 1)/sqrt(5).
    let positions = [
        Vec3::ZERO,
        Vec3::new(1.0, 0.0, 0.0),
        Vec3::new(1.0, 1.0, 0.0),
        Vec3::new(0.0, 0.0, 3.0),
    ];
    let faces = FaceList::triangles(&[0, 1, 2, 0, 3, 1]);
    let at_origin = |w| vertex_normals(&positions, faces, w).normals[0];
    let cases = [
        (
            NormalWeighting::Area,
            Vec3::new(0.0, 3.0, 1.0) / 10f32.sqrt(),
        ),
        (
            NormalWeighting::Uniform,
            Vec3::new(0.0, 1.0, 1.0) / 2f32.sqrt(),
        ),
        (
            NormalWeighting::Angle,
            Vec3::new(0.0, 2.0, 1.0) / 5f32.sqrt(),
        ),
    ];
    for (w, want) in cases {
        let got = at_origin(w);
        assert!(close(got, want, 1e-6), "{w:?}: {got}, want {want}");
    }
    // Vertex 1: corner angles 90 degrees in 0 1 2 and acos(1/sqrt(10)) in
    // 0 3 1, so angle weighting gives (0, acos(1/sqrt(10)), pi/2), normalised.
    let second = (1.0 / 10f32.sqrt()).acos();
    let want = Vec3::new(0.0, second, std::f32::consts::FRAC_PI_2).normalize();
    let got = vertex_normals(&positions, faces, NormalWeighting::Angle).normals[1];
    assert!(close(got, want, 1e-6), "vertex 1: {got}, want {want}");
}

#[test]
fn zero_length_vectors_never_become_nan() {
    // Vertex 3 is only in a degenerate face; vertex 4 in none.
    let p = vec![
        Vec3::ZERO,
        Vec3::X,
        Vec3::Y,
        Vec3::new(2.0, 2.0, 0.0),
        Vec3::splat(9.0),
    ];
    let idx = vec![0, 1, 2, 0, 3, 3];
    let faces = FaceList::triangles(&idx);
    for w in [
        NormalWeighting::Area,
        NormalWeighting::Angle,
        NormalWeighting::Uniform,
    ] {
        let n = vertex_normals(&p, faces, w);
        assert!(
            n.normals
                .iter()
                .all(|v| v.is_finite() && (v.length() - 1.0).abs() < 1e-6)
        );
        assert_eq!(n.normals[0], Vec3::Z);
        assert_eq!(n.normals[3], FALLBACK_NORMAL);
        assert_eq!(n.fallbacks, 2);
        let s = crease_normals(&p, faces, w, 30.0);
        assert!(s.normals.iter().all(|v| v.is_finite()));
    }
    assert_eq!(face_normal(&p, &[0, 3, 3]), Vec3::ZERO);
    assert_eq!(flat_normals(&p, faces)[1], FALLBACK_NORMAL);
}

#[test]
fn results_do_not_depend_on_the_thread_count() {
    let sphere = uv_sphere(200, 300);
    let run = |threads: usize| {
        let pool = rayon::ThreadPoolBuilder::new()
            .num_threads(threads)
            .build()
            .expect("pool");
        pool.install(|| {
            let a = vertex_normals(sphere.positions(), sphere.faces(), NormalWeighting::Area);
            let b = crease_normals(
                sphere.positions(),
                sphere.faces(),
                NormalWeighting::Angle,
                20.0,
            );
            (a, b)
        })
    };
    let (a1, b1) = run(1);
    for t in [2, 3, 7] {
        let (a, b) = run(t);
        assert_eq!(a, a1, "{t} threads");
        assert_eq!(b, b1, "{t} threads");
    }
}

/// A plain reference for crease normals: for every vertex, join the faces that
/// share an edge through it when their normals are within the angle
/// (union-find over all pairs), and average each group's area-weighted normal.
/// Returns the normal of every corner.
fn reference_crease(p: &[Vec3], idx: &[u32], degrees: f32) -> Vec<Vec3> {
    let faces = idx.len() / 3;
    let fnormal: Vec<Vec3> = (0..faces)
        .map(|f| {
            triangle_normal(
                p[idx[3 * f] as usize],
                p[idx[3 * f + 1] as usize],
                p[idx[3 * f + 2] as usize],
            )
        })
        .collect();
    let mut corners_of: Vec<Vec<usize>> = vec![Vec::new(); p.len()];
    for (c, &v) in idx.iter().enumerate() {
        corners_of[v as usize].push(c);
    }
    let cos = degrees.to_radians().cos().min(1.0 - 1e-6);
    let mut out = vec![Vec3::ZERO; idx.len()];
    for (v, cs) in corners_of.iter().enumerate() {
        let others = |c: usize| {
            let f = c / 3;
            [idx[3 * f], idx[3 * f + 1], idx[3 * f + 2]]
                .into_iter()
                .filter(move |&w| w as usize != v)
        };
        let mut group: Vec<usize> = (0..cs.len()).collect();
        fn root(g: &mut [usize], mut i: usize) -> usize {
            while g[i] != i {
                i = g[i];
            }
            i
        }
        for i in 0..cs.len() {
            for j in i + 1..cs.len() {
                let shared = others(cs[i]).any(|w| others(cs[j]).any(|x| x == w));
                let (a, b) = (fnormal[cs[i] / 3], fnormal[cs[j] / 3]);
                let smooth = a.normalize_or_zero().dot(b.normalize_or_zero()) >= cos;
                if shared && smooth {
                    let (ri, rj) = (root(&mut group, i), root(&mut group, j));
                    group[ri.max(rj)] = ri.min(rj);
                }
            }
        }
        for i in 0..cs.len() {
            let r = root(&mut group, i);
            let sum: Vec3 = (0..cs.len())
                .filter(|&j| root(&mut group, j) == r)
                .map(|j| fnormal[cs[j] / 3])
                .sum();
            out[cs[i]] = sum.normalize_or_zero();
        }
    }
    out
}

/// A uv sphere of `rows` x `cols` cut into triangles, its radius bumped per
/// vertex by up to `bump` (sharp and smooth edges mixed, closed fans everywhere).
fn bumpy_sphere(rows: usize, cols: usize, bump: f32) -> (Vec<Vec3>, Vec<u32>) {
    let (tri, _) = tessellate(uv_sphere(rows, cols));
    let bumpy = tri
        .positions
        .iter()
        .enumerate()
        .map(|(i, p)| *p * (1.0 + bump * ((i * 7919 % 13) as f32 / 13.0)))
        .collect();
    (bumpy, tri.indices)
}

/// Checks area-weighted crease normals against [`reference_crease`] at every
/// corner, and that every vertex of the split mesh is used and copies the
/// right input vertex. Returns how many vertices were added.
fn check_crease(p: &[Vec3], idx: &[u32], degrees: f32) -> usize {
    let ours = crease_normals(p, FaceList::triangles(idx), NormalWeighting::Area, degrees);
    let reference = reference_crease(p, idx, degrees);
    let sources = ours.source_vertex();
    let split = ours.indices(idx);
    let mut used = vec![false; ours.normals.len()];
    for (c, &v) in split.iter().enumerate() {
        let (a, b) = (ours.normals[v as usize], reference[c]);
        assert!(
            close(a, b, 1e-4),
            "{degrees} degrees, corner {c}: {a} vs {b}"
        );
        assert_eq!(sources[v as usize], idx[c]);
        used[v as usize] = true;
    }
    assert!(used[p.len()..].iter().all(|&u| u), "an unused new vertex");
    ours.normals.len() - p.len()
}

#[test]
fn crease_normals_match_a_plain_reference() {
    let (p, idx) = bumpy_sphere(24, 48, 0.25);
    for degrees in [5.0, 10.0, 20.0, 30.0, 45.0, 60.0, 90.0, 150.0] {
        let splits = check_crease(&p, &idx, degrees);
        if degrees < 30.0 {
            assert!(splits > 0, "{degrees} degrees splits the bumps");
        }
    }
}

#[test]
fn crease_normals_match_the_reference_across_many_work_chunks() {
    // Big enough that the candidates span several numbering blocks (65,536
    // vertices) and the grouping several chunks (8,192 candidates): the new
    // vertices of later chunks must be numbered after the earlier ones.
    let (p, idx) = bumpy_sphere(300, 400, 0.02);
    let splits = check_crease(&p, &idx, 20.0);
    assert!(p.len() > 100_000 && splits > 20_000, "{splits} splits");
}

/// A setup made once gives, at every angle, exactly what `crease_normals`
/// gives from scratch: on triangles and polygons, with every weighting,
/// across several work chunks, and on degenerate and non-manifold faces.
#[test]
fn crease_setup_matches_crease_normals_at_every_angle() {
    let (bp, bidx) = bumpy_sphere(120, 200, 0.05);
    let sphere = uv_sphere(40, 60);
    let cube = cube();
    // A fan of four triangles closing round vertex 0, a second fan touching it
    // at vertex 0 only (non-manifold), and faces without area.
    let odd_p = vec![
        Vec3::ZERO,
        Vec3::X,
        Vec3::Y,
        -Vec3::X,
        -Vec3::Y,
        Vec3::new(0.0, 0.3, 1.0),
        Vec3::new(0.3, 0.0, 1.0),
        Vec3::new(5.0, 5.0, 5.0),
    ];
    let odd_idx = vec![
        0, 1, 2, 0, 2, 3, 0, 3, 4, 0, 4, 1, 0, 5, 6, 0, 6, 5, 7, 7, 7, 1, 2, 1,
    ];
    // A closed fan of 300 faces round an apex, with ridges: more faces than
    // the setup's precomputed fans take.
    let ring = 300u32;
    let cone_p: Vec<Vec3> = std::iter::once(Vec3::Z)
        .chain((0..ring).map(|i| {
            let t = i as f32 / ring as f32 * std::f32::consts::TAU;
            Vec3::new(t.cos(), t.sin(), if i % 50 < 25 { 0.0 } else { 0.6 })
        }))
        .collect();
    let cone_idx: Vec<u32> = (0..ring)
        .flat_map(|i| [0, 1 + i, 1 + (i + 1) % ring])
        .collect();
    let meshes: Vec<(&str, &[Vec3], FaceList<'_>)> = vec![
        ("cone", &cone_p, FaceList::triangles(&cone_idx)),
        ("bumpy", &bp, FaceList::triangles(&bidx)),
        ("sphere", sphere.positions(), sphere.faces()),
        ("cube", cube.positions(), cube.faces()),
        ("odd", &odd_p, FaceList::triangles(&odd_idx)),
    ];
    for (name, p, faces) in meshes {
        for w in [
            NormalWeighting::Area,
            NormalWeighting::Angle,
            NormalWeighting::Uniform,
        ] {
            let setup = CreaseSetup::new(p, faces, w);
            assert_eq!(setup.weighting(), w);
            let mut split_somewhere = false;
            for degrees in [
                0.0, 1.0, 5.0, 10.0, 20.0, 30.0, 45.0, 60.0, 89.5, 90.0, 135.0, 179.0, 180.0,
            ] {
                let ours = setup.normals(p, faces, degrees);
                split_somewhere |= !ours.new_vertex_sources.is_empty();
                assert_eq!(
                    ours,
                    crease_normals(p, faces, w, degrees),
                    "{name} {w:?} {degrees}"
                );
            }
            assert!(split_somewhere, "{name} {w:?} never splits");
        }
    }
}

#[test]
#[should_panic(expected = "not the mesh the setup was made from")]
fn crease_setup_refuses_another_mesh() {
    let cube = cube();
    let setup = CreaseSetup::new(cube.positions(), cube.faces(), NormalWeighting::Area);
    let sphere = uv_sphere(8, 8);
    let _ = setup.normals(sphere.positions(), sphere.faces(), 30.0);
}

/// Splitting a mesh along its creases: new vertices copy their source's
/// position, colour and texture coordinates, each face keeps its corners'
/// positions, and the face colours stay; the copy and the move agree.
#[test]
fn split_copies_each_new_vertex_from_its_source() {
    let c = cube();
    let (p, o, idx, _) = c.into_parts();
    let attributes = VertexAttributes {
        colors: Some((0..8u8).map(|k| [k, 2 * k, 3 * k, 255]).collect()),
        uvs: Some(
            (0..8)
                .map(|k| glam::Vec2::new(k as f32, -(k as f32)))
                .collect(),
        ),
        ..VertexAttributes::default()
    };
    let mut c = PolyMesh::from_buffers(p, o.expect("quads"), idx, attributes).expect("cube");
    c.face_colors = Some(vec![[9, 9, 9, 255]; 6]);
    let creased = crease_normals(c.positions(), c.faces(), NormalWeighting::Area, 30.0);
    let copied = c.split_copy(creased.clone());
    let moved = c.clone().split(creased.clone());
    assert_eq!(copied, moved);
    let s = moved;
    assert_eq!(s.positions().len(), 24);
    assert_eq!(s.face_count(), 6);
    assert_eq!(s.face_offsets(), c.face_offsets());
    assert_eq!(s.face_colors, c.face_colors);
    assert_eq!(s.attributes.normals.as_ref(), Some(&creased.normals));
    let source = creased.source_vertex();
    let (colors, uvs) = (
        s.attributes.colors.as_ref().expect("colours"),
        s.attributes.uvs.as_ref().expect("uvs"),
    );
    for v in 0..24 {
        let from = source[v] as usize;
        assert_eq!(s.positions()[v], c.positions()[from]);
        assert_eq!(
            colors[v],
            c.attributes.colors.as_ref().expect("colours")[from]
        );
        assert_eq!(uvs[v], c.attributes.uvs.as_ref().expect("uvs")[from]);
    }
    // Every corner still sits where it sat, now on its own face's vertex.
    for (k, (&a, &b)) in s.face_indices().iter().zip(c.face_indices()).enumerate() {
        assert_eq!(
            s.positions()[a as usize],
            c.positions()[b as usize],
            "corner {k}"
        );
    }
    let used: std::collections::HashSet<u32> = s.face_indices().iter().copied().collect();
    assert_eq!(used.len(), 24, "each of the 24 vertices serves one face");
}

#[test]
#[should_panic(expected = "the creases of another mesh")]
fn split_refuses_the_creases_of_another_mesh() {
    let sphere = uv_sphere(8, 8);
    let creased = crease_normals(
        sphere.positions(),
        sphere.faces(),
        NormalWeighting::Area,
        30.0,
    );
    let _ = cube().split(creased);
}

/// Crease normals in steps (a chunk of the grouping a step, every point
/// stopping) are those of one go, bit for bit, fresh and through a setup:
/// a fine torus at 2 degrees makes every vertex a candidate, in several
/// chunks of the grouping.
#[test]
fn crease_normals_in_steps_are_those_of_one_go() {
    use meshlight_mesh::steps::{Pause, finish};
    let t = meshlight_testkit::torus(200, 100, 0.3);
    let idx = t.indices();
    let faces = FaceList::triangles(&idx);
    for w in [NormalWeighting::Area, NormalWeighting::Angle] {
        let whole = crease_normals(&t.positions, faces, w, 2.0);
        assert!(!whole.new_vertex_sources.is_empty(), "it splits");
        let pause = Pause::every(std::time::Duration::ZERO).with_chunk(1);
        let stepped = finish(meshlight_mesh::crease_normals_stepped(
            &t.positions,
            faces,
            w,
            2.0,
            &pause,
        ));
        assert_eq!(whole, stepped, "{w:?}");
        // 20,000 candidates are three chunks of the grouping, after four passes.
        assert!(pause.stops() >= 4 + 3, "{} stops", pause.stops());
        let setup = CreaseSetup::new(&t.positions, faces, w);
        let pause = Pause::every(std::time::Duration::ZERO).with_chunk(1);
        let through = finish(setup.normals_stepped(&t.positions, faces, 2.0, &pause));
        assert_eq!(whole, through, "{w:?} through a setup");
        assert!(pause.stops() >= 3, "{} stops", pause.stops());
    }
}
