//! Orientation at load: a consistent winding inside every edge-connected
//! piece, then each piece turned to face outwards.
//!
//! 1. Every edge a-b is looked up among the corners of a and of b. An edge
//!    that exactly two faces use joins them; when both run it the same way
//!    (a -> b twice), one of them must flip. An edge used once is a border,
//!    one used three or more times is non-manifold and joins nothing.
//! 2. A union-find over the faces with a parity bit (flip relative to the
//!    piece's root) joins the faces across those edges. A join that finds
//!    the two faces already in one piece with the other parity proves the
//!    piece non-orientable (a Moebius strip): it is left as it is.
//! 3. In each orientable piece the faces whose parity is in the minority
//!    flip, so the file's own majority winding is kept. Then a closed piece
//!    (no border, no non-manifold edge) flips as a whole when its signed
//!    volume is negative; an open piece flips when the file's vertex normals
//!    vote against its winding (the sum over its faces of the face normal
//!    dotted with the corners' normals), and is left as it is otherwise.
//!
//! The same pass tells whether the surface is closed, for culling
//! ([`Closure`]), so a loader that orients needs no second edge pass.

use std::sync::atomic::{AtomicU32, Ordering::Relaxed};

use glam::Vec3;
use rayon::prelude::*;
use wide::u32x8;

use crate::closed::{Closure, face_volume};
use crate::faces::FaceList;
use crate::steps::Pause;

/// What orienting did (or would do) to a mesh.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub struct Orientation {
    /// Edge-connected pieces (faces joined through edges that exactly two
    /// faces share).
    pub pieces: usize,
    /// Faces whose winding is reversed.
    pub flipped_faces: usize,
    /// Pieces that cannot be wound consistently (non-orientable), left as
    /// they were.
    pub inconsistent_pieces: usize,
    /// Pieces with an edge that three or more faces share; the faces on each
    /// side of such an edge are oriented as separate pieces.
    pub non_manifold_pieces: usize,
    /// Pieces whose file normals still point against their winding (a closed
    /// piece with inward normals): the normals decide what is lit.
    pub normals_disagree: usize,
}

/// The plan for a mesh: which faces flip, what that means, and the surface
/// after the flips.
#[derive(Debug, Clone)]
pub struct OrientPlan {
    /// What orienting does.
    pub report: Orientation,
    /// Per face: reverse its winding (empty when no face flips).
    pub flip: Vec<bool>,
    /// The surface after the flips.
    pub closure: Closure,
}

impl OrientPlan {
    /// Reverses the winding of every face the plan flips. `offsets` are the
    /// faces' CSR offsets (`None` for triangles), as the plan was made for.
    pub fn apply(&self, offsets: Option<&[u32]>, indices: &mut [u32]) {
        if self.flip.is_empty() {
            return;
        }
        match offsets {
            None => indices
                .par_chunks_exact_mut(3)
                .zip(self.flip.par_iter())
                .for_each(|(t, &f)| {
                    if f {
                        t.swap(1, 2);
                    }
                }),
            Some(offsets) => {
                // Reversing all but the first corner keeps the face's first
                // vertex, as the triangles' swap does.
                for (w, &f) in offsets.windows(2).zip(&self.flip) {
                    if f {
                        indices[w[0] as usize + 1..w[1] as usize].reverse();
                    }
                }
            }
        }
    }
}

/// Marks a corner whose edge no other face uses (a border), or that runs
/// from a vertex to itself.
const BORDER: u32 = u32::MAX;
/// Marks a corner whose edge three or more faces use.
const NON_MANIFOLD: u32 = u32::MAX - 1;
/// Set on a partner that runs the edge the same way (one of the two flips).
const SAME: u32 = 1 << 31;

/// Plans the orientation of `faces`: see the module's description. `normals`
/// are the file's vertex normals (the vote for open pieces), when it has
/// them. All cores for the edge pass; one core for the union-find.
/// Faces of fewer than three corners are left out of it and never flip.
#[must_use]
pub fn plan_orientation(
    positions: &[Vec3],
    faces: FaceList<'_>,
    normals: Option<&[Vec3]>,
) -> OrientPlan {
    crate::steps::finish(plan_orientation_stepped(
        positions,
        faces,
        normals,
        &Pause::never(),
    ))
}

/// [`plan_orientation`] in steps that stop at `pause`'s points (between its
/// passes, and between chunks of the one pass of a large consistent
/// surface); the same plan.
pub async fn plan_orientation_stepped(
    positions: &[Vec3],
    faces: FaceList<'_>,
    normals: Option<&[Vec3]>,
    pause: &Pause,
) -> OrientPlan {
    let Some(solid) = crate::faces::Solid::of(faces) else {
        return plan_solid(positions, faces, normals, pause).await;
    };
    pause.point().await;
    let mut plan = plan_solid(positions, solid.faces(), normals, pause).await;
    if !plan.flip.is_empty() {
        let mut flip = vec![false; faces.len()];
        for (&f, &turn) in solid.kept.iter().zip(&plan.flip) {
            flip[f as usize] = turn;
        }
        plan.flip = flip;
    }
    plan
}

/// [`plan_orientation`] of faces that all have three corners or more.
async fn plan_solid(
    positions: &[Vec3],
    faces: FaceList<'_>,
    normals: Option<&[Vec3]>,
    pause: &Pause,
) -> OrientPlan {
    let corners = faces.indices().len();
    if faces.is_empty() || corners >= (SAME - 2) as usize {
        return OrientPlan {
            report: Orientation::default(),
            flip: Vec::new(),
            closure: crate::closure(positions, faces),
        };
    }
    // A winding flipped here and there shows in the first faces already:
    // then the one pass would only find out at its end.
    if faces.len() >= BALANCED_FACES
        && let Some(plan) = balanced_plan(positions, faces, normals, pause).await
    {
        return plan;
    }
    if !repeats_early(faces)
        && let Some(plan) = consistent_plan(
            positions,
            faces,
            normals,
            faces.len() >= SIDE_BY_SIDE_FACES,
            pause,
        )
        .await
    {
        return plan;
    }
    pause.point().await;
    full_plan(positions, faces, normals)
}

