//! Mesh construction errors.

/// Why a mesh could not be built from its buffers.
#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
#[non_exhaustive]
pub enum MeshError {
    /// CSR offsets that do not start at 0, decrease, or do not end at the index count.
    #[error("face offsets are not monotone from 0 to {indices} (face {face})")]
    BadOffsets {
        /// The first face whose offsets are wrong.
        face: usize,
        /// Number of face indices.
        indices: usize,
    },
    /// A face refers to a vertex that does not exist.
    #[error("face {face} refers to vertex {index}, but the mesh has {vertices} vertices")]
    IndexOutOfRange {
        /// The face.
        face: usize,
        /// The index.
        index: u32,
        /// Number of vertices.
        vertices: usize,
    },
    /// A per-vertex attribute with the wrong length.
    #[error("{attribute} has {found} entries, expected one per vertex ({expected})")]
    AttributeLength {
        /// Which attribute.
        attribute: &'static str,
        /// Its length.
        found: usize,
        /// The vertex count.
        expected: usize,
    },
    /// A position that is NaN or infinite.
    #[error("vertex {vertex} has a non-finite position")]
    NonFinitePosition {
        /// The vertex.
        vertex: usize,
    },
    /// More vertices or indices than 32-bit indices can address.
    #[error("the mesh is too large for 32-bit indices")]
    TooLarge,
}
