//! The pipeline's errors.

use std::path::PathBuf;

/// What can go wrong between a file's bytes and an image on disk.
#[derive(Debug, thiserror::Error)]
#[non_exhaustive]
pub enum PipelineError {
    /// The PLY bytes could not be read.
    #[error(transparent)]
    Ply(#[from] meshlight_ply::Error),
    /// A file of another format could not be read.
    #[error("{0}")]
    Foreign(Box<meshlight_formats::ForeignError>),
    /// The PLY data does not make a mesh (an index out of range, a
    /// non-finite position).
    #[error("building the mesh")]
    Mesh(#[source] meshlight_mesh::MeshError),
    /// The scene's sizes or the mesh do not fit the rasterizer.
    #[error(transparent)]
    Render(#[from] meshlight_raster::RenderError),
    /// The file has nothing the scene can draw.
    #[error("nothing to draw: {0}")]
    NothingToDraw(String),
    /// The PNG encoder failed.
    #[error("encoding the PNG")]
    Encode(#[from] png::EncodingError),
    /// A mesh with more vertices than a PLY `int` index can name.
    #[error("too many vertices for int indices")]
    TooManyVertices,
    /// The image would not fit in the memory this process may still use.
    #[error(
        "not enough memory for a {width}x{height} image: it needs about {} MiB, and {} MiB are available",
        need >> 20,
        have >> 20
    )]
    OutOfMemory {
        /// Output width in pixels.
        width: u32,
        /// Output height in pixels.
        height: u32,
        /// About how many bytes the render needs.
        need: u64,
        /// How many bytes may still be allocated.
        have: u64,
    },
    /// A panic inside meshlight (a bug: no input may cause one), caught by
    /// a front end (with [`panic_message`]) and reported as an error.
    #[error("internal error (a bug in meshlight; please report it with the file): {0}")]
    Internal(String),
    /// Writing an output file failed.
    #[error("writing {}", path.display())]
    Write {
        /// The file that was to be written.
        path: PathBuf,
        /// The step that failed.
        #[source]
        source: WriteError,
    },
}

impl From<meshlight_formats::Error> for PipelineError {
    fn from(e: meshlight_formats::Error) -> PipelineError {
        match e {
            meshlight_formats::Error::Ply(e) => PipelineError::Ply(e),
            meshlight_formats::Error::Foreign(e) => PipelineError::Foreign(e),
        }
    }
}

/// The step of writing a file that failed.
#[derive(Debug, thiserror::Error)]
#[non_exhaustive]
pub enum WriteError {
    /// The temporary file beside the output could not be created.
    #[error("creating {}", path.display())]
    Create {
        /// The temporary file.
        path: PathBuf,
        /// Why.
        #[source]
        source: std::io::Error,
    },
    /// The finished temporary file could not be renamed into place.
    #[error("renaming {} to {}", from.display(), to.display())]
    Rename {
        /// The temporary file.
        from: PathBuf,
        /// The output.
        to: PathBuf,
        /// Why.
        #[source]
        source: std::io::Error,
    },
    /// Writing the bytes failed.
    #[error(transparent)]
    Io(#[from] std::io::Error),
    /// The file has nothing the scene can draw.
    #[error("nothing to draw: {0}")]
    NothingToDraw(String),
    /// The PNG encoder failed.
    #[error(transparent)]
    Png(#[from] png::EncodingError),
    /// The JPEG encoder failed.
    #[error(transparent)]
    Jpeg(#[from] jpeg_encoder::EncodingError),
}

/// A caught panic's message (its `&str` or `String` payload).
#[must_use]
pub fn panic_message(payload: &(dyn std::any::Any + Send)) -> String {
    payload
        .downcast_ref::<&str>()
        .map(|s| (*s).to_owned())
        .or_else(|| payload.downcast_ref::<String>().cloned())
        .unwrap_or_else(|| "unknown cause".to_owned())
}
