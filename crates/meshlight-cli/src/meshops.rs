//! The command line's names for the mesh options of `convert` and `render`.

use meshlight_mesh::NormalWeighting;
use meshlight_pipeline::NormalsChoice;

/// Which normals `convert` writes.
#[derive(Clone, Copy, Debug, PartialEq, Eq, clap::ValueEnum)]
pub enum NormalsMode {
    /// The file's own normals; computed smooth ones when it has none.
    Keep,
    /// Vertex normals averaged over the faces (split at `--crease` when given).
    Smooth,
    /// One normal per face (its polygon's Newell normal): vertices are split per face.
    Flat,
    /// No normals.
    None,
    /// Estimated from each vertex's nearest neighbours (PCA, consistently
    /// oriented): for point clouds (see --neighbours).
    Estimate,
}

impl NormalsMode {
    /// The pipeline's choice; estimation with `neighbours` per point.
    pub fn choice(self, neighbours: u32) -> NormalsChoice {
        match self {
            NormalsMode::Keep => NormalsChoice::Keep,
            NormalsMode::Smooth => NormalsChoice::Smooth,
            NormalsMode::Flat => NormalsChoice::Flat,
            NormalsMode::None => NormalsChoice::None,
            NormalsMode::Estimate => NormalsChoice::Estimate(meshlight_mesh::EstimateOptions {
                neighbours: neighbours as usize,
                ..meshlight_mesh::EstimateOptions::default()
            }),
        }
    }
}

/// How face normals are weighted into vertex normals.
#[derive(Clone, Copy, Debug, PartialEq, Eq, clap::ValueEnum)]
pub enum WeightingArg {
    /// By face area: the sum of unnormalised face normals (the lecture's weighted average).
    Area,
    /// By the face's corner angle at the vertex.
    Angle,
    /// Plain average.
    Uniform,
}

impl From<WeightingArg> for NormalWeighting {
    fn from(w: WeightingArg) -> NormalWeighting {
        match w {
            WeightingArg::Area => NormalWeighting::Area,
            WeightingArg::Angle => NormalWeighting::Angle,
            WeightingArg::Uniform => NormalWeighting::Uniform,
        }
    }
}