/// The full plan: the edges' partners, then the union-find with parity.
fn full_plan(positions: &[Vec3], faces: FaceList<'_>, normals: Option<&[Vec3]>) -> OrientPlan {
    match faces.offsets() {
        None => plan_with(
            positions,
            faces,
            normals,
            |c| c / 3,
            |c| if c % 3 == 2 { c - 2 } else { c + 1 },
            |c| if c % 3 == 0 { c + 2 } else { c - 1 },
        ),
        Some(offsets) => {
            let cface = crate::crease::corner_faces(faces).unwrap_or_default();
            plan_with(
                positions,
                faces,
                normals,
                |c| cface[c] as usize,
                |c| {
                    let f = cface[c] as usize;
                    if c + 1 == offsets[f + 1] as usize {
                        offsets[f] as usize
                    } else {
                        c + 1
                    }
                },
                |c| {
                    let f = cface[c] as usize;
                    if c == offsets[f] as usize {
                        offsets[f + 1] as usize - 1
                    } else {
                        c - 1
                    }
                },
            )
        }
    }
}

/// From this many faces on, [`balanced_plan`] is tried first.
const BALANCED_FACES: usize = 1 << 16;

/// Faces per chunk of [`balanced_plan`]'s pass (fixed, so the sums are the
/// same on any number of threads).
const BALANCED_CHUNK: usize = 1 << 14;

/// A vertex's key in [`balanced_plan`]'s fingerprint: the splitmix64
/// finaliser of its index (a bijection, which mixes every bit of the index
/// into every bit of the key).
#[inline]
fn vertex_key(v: u32) -> u64 {
    let mut z = u64::from(v).wrapping_add(0x9e37_79b9_7f4a_7c15);
    z = (z ^ (z >> 30)).wrapping_mul(0xbf58_476d_1ce4_e5b9);
    z = (z ^ (z >> 27)).wrapping_mul(0x94d0_49bb_1331_11eb);
    z ^ (z >> 31)
}

/// An edge a -> b's term in the fingerprint, `k_a k_b (k_a − k_b)`
/// (wrapping): the negative of its reverse's.
#[inline]
fn edge_term(a: u64, b: u64) -> u64 {
    a.wrapping_mul(b).wrapping_mul(a.wrapping_sub(b))
}

/// Finds the root of `x` in a union-find whose links only ever point to a
/// smaller vertex, halving the path on the way (a lost race only leaves a
/// longer path).
#[inline]
fn find_shared(parent: &[AtomicU32], mut x: u32) -> u32 {
    loop {
        let up = parent[x as usize].load(Relaxed);
        if up == x {
            return x;
        }
        let upup = parent[up as usize].load(Relaxed);
        if upup != up {
            let _ = parent[x as usize].compare_exchange_weak(up, upup, Relaxed, Relaxed);
        }
        x = upup;
    }
}

/// Joins the pieces of `a` and `b`: the larger root is linked under the
/// smaller, so every piece ends rooted at its smallest vertex, whatever
/// the order of the joins or the number of threads. Returns the joined
/// piece's root as it stood (the next join from it starts there: a root,
/// or near one if another thread has linked it since, costs one look-up).
#[inline]
fn join_shared(parent: &[AtomicU32], a: u32, b: u32) -> u32 {
    let (mut a, mut b) = (a, b);
    loop {
        a = find_shared(parent, a);
        b = find_shared(parent, b);
        if a == b {
            return a;
        }
        let (lo, hi) = if a < b { (a, b) } else { (b, a) };
        if parent[hi as usize]
            .compare_exchange(hi, lo, Relaxed, Relaxed)
            .is_ok()
        {
            return lo;
        }
    }
}

/// One chunk's share of [`balanced_plan`]'s pass.
#[derive(Clone, Copy, Default)]
struct Fingerprint {
    /// Σ k_a k_b (k_a − k_b) over the chunk's edges a -> b (wrapping).
    edges: u64,
    /// An edge runs from a vertex to itself.
    self_edge: bool,
    volume: f64,
    vote: f64,
}

