//! The reading entry points.

use std::path::Path;
use std::sync::atomic::{AtomicU64, Ordering};

use crate::data::PlyData;
use crate::error::{Error, Location, WarningKind, Warnings};
use crate::header::{Header, parse_header};
use crate::types::Format;
use crate::{ascii, binary};

/// When the reader may use more than one thread.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq)]
#[non_exhaustive]
pub enum Parallel {
    /// Split big bodies over all of rayon's threads (the default).
    #[default]
    Auto,
    /// Use the parallel strategies even on small bodies (tests use this to
    /// check them against the sequential ones).
    Always,
    /// Decode on the calling thread only.
    Never,
}

/// Options for reading.
#[derive(Clone, Copy, Default)]
pub struct ReadOptions<'a> {
    /// When to use more than one thread.
    pub parallel: Parallel,
    /// Turn every warning into an error.
    pub strict: bool,
    /// Called with (bytes decoded so far, body size) as the body is read, from any thread.
    pub progress: Option<&'a (dyn Fn(u64, u64) + Sync)>,
    /// Called with byte ranges of the input that the reader will not read again,
    /// so a memory-mapped input can drop them (see [`FileBytes::release`]).
    pub release: Option<&'a (dyn Fn(usize, usize) + Sync)>,
}

impl std::fmt::Debug for ReadOptions<'_> {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("ReadOptions")
            .field("strict", &self.strict)
            .field("parallel", &self.parallel)
            .field("progress", &self.progress.is_some())
            .field("release", &self.release.is_some())
            .finish()
    }
}

impl<'a> ReadOptions<'a> {
    /// Default options: lenient, no progress.
    #[must_use]
    pub fn new() -> ReadOptions<'a> {
        ReadOptions::default()
    }

    /// Sets strict mode.
    #[must_use]
    pub fn with_strict(mut self, strict: bool) -> ReadOptions<'a> {
        self.strict = strict;
        self
    }

    /// Sets when to use more than one thread.
    #[must_use]
    pub fn with_parallel(mut self, parallel: Parallel) -> ReadOptions<'a> {
        self.parallel = parallel;
        self
    }

    /// Sets a callback for input ranges that are no longer needed.
    #[must_use]
    pub fn with_release(mut self, release: &'a (dyn Fn(usize, usize) + Sync)) -> ReadOptions<'a> {
        self.release = Some(release);
        self
    }

    /// Sets a progress callback.
    #[must_use]
    pub fn with_progress(mut self, progress: &'a (dyn Fn(u64, u64) + Sync)) -> ReadOptions<'a> {
        self.progress = Some(progress);
        self
    }
}

/// Counts decoded bytes and forwards them to the caller's callback.
pub(crate) struct Progress<'a> {
    done: AtomicU64,
    total: u64,
    callback: Option<&'a (dyn Fn(u64, u64) + Sync)>,
    release: Option<&'a (dyn Fn(usize, usize) + Sync)>,
}

impl Progress<'_> {
    /// A sink that tells no one.
    pub(crate) fn silent() -> Progress<'static> {
        Progress {
            done: AtomicU64::new(0),
            total: 0,
            callback: None,
            release: None,
        }
    }

    /// Marks `start..end` of the input as decoded and not needed again.
    pub(crate) fn consumed(&self, start: usize, end: usize) {
        self.add(end - start);
        if let Some(r) = self.release {
            r(start, end);
        }
    }

    pub(crate) fn add(&self, bytes: usize) {
        if let Some(cb) = self.callback {
            let done = self.done.fetch_add(bytes as u64, Ordering::Relaxed) + bytes as u64;
            cb(done.min(self.total), self.total);
        }
    }
}

/// Parses only the header of a PLY file held in memory.
///
/// # Errors
/// Any header error, or in strict mode a header warning.
pub fn read_header(
    bytes: &[u8],
    options: &ReadOptions<'_>,
) -> Result<(Header, Vec<crate::Warning>), Error> {
    let mut warnings = Warnings::new(options.strict);
    let parsed = parse_header(bytes, &mut warnings)?;
    Ok((parsed.header, warnings.list))
}

/// Reads a whole PLY file held in memory: every element and property.
///
/// # Errors
/// Any malformed header or body, with its location; in strict mode, any warning.
///
/// # Example
/// ```
/// let file = b"ply\nformat ascii 1.0\nelement vertex 1\nproperty float x\nend_header\n1.5\n";
/// let data = meshlight_ply::read(file, &meshlight_ply::ReadOptions::new())?;
/// assert_eq!(data.elements[0].def.count, 1);
/// # Ok::<(), meshlight_ply::Error>(())
/// ```
pub fn read(bytes: &[u8], options: &ReadOptions<'_>) -> Result<PlyData, Error> {
    read_impl(bytes, options, &[]).map(|(data, _)| data)
}

/// Positions decoded straight into `[x, y, z]` triples, and the element they came from.
pub(crate) type Positions = Option<(usize, Vec<[f32; 3]>)>;

