//! A borrowed view of a face list: triangles (three indices each) or CSR polygons.

/// Faces as the normal and crease code sees them.
#[derive(Debug, Clone, Copy)]
pub struct FaceList<'a> {
    /// `None` for triangles (face `i` is `indices[3i..3i+3]`).
    offsets: Option<&'a [u32]>,
    indices: &'a [u32],
}

impl<'a> FaceList<'a> {
    /// Three indices per face.
    #[must_use]
    pub fn triangles(indices: &'a [u32]) -> FaceList<'a> {
        FaceList {
            offsets: None,
            indices,
        }
    }

    /// CSR polygons (`offsets` has `faces + 1` entries).
    #[must_use]
    pub fn polygons(offsets: &'a [u32], indices: &'a [u32]) -> FaceList<'a> {
        FaceList {
            offsets: Some(offsets),
            indices,
        }
    }

    /// Number of faces.
    #[must_use]
    pub fn len(&self) -> usize {
        match self.offsets {
            None => self.indices.len() / 3,
            Some(o) => o.len().saturating_sub(1),
        }
    }

    /// Whether there are no faces.
    #[must_use]
    pub fn is_empty(&self) -> bool {
        self.len() == 0
    }

    /// All indices (corners), face after face.
    #[must_use]
    pub fn indices(&self) -> &'a [u32] {
        self.indices
    }

    /// The CSR offsets, when the faces are polygons.
    #[must_use]
    pub fn offsets(&self) -> Option<&'a [u32]> {
        self.offsets
    }

    /// The corner range of face `i`.
    #[inline]
    #[must_use]
    pub fn range(&self, i: usize) -> std::ops::Range<usize> {
        match self.offsets {
            None => 3 * i..3 * i + 3,
            Some(o) => o[i] as usize..o[i + 1] as usize,
        }
    }

    /// The corner range of faces `faces.start..faces.end`.
    #[must_use]
    pub fn range_of(&self, faces: std::ops::Range<usize>) -> std::ops::Range<usize> {
        if faces.is_empty() {
            return 0..0;
        }
        self.range(faces.start).start..self.range(faces.end - 1).end
    }

    /// The vertex indices of face `i`.
    #[inline]
    #[must_use]
    pub fn face(&self, i: usize) -> &'a [u32] {
        &self.indices[self.range(i)]
    }
}

/// A face list without its faces of fewer than three corners (a PLY face
/// whose list count is 0, 1 or 2: no surface, no edge of a surface), and
/// where each kept face and corner came from. The stages that reason
/// about edges (closure, orientation) run on it, so such a face neither
/// panics them nor opens or closes a surface.
pub(crate) struct Solid {
    offsets: Vec<u32>,
    indices: Vec<u32>,
    /// For each kept face, its number in the original list.
    pub(crate) kept: Vec<u32>,
}

impl Solid {
    /// `None` when every face has three corners or more (nothing to copy:
    /// the common case costs one pass over the offsets, and none for
    /// triangles).
    pub(crate) fn of(faces: FaceList<'_>) -> Option<Solid> {
        use rayon::prelude::*;
        let offsets = faces.offsets()?;
        if offsets.par_windows(2).all(|w| w[1] - w[0] >= 3) {
            return None;
        }
        let mut out = Solid {
            offsets: vec![0],
            indices: Vec::with_capacity(faces.indices().len()),
            kept: Vec::with_capacity(faces.len()),
        };
        for f in 0..faces.len() {
            let face = faces.face(f);
            if face.len() >= 3 {
                out.indices.extend_from_slice(face);
                out.offsets.push(out.indices.len() as u32);
                out.kept.push(f as u32);
            }
        }
        Some(out)
    }

    /// The kept faces.
    pub(crate) fn faces(&self) -> FaceList<'_> {
        FaceList::polygons(&self.offsets, &self.indices)
    }
}