/// The commonest case of all, a closed surface wound consistently (a
/// watertight scan, a CAD solid, a generated mesh), in one pass over the
/// corners on all cores, with no vertex -> edge map. Every vertex gets a
/// pseudo-random 64-bit key `k` ([`vertex_key`]), and each edge a -> b adds
/// `k_a k_b (k_a − k_b)` (mod 2^64) to a sum: an edge and its reverse cancel.
/// Every edge of a closed, consistently wound surface has its reverse, so
/// the sum is 0. A surface with a border, or with an edge that two faces run
/// the same way, leaves a nonzero sum (a cubic in the keys of the unmatched
/// edges' ends), save by a coincidence of 64-bit products: then `None`, and
/// [`consistent_plan`] or the full plan decides. A triangle's three terms
/// sum to `(k_b − k_a)(k_b − k_c)(k_c − k_a)`, two products. The same pass
/// joins the pieces (a union-find shared by the threads, each piece rooted
/// at its smallest vertex) and sums the volume and the normals' vote.
///
/// A balanced surface can still have an edge used by four faces (two each
/// way): across it every pair of faces runs it opposite ways, so the
/// winding is consistent there too, and only whole pieces may turn, as in
/// [`consistent_plan`].
async fn balanced_plan(
    positions: &[Vec3],
    faces: FaceList<'_>,
    normals: Option<&[Vec3]>,
    pause: &Pause,
) -> Option<OrientPlan> {
    let n = positions.len();
    let parent: Vec<AtomicU32> = (0..n as u32).into_par_iter().map(AtomicU32::new).collect();
    let chunks = faces.len().div_ceil(BALANCED_CHUNK);
    // In steps, a few chunks at a time (the sums do not depend on how).
    let per_step =
        Pause::every(std::time::Duration::ZERO).with_chunk((pause.chunk() / BALANCED_CHUNK).max(1));
    let per_step = if pause.stepped() { &per_step } else { pause };
    let mut parts: Vec<Fingerprint> = Vec::with_capacity(chunks);
    for group in crate::steps::chunks(chunks, per_step) {
        pause.point().await;
        parts.par_extend(group.into_par_iter().map(|c| {
            let range = c * BALANCED_CHUNK..((c + 1) * BALANCED_CHUNK).min(faces.len());
            let mut fp = Fingerprint::default();
            match faces.offsets() {
                // Triangles: the face's cross product and volume inline.
                None => {
                    let (mut edges, mut self_edge, mut volume, mut votes) = (0u64, false, 0.0, 0.0);
                    let idx = &faces.indices()[range.start * 3..range.end * 3];
                    for t in idx.chunks_exact(3) {
                        let (a, b, c) = (t[0], t[1], t[2]);
                        self_edge |= (a == b) | (b == c) | (c == a);
                        let (ka, kb, kc) = (vertex_key(a), vertex_key(b), vertex_key(c));
                        // The three edges' terms summed: (k_b − k_a)(k_b − k_c)(k_c − k_a).
                        edges = edges.wrapping_add(
                            kb.wrapping_sub(ka)
                                .wrapping_mul(kb.wrapping_sub(kc))
                                .wrapping_mul(kc.wrapping_sub(ka)),
                        );
                        let root = join_shared(&parent, a, b);
                        join_shared(&parent, root, c);
                        let p0 = positions[a as usize].as_dvec3();
                        let p1 = positions[b as usize].as_dvec3();
                        let p2 = positions[c as usize].as_dvec3();
                        volume += p0.dot(p1.cross(p2));
                        if let Some(nv) = normals {
                            votes += vote(positions, nv, t);
                        }
                    }
                    fp = Fingerprint {
                        edges,
                        self_edge,
                        volume,
                        vote: votes,
                    };
                }
                Some(_) => {
                    for f in range {
                        let face = faces.face(f);
                        let mut root = face[0];
                        let mut prev = face[face.len() - 1];
                        let mut kp = vertex_key(prev);
                        for &v in face {
                            fp.self_edge |= prev == v;
                            let kv = vertex_key(v);
                            fp.edges = fp.edges.wrapping_add(edge_term(kp, kv));
                            root = join_shared(&parent, root, v);
                            (prev, kp) = (v, kv);
                        }
                        fp.volume += face_volume(positions, face);
                        if let Some(nv) = normals {
                            fp.vote += vote(positions, nv, face);
                        }
                    }
                }
            }
            fp
        }));
    }
    let (mut edges, mut whole) = (0u64, (0.0f64, 0.0f64));
    for p in &parts {
        if p.self_edge {
            return None;
        }
        edges = edges.wrapping_add(p.edges);
        whole.0 += p.volume;
        whole.1 += p.vote;
    }
    if edges != 0 {
        return None;
    }
    pause.point().await;
    let pieces = number_pieces(parent);
    pause.point().await;
    Some(finish_plan(
        positions,
        faces,
        normals,
        &pieces,
        Some(whole),
        None,
    ))
}

/// A shared union-find's links as [`crate::closed::Pieces`], counting the
/// roots with a vertex linked to them (a vertex in no face has none; the
/// root of a face of distinct corners always has). Every vertex is first
/// pointed at its root on all cores (a look-up that races another's store
/// still ends at the root: links only ever point down). When the linked
/// vertices all share one root, there is one piece, and its labels are left
/// out (`of` empty: every vertex is in piece 0).
fn number_pieces(parent: Vec<AtomicU32>) -> crate::closed::Pieces {
    let (lo, hi) = (0..parent.len())
        .into_par_iter()
        .with_min_len(1 << 14)
        .fold(
            || (u32::MAX, 0),
            |(lo, hi), v| {
                let r = find_shared(&parent, v as u32);
                parent[v].store(r, Relaxed);
                if r as usize == v {
                    (lo, hi)
                } else {
                    (lo.min(r), hi.max(r))
                }
            },
        )
        .reduce(|| (u32::MAX, 0), |a, b| (a.0.min(b.0), a.1.max(b.1)));
    if lo == hi {
        return crate::closed::Pieces {
            of: Vec::new(),
            count: 1,
        };
    }
    let parent: Vec<u32> = parent.into_iter().map(AtomicU32::into_inner).collect();
    let mut joined = vec![false; parent.len()];
    for (v, &p) in parent.iter().enumerate() {
        if p as usize != v {
            joined[p as usize] = true;
        }
    }
    crate::closed::number_pieces(parent, |v| joined[v])
}

/// From this many faces on, [`consistent_plan`] runs the pieces' pass (one
/// core) beside the edge pass (the others); below, one after the other,
/// where the overlap gains little and a batch of small meshes keeps every
/// core busy with a mesh of its own (871K faces one after the other: 12.6
/// -> 16.5 ms on 2 cores; the bunny's 69K on one: 3.8 -> 3.2).
const SIDE_BY_SIDE_FACES: usize = 1 << 17;

/// The full plan's union-find runs in ranges of at least this many faces.
const PART_FACES: usize = 1 << 14;

/// How many of the first faces [`repeats_early`] looks at.
const EARLY_FACES: usize = 1024;

/// Whether the first [`EARLY_FACES`] faces already use an edge twice the
/// same way (or run one from a vertex to itself), which sends the mesh
/// to the full plan whatever the rest holds. One sort of their edges.
fn repeats_early(faces: FaceList<'_>) -> bool {
    let head = faces.len().min(EARLY_FACES);
    let mut edges: Vec<u64> = Vec::with_capacity(faces.range_of(0..head).len());
    for f in 0..head {
        let face = faces.face(f);
        for (k, &a) in face.iter().enumerate() {
            let b = face[if k + 1 == face.len() { 0 } else { k + 1 }];
            if a == b {
                return true;
            }
            edges.push(u64::from(a) << 32 | u64::from(b));
        }
    }
    edges.sort_unstable();
    edges.windows(2).any(|w| w[0] == w[1])
}

