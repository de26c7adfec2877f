//! Indexed flat shading without a primitive index.
//!
//! A fragment shader's `@interpolate(flat)` inputs come from its triangle's
//! first (provoking) vertex. If every triangle's first vertex belongs to that
//! triangle alone, the vertex can carry the triangle's flat data (its normal,
//! the point where its equation is evaluated, its colour), and the mesh can
//! still be drawn from an index buffer that shares the other two corners.
//!
//! Each triangle, in order, takes one of its own corners that no earlier
//! triangle has taken, rotated to the front (a rotation keeps the winding).
//! When all three are taken, it gets a copy of its first corner. A closed mesh
//! has about twice as many triangles as vertices, so about one vertex per
//! triangle comes out, where drawing unindexed takes three.

/// Marks a vertex that provokes no triangle.
pub(crate) const NONE: u32 = u32::MAX;

/// A triangle mesh laid out for indexed flat shading.
#[derive(Debug, Clone, PartialEq, Eq)]
pub(crate) struct Provoking {
    /// The triangles, each rotated so that its first vertex is its own.
    pub indices: Vec<u32>,
    /// For every vertex of the layout, the input vertex it copies (the input
    /// vertices first, in order, then the copies).
    pub source: Vec<u32>,
    /// For every vertex of the layout, the triangle it is first in ([`NONE`]
    /// for none).
    pub provokes: Vec<u32>,
}

/// Lays out the triangles `indices` (over `vertices` vertices) so that every
/// triangle's first vertex is its own. `None` when the layout would need more
/// than 2^32 vertices.
pub(crate) fn provoking(indices: &[u32], vertices: usize) -> Option<Provoking> {
    let mut provokes = vec![NONE; vertices];
    let mut source: Vec<u32> = (0..u32::try_from(vertices).ok()?).collect();
    let mut out = Vec::with_capacity(indices.len());
    for (t, tri) in indices.chunks_exact(3).enumerate() {
        let t = u32::try_from(t).ok()?;
        let [a, b, c] = [tri[0], tri[1], tri[2]];
        let free = |v: u32| provokes[v as usize] == NONE;
        let rotated = if free(a) {
            [a, b, c]
        } else if free(b) {
            [b, c, a]
        } else if free(c) {
            [c, a, b]
        } else {
            let copy = u32::try_from(source.len()).ok().filter(|&c| c != NONE)?;
            source.push(a);
            provokes.push(NONE);
            [copy, b, c]
        };
        provokes[rotated[0] as usize] = t;
        out.extend_from_slice(&rotated);
    }
    Some(Provoking {
        indices: out,
        source,
        provokes,
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The properties the flat pipeline relies on, for any triangle list.
    fn check(indices: &[u32], vertices: usize) -> Provoking {
        let p = provoking(indices, vertices).unwrap();
        assert_eq!(p.indices.len(), indices.len());
        assert_eq!(p.source.len(), p.provokes.len());
        assert_eq!(
            &p.source[..vertices],
            (0..vertices as u32).collect::<Vec<_>>()
        );
        for (t, (new, old)) in p
            .indices
            .chunks_exact(3)
            .zip(indices.chunks_exact(3))
            .enumerate()
        {
            // The first vertex is this triangle's own.
            assert_eq!(p.provokes[new[0] as usize], t as u32, "triangle {t}");
            // The same corners, in the same cyclic order (the winding is kept).
            let src = new
                .iter()
                .map(|&v| p.source[v as usize])
                .collect::<Vec<_>>();
            let rotations = [
                [old[0], old[1], old[2]],
                [old[1], old[2], old[0]],
                [old[2], old[0], old[1]],
            ];
            assert!(
                rotations.iter().any(|r| r[..] == src[..]),
                "triangle {t}: {src:?} vs {old:?}"
            );
        }
        // Every copy provokes a triangle.
        assert!(p.provokes[vertices..].iter().all(|&t| t != NONE));
        p
    }

    #[test]
    fn a_grid_gets_about_one_vertex_per_triangle() {
        // A closed torus grid of u x v vertices, two triangles a cell.
        let (u, v) = (40u32, 30u32);
        let at = |i: u32, j: u32| (i % u) * v + (j % v);
        let mut idx = Vec::new();
        for i in 0..u {
            for j in 0..v {
                let (a, b, c, d) = (at(i, j), at(i + 1, j), at(i + 1, j + 1), at(i, j + 1));
                idx.extend_from_slice(&[a, b, c, a, c, d]);
            }
        }
        let n = (u * v) as usize;
        let p = check(&idx, n);
        let triangles = idx.len() / 3;
        // At least one vertex per triangle, and far fewer than three.
        assert!(p.source.len() >= triangles);
        assert!(
            p.source.len() <= triangles + n / 10,
            "{} vertices",
            p.source.len()
        );
    }

    #[test]
    fn degenerate_and_repeated_triangles_still_get_their_own_first_vertex() {
        let idx = [0, 1, 2, 0, 1, 2, 0, 1, 2, 0, 1, 2, 2, 2, 2, 3, 0, 1];
        let p = check(&idx, 4);
        assert_eq!(p.source.len(), 4 + 2);
        assert!(provoking(&[], 0).unwrap().indices.is_empty());
    }
}
