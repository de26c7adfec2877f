//! A mesh read a slice at a time: for a caller that must not block for long
//! (a browser page, which has one thread and has to keep drawing), the body
//! is decoded in steps of about a given number of bytes, with the same
//! results and the same errors as [`read_mesh`](crate::read_mesh).
//!
//! Ascii bodies go through the sequential driver, stopped between rows.
//! Binary elements are decoded a run of rows at a time by the same decoders
//! as a whole read (each run is an element of fewer rows), after the checks
//! a whole read makes of the element; the runs are then joined.

use crate::binary::{self, Ctx};
use crate::data::{ElementData, ListColumn, ListLengths, PlyData, PropertyData};
use crate::error::{Error, Location, Warning, WarningKind, Warnings};
use crate::header::{Header, ParsedHeader, parse_header};
use crate::mesh::{PlyMesh, VERTEX_ELEMENTS};
use crate::read::{Parallel, Positions, Progress, ReadOptions};
use crate::types::Format;
use crate::{ascii, locate};

/// A PLY mesh being read in steps (see the module's text). Each call gets
/// the same bytes.
///
/// ```
/// let file = b"ply\nformat ascii 1.0\nelement vertex 2\nproperty float x\nend_header\n1\n2\n";
/// let mut read = meshlight_ply::SteppedRead::new(file, &meshlight_ply::ReadOptions::new())?;
/// while !read.step(file, 1)? {}
/// let (_, mesh, _) = read.finish(file)?;
/// assert_eq!(mesh.positions.len(), 2);
/// # Ok::<(), meshlight_ply::Error>(())
/// ```
pub struct SteppedRead {
    parsed: ParsedHeader,
    warnings: Warnings,
    parallel: Parallel,
    body: Body,
}

enum Body {
    Ascii(ascii::BodyCursor),
    Binary(BinaryCursor),
}

/// Where a binary body has got to.
struct BinaryCursor {
    pos: usize,
    /// The element being read, the rows of it done, and those rows.
    element: usize,
    row: u64,
    current: Option<ElementData>,
    done: Vec<ElementData>,
    /// The element whose x y z go straight into triples, and those triples.
    target: Option<(usize, [usize; 3])>,
    positions: Vec<[f32; 3]>,
    finished: bool,
}

impl SteppedRead {
    /// Parses the header; the body is read by [`step`](SteppedRead::step).
    ///
    /// # Errors
    /// Any header error, or in strict mode a header warning.
    pub fn new(bytes: &[u8], options: &ReadOptions<'_>) -> Result<SteppedRead, Error> {
        let mut warnings = Warnings::new(options.strict);
        let parsed = parse_header(bytes, &mut warnings)?;
        let header = &parsed.header;
        let body = match header.format {
            Format::Ascii => Body::Ascii(ascii::BodyCursor::new(&parsed)),
            Format::BinaryLittleEndian | Format::BinaryBigEndian => {
                let target = VERTEX_ELEMENTS
                    .iter()
                    .find_map(|n| header.element_index(n))
                    .and_then(|i| Some((i, binary::xyz_f32(&header.elements[i])?)));
                Body::Binary(BinaryCursor {
                    pos: parsed.body_offset,
                    element: 0,
                    row: 0,
                    current: None,
                    done: Vec::with_capacity(header.elements.len()),
                    target,
                    positions: Vec::new(),
                    finished: false,
                })
            }
        };
        Ok(SteppedRead {
            parsed,
            warnings,
            parallel: options.parallel,
            body,
        })
    }

    /// The file's header.
    #[must_use]
    pub fn header(&self) -> &Header {
        &self.parsed.header
    }

    /// Bytes of the body read so far, and the body's size.
    #[must_use]
    pub fn progress(&self, bytes: &[u8]) -> (u64, u64) {
        let pos = match &self.body {
            Body::Ascii(c) => c.pos(),
            Body::Binary(c) => c.pos,
        };
        let body = self.parsed.body_offset;
        ((pos - body) as u64, (bytes.len() - body) as u64)
    }

    /// Reads about `budget` more bytes of the body (at least one row):
    /// `true` once all of it is read.
    ///
    /// # Errors
    /// What [`read_mesh`](crate::read_mesh) would report for the same bytes.
    pub fn step(&mut self, bytes: &[u8], budget: usize) -> Result<bool, Error> {
        let progress = Progress::silent();
        match &mut self.body {
            Body::Ascii(c) => {
                let until = c.pos().saturating_add(budget.max(1));
                c.advance(bytes, &self.parsed, &mut self.warnings, &progress, until)
            }
            Body::Binary(c) => {
                let ctx = Ctx {
                    bytes,
                    big_endian: self.parsed.header.format == Format::BinaryBigEndian,
                    progress: &progress,
                    parallel: self.parallel,
                };
                c.advance(ctx, &self.parsed.header, &mut self.warnings, budget.max(1))
            }
        }
    }

