//! Strange structure never panics a mesh stage: faces of 0 to 8 corners,
//! repeated indices, unused and isolated vertices, huge and tiny
//! coordinates, with and without a closed core, through every stage that
//! takes a mesh (closure, orientation, normals, creases, tessellation,
//! bounds, the crease split). Each stage is fed the faces as they are: none
//! may rely on an earlier one having dropped a degenerate face.

use glam::Vec3;
use meshlight_mesh::{
    Aabb, CreaseSetup, FaceList, NormalWeighting, PolyMesh, Sphere, VertexAttributes, closure,
    crease_normals, face_normals, flat_normals, plan_orientation, tessellate, used_vertices,
    vertex_normals,
};
use proptest::prelude::*;

use meshlight_testkit::unit_cube as cube;

/// A coordinate: ordinary, huge, tiny or zero.
fn coordinate() -> impl Strategy<Value = f32> {
    prop_oneof![
        6 => -2.0f32..2.0,
        1 => prop_oneof![Just(3.0e38f32), Just(-3.0e38f32), Just(1.0e30f32)],
        1 => prop_oneof![Just(1.0e-38f32), Just(-1.0e-45f32), Just(1.0e-20f32)],
        1 => Just(0.0f32),
    ]
}

/// A face of 0 to 8 corners over `n` vertices, some repeated.
fn face(n: u32) -> impl Strategy<Value = Vec<u32>> {
    prop::collection::vec((0..n.max(1), 0..10u8), 0..=8).prop_map(|c| {
        let mut f: Vec<u32> = Vec::with_capacity(c.len());
        for (v, r) in c {
            match f.last() {
                // One corner in ten repeats the one before it.
                Some(&last) if r == 0 => f.push(last),
                _ => f.push(v),
            }
        }
        f
    })
}

#[derive(Debug, Clone)]
struct Case {
    positions: Vec<Vec3>,
    faces: Vec<Vec<u32>>,
    normals: Option<Vec<Vec3>>,
    triangles_only: bool,
}

fn case() -> impl Strategy<Value = Case> {
    (
        any::<bool>(),
        prop::collection::vec((coordinate(), coordinate(), coordinate()), 0..12),
        any::<bool>(),
        any::<bool>(),
        0..20u64,
    )
        .prop_flat_map(|(core, extra, with_normals, triangles_only, _)| {
            let (mut p, base) = if core {
                cube()
            } else {
                (Vec::new(), Vec::new())
            };
            p.extend(extra.iter().map(|&(x, y, z)| Vec3::new(x, y, z)));
            let n = p.len() as u32;
            let faces = if n == 0 {
                Just(Vec::new()).boxed()
            } else if triangles_only {
                prop::collection::vec(prop::collection::vec(0..n, 3), 0..12).boxed()
            } else {
                prop::collection::vec(face(n), 0..12).boxed()
            };
            (
                Just(p),
                Just(base),
                faces,
                Just(with_normals),
                Just(triangles_only),
                any::<u64>(),
            )
        })
        .prop_map(|(p, base, extra, with_normals, triangles_only, seed)| {
            let mut faces = base;
            if triangles_only {
                faces = faces
                    .iter()
                    .flat_map(|q| [vec![q[0], q[1], q[2]], vec![q[0], q[2], q[3]]])
                    .collect();
            }
            faces.extend(extra);
            // A fixed shuffle by the seed, so the core's faces are not first.
            let mut s = seed | 1;
            for i in (1..faces.len()).rev() {
                s ^= s << 13;
                s ^= s >> 7;
                s ^= s << 17;
                faces.swap(i, (s % (i as u64 + 1)) as usize);
            }
            let normals = with_normals.then(|| vec![Vec3::Z; p.len()]);
            Case {
                positions: p,
                faces,
                normals,
                triangles_only,
            }
        })
}

fn mesh(c: &Case) -> PolyMesh {
    let attributes = VertexAttributes {
        normals: c.normals.clone(),
        ..VertexAttributes::default()
    };
    if c.triangles_only {
        let idx = c.faces.concat();
        PolyMesh::from_triangles(c.positions.clone(), idx, attributes).expect("valid triangles")
    } else {
        let mut offsets = vec![0u32];
        let mut idx = Vec::new();
        for f in &c.faces {
            idx.extend_from_slice(f);
            offsets.push(idx.len() as u32);
        }
        PolyMesh::from_buffers(c.positions.clone(), offsets, idx, attributes).expect("valid faces")
    }
}

/// Every stage, on the faces as they are.
fn every_stage(m: &PolyMesh) {
    let p = m.positions();
    let faces: FaceList<'_> = m.faces();
    let _ = closure(p, faces);
    let plan = plan_orientation(p, faces, m.attributes.normals.as_deref());
    assert!(plan.flip.is_empty() || plan.flip.len() == m.face_count());
    let _ = face_normals(p, faces);
    let _ = flat_normals(p, faces);
    for w in [
        NormalWeighting::Uniform,
        NormalWeighting::Area,
        NormalWeighting::Angle,
    ] {
        let v = vertex_normals(p, faces, w);
        assert_eq!(v.normals.len(), p.len());
        for angle in [0.0, 30.0, 180.0] {
            let c = crease_normals(p, faces, w, angle);
            let split = m.split_copy(c);
            assert_eq!(split.face_count(), m.face_count());
        }
        let setup = CreaseSetup::new(p, faces, w);
        for angle in [1.0, 45.0, 179.0] {
            let _ = setup.normals(p, faces, angle);
        }
    }
    let _ = used_vertices(p.len(), m.face_indices());
    let _ = Aabb::of(p);
    let _ = Sphere::around(p);
    let _ = Sphere::around_referenced(p, m.face_indices());
    let mut oriented = m.clone();
    let _ = oriented.orient();
    assert_eq!(oriented.face_count(), m.face_count());
    let (tri, report) = tessellate(oriented);
    // Only faces of three or more distinct corners can give triangles.
    assert!(report.dropped_faces() <= m.face_count());
    for t in tri.triangles() {
        assert!(t.iter().all(|&i| (i as usize) < tri.positions.len()));
    }
    let _ = vertex_normals(&tri.positions, tri.faces(), NormalWeighting::Area);
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(600))]

    #[test]
    fn no_mesh_stage_panics_on_strange_structure(c in case()) {
        let m = mesh(&c);
        every_stage(&m);
    }
}

/// The first case: a closed cube with one face of no corners.
#[test]
fn a_face_of_no_corners_beside_a_closed_cube() {
    let (p, mut f) = cube();
    f.insert(3, Vec::new());
    f.push(vec![5]);
    f.push(vec![2, 2]);
    let c = Case {
        positions: p,
        faces: f,
        normals: None,
        triangles_only: false,
    };
    let m = mesh(&c);
    every_stage(&m);
    // The degenerate faces do not open the surface or change its volume.
    let (p, f) = cube();
    let plain = mesh(&Case {
        positions: p,
        faces: f,
        normals: None,
        triangles_only: false,
    });
    let cl = closure(m.positions(), m.faces());
    assert!(cl.closed && cl.volume > 0.0, "{cl:?}");
    assert_eq!(cl, closure(plain.positions(), plain.faces()));
    let plan = plan_orientation(m.positions(), m.faces(), None);
    assert_eq!(plan.report.flipped_faces, 0, "{:?}", plan.report);
    assert!(plan.closure.back_faces_hidden(), "{:?}", plan.closure);
}