/// The common case in one edge pass, as cheap as the closure check: when no
/// vertex has two edges running to the same vertex (and none runs to
/// itself), no edge is used twice the same way, so every edge is shared by
/// at most two faces running it opposite ways: the winding is consistent
/// already, and only whole pieces may turn. Pieces are then the faces
/// joined through shared vertices (the closure check's), which differ from
/// the edge-connected ones only where pieces touch at a single vertex. A
/// piece is closed when every edge out of its vertices has its reverse.
/// `None` when some edge is used twice the same way (the full plan runs).
/// `side_by_side`: the pieces' pass beside the edge pass, the volume and
/// vote riding along (else one after the other, the sums only if used).
async fn consistent_plan(
    positions: &[Vec3],
    faces: FaceList<'_>,
    normals: Option<&[Vec3]>,
    side_by_side: bool,
    pause: &Pause,
) -> Option<OrientPlan> {
    let n = positions.len();
    let out = match faces.offsets() {
        // A small mesh of triangles: the map on this core (as the rest of
        // this path below).
        None if !side_by_side => crate::closed::out_edges_serial(n, faces.indices()),
        _ => crate::closed::out_edges(n, faces),
    };
    pause.point().await;
    // Per vertex: its edges out minus twice those running up to a vertex
    // that has the reverse edge: a piece's sum is 0 exactly when every
    // edge of it has its reverse.
    // A plain indexed collect (an `Option<Vec>` collect is unindexed, and
    // slower); a repeated edge is flagged on the side.
    let repeated = std::sync::atomic::AtomicBool::new(false);
    // The whole mesh's volume and vote, summed in the pieces' own pass over
    // the faces (in order, so the same sums on any number of threads): for a
    // mesh of one piece (the common case) they are its sums, with no pass
    // after the pieces are known.
    let whole_sums = |face: &[u32], volume: &mut f64, votes: &mut f64| {
        *volume += face_volume(positions, face);
        if let Some(nv) = normals {
            *votes += vote(positions, nv, face);
        }
    };
    let pieces_and_whole = || {
        let (mut volume, mut votes) = (0.0f64, 0.0f64);
        let pieces = crate::closed::pieces_with(n, faces, |face| {
            whole_sums(face, &mut volume, &mut votes);
        });
        (pieces, (volume, votes))
    };
    let edge_pass = || {
        (0..n)
            .into_par_iter()
            .with_min_len(1 << 12)
            .map(|a| match crate::closed::out_counts(&out, a) {
                Some(c) => c.up + c.down - 2 * c.reversed,
                None => {
                    repeated.store(true, Relaxed);
                    0
                }
            })
            .collect::<Vec<i32>>()
    };
    let (edges, pieces, whole) = if side_by_side {
        // The pieces (one core) beside the edges (the others).
        let (edges, (pieces, whole)) = rayon::join(edge_pass, pieces_and_whole);
        (edges, pieces, Some(whole))
    } else {
        // A small mesh (a batch's, one per core): the edges first, so that
        // a repeated edge skips the pieces, and the sums only where they
        // are used (below). Both on this core, from the map: the edges by
        // stamps (one look-up per edge), the pieces by a search along it.
        let edges = crate::closed::open_counts_serial(&out)?;
        (edges, crate::closed::pieces_from_out(&out), None)
    };
    if repeated.into_inner() {
        return None;
    }
    drop(out);
    pause.point().await;
    Some(finish_plan(
        positions,
        faces,
        normals,
        &pieces,
        whole,
        Some(&edges),
    ))
}

/// The plan from the pieces of a surface with no edge used twice the same
/// way: each piece's faces, volume, vote and open edges (`open`: per vertex,
/// its edges out minus twice those with a reverse, which sum to 0 over a
/// closed piece; `None`: every piece is closed), then each piece turned by
/// its volume (closed) or by the normals' vote (open). `whole`: the whole
/// mesh's volume and vote when already summed.
fn finish_plan(
    positions: &[Vec3],
    faces: FaceList<'_>,
    normals: Option<&[Vec3]>,
    pieces: &crate::closed::Pieces,
    whole: Option<(f64, f64)>,
    open: Option<&[i32]>,
) -> OrientPlan {
    let count = pieces.count;
    let of = &pieces.of;
    // Per piece: volume, the normals' vote, faces, open edges; faces summed
    // by runs of one piece, on all cores.
    #[derive(Clone, Copy, Default)]
    struct Sums {
        faces: u32,
        volume: f64,
        vote: f64,
        open: i64,
    }
    let runs: Vec<Vec<(u32, Sums)>> = if count == 1 {
        // One piece: its sums are the whole mesh's. Without them yet, an
        // open piece with no normals needs neither (it is left as it is,
        // and a volume is reported for closed surfaces only).
        let whole = whole.unwrap_or_else(|| {
            let (mut volume, mut votes) = (0.0f64, 0.0f64);
            // (A piece is closed when its vertices' counts sum to 0.)
            let closed = open.is_none_or(|e| e.iter().map(|&e| i64::from(e)).sum::<i64>() == 0);
            if normals.is_some() || closed {
                for f in 0..faces.len() {
                    let face = faces.face(f);
                    volume += face_volume(positions, face);
                    if let Some(nv) = normals {
                        votes += vote(positions, nv, face);
                    }
                }
            }
            (volume, votes)
        });
        vec![vec![(
            0,
            Sums {
                faces: faces.len() as u32,
                volume: whole.0,
                vote: whole.1,
                open: 0,
            },
        )]]
    } else {
        (0..faces.len())
            .into_par_iter()
            .with_min_len(1 << 14)
            .fold(Vec::new, |mut runs: Vec<(u32, Sums)>, f| {
                let face = faces.face(f);
                let piece = of[face[0] as usize];
                let mut s = Sums {
                    faces: 1,
                    volume: face_volume(positions, face),
                    ..Sums::default()
                };
                if let Some(nv) = normals {
                    s.vote = vote(positions, nv, face);
                }
                match runs.last_mut() {
                    Some((p, acc)) if *p == piece => {
                        acc.faces += 1;
                        acc.volume += s.volume;
                        acc.vote += s.vote;
                    }
                    _ => runs.push((piece, s)),
                }
                runs
            })
            .collect()
    };
    let mut sums = vec![Sums::default(); count.max(1)];
    for (p, s) in runs.into_iter().flatten() {
        let t = &mut sums[p as usize];
        t.faces += s.faces;
        t.volume += s.volume;
        t.vote += s.vote;
    }
    // (Every vertex adds, so that whether it is a border's is no branch.)
    if let Some(edges) = open {
        for (v, e) in edges.iter().enumerate() {
            sums[of[v] as usize].open += i64::from(*e);
        }
    }
    sums.truncate(count);
    let mut report = Orientation {
        pieces: count,
        ..Orientation::default()
    };
    let mut volume = 0.0;
    let mut inward = 0;
    let closed = sums.iter().all(|s| s.open == 0);
    let turn: Vec<bool> = sums
        .iter()
        .map(|s| {
            let t = if s.open == 0 {
                s.volume < 0.0
            } else {
                normals.is_some() && s.vote < 0.0
            };
            let sign = if t { -1.0 } else { 1.0 };
            volume += sign * s.volume;
            inward += usize::from(s.open == 0 && sign * s.volume <= 0.0);
            report.normals_disagree += usize::from(normals.is_some() && sign * s.vote < 0.0);
            if t {
                report.flipped_faces += s.faces as usize;
            }
            t
        })
        .collect();
    let flip = if report.flipped_faces == 0 {
        Vec::new()
    } else if count == 1 {
        // (One piece may come without its labels: every vertex is in it.)
        vec![true; faces.len()]
    } else {
        (0..faces.len())
            .into_par_iter()
            .with_min_len(1 << 14)
            .map(|f| turn[of[faces.face(f)[0] as usize] as usize])
            .collect()
    };
    OrientPlan {
        report,
        flip,
        closure: Closure {
            closed,
            volume: volume / 6.0,
            pieces: if closed { count } else { 0 },
            inward_pieces: if closed { inward } else { 0 },
        },
    }
}