    /// The mesh, once [`step`](SteppedRead::step) has said `true`.
    ///
    /// # Errors
    /// The mesh errors of [`read_mesh`](crate::read_mesh) (a face index out
    /// of range, ...), or a body not read to its end.
    pub fn finish(self, bytes: &[u8]) -> Result<(Header, PlyMesh, Vec<Warning>), Error> {
        let (elements, positions): (Vec<ElementData>, Positions) = match self.body {
            Body::Ascii(c) if c.finished() => (c.elements, None),
            Body::Binary(c) if c.finished => {
                let positions = c.target.map(|(i, _)| (i, c.positions));
                (c.done, positions)
            }
            _ => {
                return Err(Error::new(
                    crate::ErrorKind::Internal("the body was not read to its end".into()),
                    Location::at(bytes.len() as u64),
                ));
            }
        };
        let header = self.parsed.header.clone();
        let data = PlyData {
            header: self.parsed.header,
            elements,
            warnings: Vec::new(),
        };
        let mesh = PlyMesh::build(data, positions).map_err(|e| locate::place(bytes, e))?;
        Ok((header, mesh, self.warnings.list))
    }
}

impl BinaryCursor {
    fn advance(
        &mut self,
        ctx: Ctx<'_>,
        header: &Header,
        warnings: &mut Warnings,
        budget: usize,
    ) -> Result<bool, Error> {
        let stop = self.pos.saturating_add(budget);
        while let Some(def) = header.elements.get(self.element) {
            if self.pos >= stop {
                return Ok(false);
            }
            if def.properties.is_empty() || def.count == 0 {
                let (e, end) = binary::decode_element(ctx, def, self.pos)?;
                self.done.push(e);
                self.pos = end;
                self.element += 1;
                continue;
            }
            if self.row == 0 {
                binary::check_element(ctx, def, self.pos)?;
            }
            let per_row = def
                .fixed_row_size()
                .map_or(def.min_binary_row_size(), |s| s as u64)
                .max(1);
            let rows = ((stop - self.pos) as u64 / per_row).clamp(1, def.count - self.row);
            let mut run = def.clone();
            run.count = rows;
            let first = self.row;
            let placed = |mut e: Error| {
                // The run's rows are numbered from its first.
                if e.location.element.as_deref() == Some(def.name.as_str()) {
                    e.location.row = e.location.row.map(|r| r + first);
                }
                e
            };
            let (data, end) = match self.target {
                Some((i, xyz)) if i == self.element => {
                    let (e, p, end) =
                        binary::decode_with_positions(ctx, &run, self.pos, xyz).map_err(placed)?;
                    if self.positions.capacity() == 0 {
                        self.positions.reserve_exact(def.count as usize);
                    }
                    self.positions.extend_from_slice(&p);
                    (e, end)
                }
                _ => binary::decode_element(ctx, &run, self.pos).map_err(placed)?,
            };
            self.pos = end;
            self.row += rows;
            match &mut self.current {
                None => self.current = Some(data),
                Some(c) => append(c, data),
            }
            if self.row == def.count {
                let mut e = self.current.take().expect("set above");
                e.def = def.clone();
                self.done.push(e);
                self.element += 1;
                self.row = 0;
            }
        }
        if !self.finished {
            self.finished = true;
            if self.pos < ctx.bytes.len() {
                warnings.warn(
                    WarningKind::TrailingData {
                        bytes: (ctx.bytes.len() - self.pos) as u64,
                    },
                    Location::at(self.pos as u64),
                )?;
            }
        }
        Ok(true)
    }
}

/// Appends the rows of `more` (a later run of the same element) to `to`.
fn append(to: &mut ElementData, more: ElementData) {
    for (a, b) in to.properties.iter_mut().zip(more.properties) {
        match (a, b) {
            (PropertyData::Scalar(a), PropertyData::Scalar(mut b)) => a.append(&mut b),
            (PropertyData::List(a), PropertyData::List(b)) => append_list(a, b),
            _ => debug_assert!(false, "runs of one element have one shape"),
        }
    }
}

fn append_list(a: &mut ListColumn, mut b: ListColumn) {
    let lengths = match (&a.lengths, &b.lengths) {
        _ if a.rows == 0 => b.lengths.clone(),
        (ListLengths::Fixed(n), ListLengths::Fixed(m)) if n == m => ListLengths::Fixed(*n),
        _ => {
            let mut o = a.offsets();
            let base = a.values.len() as u64;
            o.extend(b.offsets()[1..].iter().map(|x| x + base));
            ListLengths::Offsets(o)
        }
    };
    a.lengths = lengths;
    a.values.append(&mut b.values);
    a.rows += b.rows;
}