/// [`read`], and for the first element named in `positions_of` whose rows are
/// fixed-size with `float` x, y and z, those three decoded straight into
/// triples (their columns are left empty), saving a copy for the mesh view.
pub(crate) fn read_impl(
    bytes: &[u8],
    options: &ReadOptions<'_>,
    positions_of: &[&str],
) -> Result<(PlyData, Positions), Error> {
    let mut warnings = Warnings::new(options.strict);
    let parsed = parse_header(bytes, &mut warnings)?;
    let header = &parsed.header;
    let progress = Progress {
        done: AtomicU64::new(0),
        total: (bytes.len() - parsed.body_offset) as u64,
        callback: options.progress,
        release: options.release,
    };
    let mut positions = None;
    let elements = match header.format {
        Format::Ascii => ascii::decode(bytes, &parsed, &mut warnings, &progress, options.parallel)?,
        Format::BinaryLittleEndian | Format::BinaryBigEndian => {
            let ctx = binary::Ctx {
                bytes,
                big_endian: header.format == Format::BinaryBigEndian,
                progress: &progress,
                parallel: options.parallel,
            };
            let mut pos = parsed.body_offset;
            let mut out = Vec::with_capacity(header.elements.len());
            let target = positions_of.iter().find_map(|n| header.element_index(n));
            for (i, def) in header.elements.iter().enumerate() {
                let xyz = if target == Some(i) {
                    binary::xyz_f32(def)
                } else {
                    None
                };
                let (e, end) = match xyz {
                    Some(xyz) => {
                        let (e, p, end) = binary::decode_with_positions(ctx, def, pos, xyz)?;
                        positions = Some((i, p));
                        (e, end)
                    }
                    None => binary::decode_element(ctx, def, pos)?,
                };
                out.push(e);
                pos = end;
            }
            if pos < bytes.len() {
                warnings.warn(
                    WarningKind::TrailingData {
                        bytes: (bytes.len() - pos) as u64,
                    },
                    Location::at(pos as u64),
                )?;
            }
            out
        }
    };
    let data = PlyData {
        header: parsed.header,
        elements,
        warnings: warnings.list,
    };
    Ok((data, positions))
}

/// The bytes of a file: memory-mapped when possible, read otherwise.
pub enum FileBytes {
    /// A read-only memory map.
    Mapped(memmap2::Mmap),
    /// The file read into memory.
    Owned(Vec<u8>),
}

impl std::ops::Deref for FileBytes {
    type Target = [u8];
    fn deref(&self) -> &[u8] {
        match self {
            FileBytes::Mapped(m) => m,
            FileBytes::Owned(v) => v,
        }
    }
}

impl FileBytes {
    /// Opens a file for reading, mapping it into memory when it is a regular file.
    ///
    /// # Errors
    /// The I/O error, naming the file.
    pub fn open(path: &Path) -> Result<FileBytes, Error> {
        let file = std::fs::File::open(path).map_err(|e| Error::io(&e, path))?;
        let meta = file.metadata().map_err(|e| Error::io(&e, path))?;
        if meta.is_dir() {
            return Err(Error::is_a_directory(path));
        }
        if meta.is_file() && meta.len() > 0 {
            // SAFETY: the map is read-only and private to this process. If another
            // process truncates the file while it is mapped, reads past the new end
            // fault (SIGBUS); that is the documented limit of reading through a map.
            // (Every non-empty regular file is mapped: reading a bunny-sized file
            // instead was no faster in a thumbnail batch.) A pipe, an empty file or
            // a failed map is read.
            #[allow(unsafe_code)]
            let map = unsafe { memmap2::MmapOptions::new().map(&file) };
            if let Ok(map) = map {
                #[cfg(unix)]
                let _ = map.advise(memmap2::Advice::Sequential);
                return Ok(FileBytes::Mapped(map));
            }
        }
        let mut v = Vec::new();
        std::io::Read::read_to_end(&mut &file, &mut v).map_err(|e| Error::io(&e, path))?;
        Ok(FileBytes::Owned(v))
    }
}

impl FileBytes {
    /// Drops the pages of `start..end` from memory (mapped files only); a later
    /// read of them reads the file again. Partial pages at either end are kept.
    pub fn release(&self, start: usize, end: usize) {
        #[cfg(unix)]
        if let FileBytes::Mapped(m) = self {
            const PAGE: usize = 4096;
            let a = start.div_ceil(PAGE) * PAGE;
            let b = end.min(m.len()) / PAGE * PAGE;
            if b > a {
                // SAFETY: the map is private and read-only, so dropping its pages
                // loses nothing: the next access reads them back from the file.
                // No reference into the range is used after this call by the reader,
                // and any later access is still valid memory.
                #[allow(unsafe_code)]
                let _ = unsafe {
                    m.unchecked_advise_range(memmap2::UncheckedAdvice::DontNeed, a, b - a)
                };
            }
        }
        #[cfg(not(unix))]
        let _ = (start, end);
    }
}

/// Reads a PLY file from disk; errors name the file.
///
/// # Errors
/// As [`read`], plus I/O errors.
pub fn read_file(path: &Path, options: &ReadOptions<'_>) -> Result<PlyData, Error> {
    let bytes = FileBytes::open(path)?;
    let release = |a: usize, b: usize| bytes.release(a, b);
    let mut options = *options;
    if options.release.is_none() {
        options.release = Some(&release);
    }
    read(&bytes, &options).map_err(|e| e.with_path(path))
}