/// The file normals' vote on a face's winding: its (area-weighted) normal
/// dotted with the sum of its corners' normals; 0 when that is not finite.
fn vote(positions: &[Vec3], normals: &[Vec3], face: &[u32]) -> f64 {
    let fnorm = crate::normals::face_normal(positions, face);
    let sum: Vec3 = face.iter().map(|&v| normals[v as usize]).sum();
    let d = f64::from(fnorm.dot(sum));
    if d.is_finite() { d } else { 0.0 }
}

/// One piece's sums, relative to its root's winding.
#[derive(Clone, Copy, Default)]
struct PieceSums {
    faces: u32,
    /// Faces whose parity is odd (they flip when the root keeps its winding).
    odd: u32,
    /// Six times the signed volume.
    volume: f64,
    /// The normals' vote.
    vote: f64,
    /// A border or non-manifold edge.
    open: bool,
    non_manifold: bool,
    /// Non-orientable.
    bad: bool,
}

impl PieceSums {
    fn add(&mut self, o: &PieceSums) {
        self.faces += o.faces;
        self.odd += o.odd;
        self.volume += o.volume;
        self.vote += o.vote;
        self.open |= o.open;
        self.non_manifold |= o.non_manifold;
        self.bad |= o.bad;
    }
}

fn plan_with(
    positions: &[Vec3],
    faces: FaceList<'_>,
    normals: Option<&[Vec3]>,
    face_of: impl Fn(usize) -> usize + Sync,
    next: impl Fn(usize) -> usize + Sync,
    prev: impl Fn(usize) -> usize + Sync,
) -> OrientPlan {
    let idx = faces.indices();
    let n = positions.len();
    let nf = faces.len();
    // Vertex -> the corners at it. The vertices a corner's edges run to and
    // come from are looked up in the index buffer (a table of them would
    // cost as much to allocate as the lookups do).
    let adj = crate::crease::adjacency::<AtomicU32>(idx, |v| v, n, |c| c as u32);
    let corner = |s: usize| adj.corners[s].load(Relaxed) as usize;
    let list = |v: usize| adj.offsets[v] as usize..adj.offsets[v + 1] as usize;
    // Each corner's partner: the one other corner on its edge (SAME when it
    // runs the edge the same way), BORDER or NON_MANIFOLD. Both are found
    // among a's own corners: an edge a -> b out of another face has a
    // corner at a running to b, and an edge b -> a has the corner at a
    // that follows b's (whose edge in comes from b), in the same face.
    let partner: Vec<AtomicU32> = bytemuck::zeroed_vec(idx.len());
    (0..n).into_par_iter().with_min_len(1 << 12).for_each(|a| {
        let here = list(a);
        // Up to 8 corners (nearly every vertex): their edges' ends in
        // padded lanes (the padding, above every vertex, matches none), each
        // edge compared with all of them at once, without a branch per
        // corner (which corners match is data, not a pattern a predictor
        // learns). On the 7.2M torus with every third face reversed, a
        // branch per corner took 100 ms here, a branchless loop 70.
        const SMALL: usize = 8;
        if here.len() <= SMALL {
            let (mut cs, mut to, mut from) = ([0u32; SMALL], [u32::MAX; SMALL], [u32::MAX; SMALL]);
            for (k, s) in here.clone().enumerate() {
                let c = corner(s);
                cs[k] = c as u32;
                to[k] = idx[next(c)];
                from[k] = idx[prev(c)];
            }
            let (to8, from8) = (u32x8::new(to), u32x8::new(from));
            for k in 0..here.len() {
                let b = to[k];
                let p = if b as usize == a {
                    BORDER
                } else {
                    // Bit i: the i-th corner's end is b (the corner's own
                    // edge left out).
                    let b8 = u32x8::splat(b);
                    let same = to8.simd_eq(b8).to_bitmask() & !(1 << k);
                    let back = from8.simd_eq(b8).to_bitmask();
                    match (same.count_ones(), back.count_ones()) {
                        (0, 0) => BORDER,
                        (1, 0) => cs[same.trailing_zeros() as usize] | SAME,
                        (0, 1) => cs[back.trailing_zeros() as usize],
                        _ => NON_MANIFOLD,
                    }
                };
                partner[cs[k] as usize].store(p, Relaxed);
            }
            return;
        }
        // More: one by one, each corner's ends looked up where used.
        for (k, s) in here.clone().enumerate() {
            let b = idx[next(corner(s))];
            let (mut uses, mut found) = (1u32, BORDER);
            if b as usize != a {
                for (k2, s2) in here.clone().enumerate() {
                    let c2 = corner(s2);
                    if k2 != k && idx[next(c2)] == b {
                        uses += 1;
                        found = c2 as u32 | SAME;
                    }
                    if idx[prev(c2)] == b {
                        uses += 1;
                        found = c2 as u32;
                    }
                }
            }
            let p = match uses {
                1 => BORDER,
                2 => found,
                _ => NON_MANIFOLD,
            };
            partner[corner(s)].store(p, Relaxed);
        }
    });
    // The union-find with parity: link[f] = parent << 1 | parity (the
    // face's winding relative to its parent's). Roots are always the
    // smallest face of their piece, so every link points down.
    let mut link: Vec<u32> = (0..nf as u32).map(|f| f << 1).collect();
    let mut conflict = vec![false; nf];
    let mut edge_of = vec![0u8; nf]; // bit 0: open, bit 1: non-manifold
    // Faces `base..` of `link`: x's root and parity.
    fn find(link: &mut [u32], base: usize, x: usize) -> (usize, u32) {
        let (mut r, mut p) = (x, 0u32);
        while (link[r - base] >> 1) as usize != r {
            p ^= link[r - base] & 1;
            r = (link[r - base] >> 1) as usize;
        }
        // Compress: point every face on the path at the root.
        let (mut y, mut py) = (x, p);
        while y != r {
            let up = (link[y - base] >> 1) as usize;
            let pu = py ^ (link[y - base] & 1);
            link[y - base] = ((r as u32) << 1) | py;
            y = up;
            py = pu;
        }
        (r, p)
    }
    // Joins f, whose root and parity are `(rf, pf)`, to g (rel: one of
    // them flips) in faces `base..`; f's root and parity after.
    fn join(
        link: &mut [u32],
        conflict: &mut [bool],
        base: usize,
        (rf, pf): (usize, u32),
        g: usize,
        rel: u32,
    ) -> (usize, u32) {
        let (rg, pg) = find(link, base, g);
        if rf == rg {
            if pf ^ pg != rel {
                conflict[rf - base] = true;
            }
            return (rf, pf);
        }
        let (lo, hi) = if rf < rg { (rf, rg) } else { (rg, rf) };
        let up = pf ^ pg ^ rel;
        link[hi - base] = ((lo as u32) << 1) | up;
        // A twist found in the piece goes on with it.
        conflict[lo - base] |= conflict[hi - base];
        if hi == rf { (lo, pf ^ up) } else { (rf, pf) }
    }
    // In ranges of faces on all cores: an edge to a face inside the range
    // is joined there (every link points down, so a range's finds stay in
    // it), one to a face past it is kept, packed, for one pass after. The
    // ranges by the size, not the thread count (the same work anywhere).
    let parts = nf.div_ceil(PART_FACES).clamp(1, 16);
    let per = nf.div_ceil(parts);
    let mut ranges = Vec::with_capacity(parts);
    {
        let (mut link, mut conflict, mut edge_of) =
            (&mut link[..], &mut conflict[..], &mut edge_of[..]);
        for k in 0..parts {
            let take = per.min(link.len());
            let (l, lr) = link.split_at_mut(take);
            let (c, cr) = conflict.split_at_mut(take);
            let (e, er) = edge_of.split_at_mut(take);
            ranges.push((k * per, l, c, e));
            (link, conflict, edge_of) = (lr, cr, er);
        }
    }
    let across: Vec<Vec<u64>> = ranges
        .into_par_iter()
        .map(|(base, link, conflict, edge_of)| {
            let end = base + link.len();
            let mut across = Vec::new();
            for f in base..end {
                // The face's root, found once for all its corners.
                let mut root = None;
                for c in faces.range(f) {
                    let p = partner[c].load(Relaxed);
                    if p == BORDER || p == NON_MANIFOLD {
                        edge_of[f - base] |= if p == BORDER { 1 } else { 3 };
                        continue;
                    }
                    let g = face_of((p & !SAME) as usize);
                    if g <= f {
                        // Each edge once (from its smaller face's side); a
                        // face that uses one edge twice joins nothing.
                        continue;
                    }
                    let rel = u32::from(p & SAME != 0);
                    if g < end {
                        let rf = root.unwrap_or_else(|| find(link, base, f));
                        root = Some(join(link, conflict, base, rf, g, rel));
                    } else {
                        across.push((f as u64) << 32 | (g as u64) << 1 | u64::from(rel));
                    }
                }
            }
            across
        })
        .collect();
    for &e in across.iter().flatten() {
        let (f, g) = ((e >> 32) as usize, (e as u32 >> 1) as usize);
        let rf = find(&mut link, 0, f);
        join(&mut link, &mut conflict, 0, rf, g, e as u32 & 1);
    }
    drop(across);
    drop(partner);
    drop(adj);
    // Every link points down, so one pass in order gives each face its
    // root's parity; roots are numbered as pieces, and `link` becomes
    // piece << 1 | parity.
    let mut pieces = 0u32;
    // A twisted piece is left as it is: its sums are of its faces as they
    // are (its parities mean nothing).
    let mut twisted = Vec::new();
    for f in 0..nf {
        let up = (link[f] >> 1) as usize;
        if up == f {
            link[f] = pieces << 1;
            twisted.push(conflict[f]);
            pieces += 1;
        } else {
            // `up` was visited: its entry is its piece and parity now.
            let (piece, pu) = (link[up] >> 1, link[up] & 1);
            link[f] = (piece << 1) | (pu ^ (link[f] & 1));
        }
    }
    let pieces = pieces as usize;
    drop(conflict);
    // Per piece: faces, odd faces, volume, vote, open; summed by runs of
    // faces in one piece, in blocks of faces on all cores (the blocks fixed,
    // so the sums are the same on any number of threads).
    const BLOCK: usize = 1 << 14;
    let runs: Vec<Vec<(u32, PieceSums)>> = (0..nf.div_ceil(BLOCK))
        .into_par_iter()
        .map(|k| {
            let mut runs = Vec::new();
            let (mut piece, mut twist, mut acc) = (u32::MAX, false, PieceSums::default());
            for f in k * BLOCK..((k + 1) * BLOCK).min(nf) {
                let (here, odd) = (link[f] >> 1, link[f] & 1);
                if here != piece {
                    if piece != u32::MAX {
                        runs.push((piece, acc));
                    }
                    (piece, twist, acc) = (here, twisted[here as usize], PieceSums::default());
                }
                let face = faces.face(f);
                let sign = if odd == 1 && !twist { -1.0 } else { 1.0 };
                acc.faces += 1;
                acc.odd += odd;
                acc.volume += sign * face_volume(positions, face);
                acc.open |= edge_of[f] & 1 != 0;
                acc.non_manifold |= edge_of[f] & 2 != 0;
                if let Some(nv) = normals {
                    acc.vote += sign * vote(positions, nv, face);
                }
            }
            runs.push((piece, acc));
            runs
        })
        .collect();
    let mut sums = vec![PieceSums::default(); pieces];
    for (p, s) in runs.into_iter().flatten() {
        sums[p as usize].add(&s);
    }
    for (s, &t) in sums.iter_mut().zip(&twisted) {
        s.bad = t;
    }
    // Each piece's choice: flip it relative to its root or not.
    let mut report = Orientation {
        pieces,
        ..Orientation::default()
    };
    let mut total_volume = 0.0;
    let mut closed = true;
    let mut inward = 0usize;
    let turn: Vec<bool> = sums
        .iter()
        .map(|s| {
            report.non_manifold_pieces += usize::from(s.non_manifold);
            closed &= !s.open && !s.bad;
            if s.bad {
                report.inconsistent_pieces += 1;
                // Left as it is (its sums are of its faces as they are).
                report.normals_disagree += usize::from(s.vote < 0.0 && normals.is_some());
                total_volume += s.volume;
                return false;
            }
            // Keep the winding of most of its faces ...
            let mut t = 2 * s.odd > s.faces;
            let sign = |t: bool| if t { -1.0 } else { 1.0 };
            // ... then face outwards, or follow the normals.
            if !s.open {
                if s.volume * sign(t) < 0.0 {
                    t = !t;
                }
            } else if normals.is_some() && s.vote * sign(t) < 0.0 {
                t = !t;
            }
            let volume = s.volume * sign(t);
            total_volume += volume;
            inward += usize::from(!s.open && volume <= 0.0);
            report.normals_disagree += usize::from(normals.is_some() && s.vote * sign(t) < 0.0);
            report.flipped_faces += if t { s.faces - s.odd } else { s.odd } as usize;
            t
        })
        .collect();
    let flip = if report.flipped_faces == 0 {
        Vec::new()
    } else {
        (0..nf)
            .into_par_iter()
            .with_min_len(1 << 14)
            .map(|f| {
                let piece = (link[f] >> 1) as usize;
                !sums[piece].bad && ((link[f] & 1 == 1) != turn[piece])
            })
            .collect()
    };
    // A bad piece keeps faces that disagree; a border or a non-manifold edge
    // opens the surface. Volume and pieces as `closure` counts them.
    let closure = Closure {
        closed,
        volume: total_volume / 6.0,
        pieces: if closed { pieces } else { 0 },
        inward_pieces: if closed { inward } else { 0 },
    };
    OrientPlan {
        report,
        flip,
        closure,
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::steps::finish;

    fn balanced(p: &[Vec3], fl: FaceList<'_>, n: Option<&[Vec3]>) -> Option<OrientPlan> {
        finish(balanced_plan(p, fl, n, &Pause::never()))
    }

    fn consistent(
        p: &[Vec3],
        fl: FaceList<'_>,
        n: Option<&[Vec3]>,
        side_by_side: bool,
    ) -> Option<OrientPlan> {
        finish(consistent_plan(p, fl, n, side_by_side, &Pause::never()))
    }

    /// An octahedron (closed, 8 faces) wound outwards, and a square of two
    /// triangles beside it (open), wound to face -z.
    fn scene() -> (Vec<Vec3>, Vec<u32>) {
        let p = vec![
            Vec3::X,
            Vec3::NEG_X,
            Vec3::Y,
            Vec3::NEG_Y,
            Vec3::Z,
            Vec3::NEG_Z,
            Vec3::new(3.0, 0.0, 0.0),
            Vec3::new(4.0, 0.0, 0.0),
            Vec3::new(4.0, 1.0, 0.0),
            Vec3::new(3.0, 1.0, 0.0),
        ];
        let mut t = Vec::new();
        for (a, b) in [(0, 2), (2, 1), (1, 3), (3, 0)] {
            t.extend_from_slice(&[a, b, 4, b, a, 5]);
        }
        t.extend_from_slice(&[6, 8, 7, 6, 9, 8]);
        (p, t)
    }

    #[test]
    fn the_one_pass_plan_agrees_with_the_full_one() {
        let (p, t) = scene();
        let up = vec![Vec3::Z; p.len()];
        let down = vec![-Vec3::Z; p.len()];
        let mut inward = t.clone();
        for f in 0..8 {
            inward.swap(3 * f + 1, 3 * f + 2);
        }
        for (faces, side) in [(&t, false), (&inward, false), (&t, true), (&inward, true)] {
            for normals in [None, Some(&up[..]), Some(&down[..])] {
                let fl = FaceList::triangles(faces);
                let fast = consistent(&p, fl, normals, side).expect("consistent");
                let slow = full_plan(&p, fl, normals);
                assert_eq!(fast.flip, slow.flip);
                assert_eq!(fast.report, slow.report);
                assert_eq!(fast.closure.closed, slow.closure.closed);
                assert!((fast.closure.volume - slow.closure.volume).abs() < 1e-9);
            }
        }
        // The octahedron turned inwards flips whole; the square follows the
        // normals (up: it flips; down or none: it stays).
        let fl = FaceList::triangles(&inward);
        for side in [false, true] {
            let plan = consistent(&p, fl, Some(&up), side).unwrap();
            assert_eq!(plan.report.flipped_faces, 10);
            let plan = consistent(&p, fl, None, side).unwrap();
            assert_eq!(plan.report.flipped_faces, 8);
            assert!(!plan.closure.closed);
            // Alone, the octahedron is closed (one piece: its sums come from
            // the pieces' pass, or after it), and turned.
            let alone = FaceList::triangles(&inward[..24]);
            let plan = consistent(&p, alone, None, side).unwrap();
            assert!(plan.closure.back_faces_hidden());
            assert_eq!(plan.report.flipped_faces, 8);
            let slow = full_plan(&p, alone, None);
            assert_eq!((&plan.flip, &plan.report), (&slow.flip, &slow.report));
            assert!((plan.closure.volume - slow.closure.volume).abs() < 1e-9);
            // The square alone follows the normals (up: it flips).
            let square = FaceList::triangles(&t[24..]);
            let plan = consistent(&p, square, Some(&up), side).unwrap();
            assert_eq!(plan.report.flipped_faces, 2);
            // One face flipped: the one pass declines.
            let mut one = t.clone();
            one.swap(1, 2);
            assert!(consistent(&p, FaceList::triangles(&one), None, side).is_none());
        }
    }

    #[test]
    fn a_flip_among_the_first_faces_goes_straight_to_the_full_plan() {
        let (p, t) = scene();
        assert!(!repeats_early(FaceList::triangles(&t)));
        // One face of the octahedron turned: it runs two edges the same
        // way as its neighbours.
        let mut one = t.clone();
        one.swap(1, 2);
        assert!(repeats_early(FaceList::triangles(&one)));
        let fl = FaceList::triangles(&one);
        let plan = plan_orientation(&p, fl, None);
        let slow = full_plan(&p, fl, None);
        assert_eq!(plan.flip, slow.flip);
        assert_eq!(plan.report.flipped_faces, 1);
        // A face that runs an edge from a vertex to itself.
        assert!(repeats_early(FaceList::triangles(&[0, 0, 1])));
        // Only the first faces are looked at: the same flip after them is
        // left to the one pass (which declines it).
        let mut late: Vec<u32> = (0..EARLY_FACES as u32)
            .flat_map(|f| [3 * f + 10, 3 * f + 11, 3 * f + 12])
            .collect();
        late.extend_from_slice(&one);
        assert!(!repeats_early(FaceList::triangles(&late)));
        assert!(repeats_early(FaceList::triangles(&late[3 * EARLY_FACES..])));
    }

    /// Two disjoint tori of `nu x nv` quads each split in two, the second
    /// wound inwards and shifted along x.
    fn two_tori(nu: u32, nv: u32) -> (Vec<Vec3>, Vec<u32>) {
        let mut p = Vec::new();
        let mut t = Vec::new();
        for (k, inward) in [(0u32, false), (1, true)] {
            let base = k * nu * nv;
            for i in 0..nu {
                for j in 0..nv {
                    let (u, v) = (
                        i as f32 / nu as f32 * std::f32::consts::TAU,
                        j as f32 / nv as f32 * std::f32::consts::TAU,
                    );
                    let r = 1.0 + 0.3 * v.cos();
                    p.push(Vec3::new(
                        r * u.cos() + 4.0 * k as f32,
                        r * u.sin(),
                        0.3 * v.sin(),
                    ));
                }
            }
            let at = |i: u32, j: u32| base + (i % nu) * nv + (j % nv);
            for i in 0..nu {
                for j in 0..nv {
                    let (a, b, c, d) = (at(i, j), at(i + 1, j), at(i + 1, j + 1), at(i, j + 1));
                    let mut quad = [a, b, c, a, c, d];
                    if inward {
                        quad.swap(1, 2);
                        quad.swap(4, 5);
                    }
                    t.extend_from_slice(&quad);
                }
            }
        }
        (p, t)
    }

    fn same_plan(a: &OrientPlan, b: &OrientPlan) {
        assert_eq!(a.flip, b.flip);
        assert_eq!(a.report, b.report);
        assert_eq!(a.closure.closed, b.closure.closed);
        assert_eq!(a.closure.pieces, b.closure.pieces);
        assert_eq!(a.closure.inward_pieces, b.closure.inward_pieces);
        assert!((a.closure.volume - b.closure.volume).abs() < 1e-6 * a.closure.volume.abs());
    }

    #[test]
    fn the_balanced_pass_agrees_with_the_edge_pass_and_refuses_what_it_cannot_prove() {
        let (p, t) = two_tori(200, 100);
        assert!(t.len() / 3 >= BALANCED_FACES);
        let fl = FaceList::triangles(&t);
        let fast = balanced(&p, fl, None).expect("closed and consistent");
        same_plan(&fast, &consistent(&p, fl, None, true).unwrap());
        same_plan(&fast, &full_plan(&p, fl, None));
        // The inward torus turns, whole; both then face outwards.
        assert_eq!(fast.report.flipped_faces, t.len() / 6);
        assert!(fast.closure.back_faces_hidden());
        assert_eq!(fast.closure.pieces, 2);
        // The same on one thread.
        let one = rayon::ThreadPoolBuilder::new()
            .num_threads(1)
            .build()
            .unwrap();
        same_plan(&fast, &one.install(|| balanced(&p, fl, None)).unwrap());
        // The same in steps, a chunk a step (every point stops).
        let pause = Pause::every(std::time::Duration::ZERO).with_chunk(1);
        let stepped = finish(plan_orientation_stepped(&p, fl, None, &pause));
        same_plan(&fast, &stepped);
        let chunks = (t.len() / 3).div_ceil(BALANCED_CHUNK);
        assert!(pause.stops() > chunks, "{} stops", pause.stops());
        // With normals, their vote is counted as the edge pass counts it.
        let out: Vec<Vec3> = p
            .iter()
            .map(|q| *q - Vec3::new(q.x.round(), 0.0, 0.0))
            .collect();
        same_plan(
            &balanced(&p, fl, Some(&out)).unwrap(),
            &consistent(&p, fl, Some(&out), true).unwrap(),
        );
        // A hole (one face gone), one face reversed, an edge from a vertex
        // to itself: not proven here.
        assert!(balanced(&p, FaceList::triangles(&t[3..]), None).is_none());
        let mut flipped = t.clone();
        flipped.swap(301, 302);
        assert!(balanced(&p, FaceList::triangles(&flipped), None).is_none());
        let mut pinched = t.clone();
        pinched[5] = pinched[4];
        assert!(balanced(&p, FaceList::triangles(&pinched), None).is_none());
        // Quads (CSR faces): the same plan as their triangles'.
        let half = t.len() / 12;
        let quads: Vec<u32> = t
            .chunks_exact(6)
            .enumerate()
            .flat_map(|(k, q)| {
                if k < half {
                    [q[0], q[1], q[2], q[5]]
                } else {
                    [q[0], q[4], q[5], q[2]]
                }
            })
            .collect();
        let offsets: Vec<u32> = (0..=quads.len() as u32 / 4).map(|f| 4 * f).collect();
        let ql = FaceList::polygons(&offsets, &quads);
        same_plan(&balanced(&p, ql, None).unwrap(), &full_plan(&p, ql, None));
    }
}
