//! Ascii bodies: one element row per line, values separated by spaces or tabs.
//!
//! Two drivers share one row parser:
//! - the sequential driver is the reference: it accepts every cosmetic quirk
//!   (CR or mixed line endings, blank lines, trailing data) with a warning and
//!   reports every error with its line, byte, element, row and property;
//! - the parallel driver is a fast path for big, clean files. It splits the body
//!   at line starts, counts lines per chunk to learn where each chunk starts in
//!   the element table, and parses the chunks on all cores. Anything unusual
//!   makes it give up, and the sequential driver reads the file instead.

use std::sync::atomic::{AtomicU8, Ordering};

use rayon::prelude::*;

mod direct;

use crate::builder::{PropBuilder, builders, push_float, push_int};
use crate::data::ElementData;
use crate::error::{Error, ErrorKind, Location, WarningKind, Warnings, show_token};
use crate::header::{ElementDef, Header, LineEnd, ParsedHeader, PropertyType};
use crate::read::{Parallel, Progress};
use crate::types::ScalarType;

/// Bodies smaller than this are parsed on one thread.
const PARALLEL_BYTES: usize = 4 << 20;
/// Target chunk size for the parallel driver.
const CHUNK_BYTES: usize = 2 << 20;

/// A row-level failure: what, at which property, at which byte of the line.
struct RowErr {
    kind: ErrorKind,
    prop: usize,
    at: usize,
}

/// The first float of a row that overflowed its type: where, and in which property.
#[derive(Clone, Copy)]
struct Overflow {
    at: usize,
    len: usize,
    prop: usize,
}

/// Splits a line into tokens separated by spaces and tabs.
struct Toks<'a> {
    line: &'a [u8],
    pos: usize,
    start: usize,
}

impl<'a> Toks<'a> {
    fn new(line: &'a [u8]) -> Toks<'a> {
        Toks {
            line,
            pos: 0,
            start: 0,
        }
    }

    #[inline(always)]
    fn next(&mut self) -> Option<&'a [u8]> {
        let l = self.line;
        let mut i = self.pos;
        while i < l.len() && (l[i] == b' ' || l[i] == b'\t') {
            i += 1;
        }
        if i == l.len() {
            self.pos = i;
            return None;
        }
        let s = i;
        while i < l.len() && l[i] != b' ' && l[i] != b'\t' {
            i += 1;
        }
        self.start = s;
        self.pos = i;
        Some(&l[s..i])
    }
}

enum Int {
    Ok(i64),
    Overflow,
    Bad,
}

#[inline(always)]
fn parse_int(tok: &[u8]) -> Int {
    let (neg, digits) = match tok.first() {
        Some(b'-') => (true, &tok[1..]),
        Some(b'+') => (false, &tok[1..]),
        _ => (false, tok),
    };
    if digits.is_empty() {
        return Int::Bad;
    }
    let mut v: i64 = 0;
    let mut overflow = false;
    for &b in digits {
        let d = b.wrapping_sub(b'0');
        if d > 9 {
            return Int::Bad;
        }
        match v.checked_mul(10).and_then(|x| x.checked_add(i64::from(d))) {
            Some(x) => v = x,
            None => overflow = true,
        }
    }
    if overflow {
        Int::Overflow
    } else {
        Int::Ok(if neg { -v } else { v })
    }
}

/// Whether a float token spells infinity itself (so an infinite result is not an overflow).
fn is_inf_literal(tok: &[u8]) -> bool {
    tok.iter().any(|b| b.eq_ignore_ascii_case(&b'i'))
}

#[inline(always)]
fn parse_float(tok: &[u8], ty: ScalarType, overflow: &mut bool) -> Option<f64> {
    let v = if ty == ScalarType::F32 {
        f64::from(fast_float2::parse::<f32, _>(tok).ok()?)
    } else {
        fast_float2::parse::<f64, _>(tok).ok()?
    };
    if v.is_infinite() && !is_inf_literal(tok) {
        *overflow = true;
    }
    Some(v)
}

#[inline(always)]
fn parse_int_typed(tok: &[u8], ty: ScalarType, prop: usize, at: usize) -> Result<i64, RowErr> {
    let (lo, hi) = ty.int_range().unwrap_or((i64::MIN, i64::MAX));
    match parse_int(tok) {
        Int::Ok(v) if v >= lo && v <= hi => Ok(v),
        Int::Ok(_) | Int::Overflow => Err(RowErr {
            kind: ErrorKind::OutOfRange {
                ty,
                found: show_token(tok),
            },
            prop,
            at,
        }),
        Int::Bad => Err(RowErr {
            kind: ErrorKind::BadNumber {
                ty,
                found: show_token(tok),
            },
            prop,
            at,
        }),
    }
}

#[inline(always)]
fn parse_value(
    tok: &[u8],
    ty: ScalarType,
    col: &mut crate::Column,
    prop: usize,
    at: usize,
    overflow: &mut Option<Overflow>,
) -> Result<(), RowErr> {
    if ty.is_float() {
        let mut over = false;
        let v = parse_float(tok, ty, &mut over).ok_or_else(|| RowErr {
            kind: ErrorKind::BadNumber {
                ty,
                found: show_token(tok),
            },
            prop,
            at,
        })?;
        if over && overflow.is_none() {
            *overflow = Some(Overflow {
                at,
                len: tok.len(),
                prop,
            });
        }
        push_float(col, v);
    } else {
        push_int(col, parse_int_typed(tok, ty, prop, at)?);
    }
    Ok(())
}

fn eol(prop: usize, at: usize, expected: String) -> RowErr {
    RowErr {
        kind: ErrorKind::UnexpectedEol { expected },
        prop,
        at,
    }
}

/// Parses one row from a line (without its terminator) into the builders.
fn parse_row(
    line: &[u8],
    def: &ElementDef,
    cols: &mut [PropBuilder],
    overflow: &mut Option<Overflow>,
) -> Result<(), RowErr> {
    let mut t = Toks::new(line);
    for (p, (prop, col)) in def.properties.iter().zip(cols.iter_mut()).enumerate() {
        match (prop.ty, col) {
            (PropertyType::Scalar(ty), PropBuilder::Scalar(c)) => {
                let tok = t
                    .next()
                    .ok_or_else(|| eol(p, line.len(), format!("a {ty} value")))?;
                parse_value(tok, ty, c, p, t.start, overflow)?;
            }
            (PropertyType::List { count, item }, PropBuilder::List(l)) => {
                let tok = t
                    .next()
                    .ok_or_else(|| eol(p, line.len(), format!("a {count} list count")))?;
                let at = t.start;
                let n = if count.is_float() {
                    let mut o = false;
                    let v = parse_float(tok, count, &mut o).ok_or_else(|| RowErr {
                        kind: ErrorKind::BadNumber {
                            ty: count,
                            found: show_token(tok),
                        },
                        prop: p,
                        at,
                    })?;
                    if v < 0.0 || v.fract() != 0.0 || v > u32::MAX as f64 {
                        return Err(RowErr {
                            kind: ErrorKind::BadListCount(show_token(tok)),
                            prop: p,
                            at,
                        });
                    }
                    v as i64
                } else {
                    let v = parse_int_typed(tok, count, p, at)?;
                    if v < 0 {
                        return Err(RowErr {
                            kind: ErrorKind::BadListCount(show_token(tok)),
                            prop: p,
                            at,
                        });
                    }
                    v
                };
                for i in 0..n {
                    let tok = t
                        .next()
                        .ok_or_else(|| eol(p, line.len(), format!("{n} list items, found {i}")))?;
                    parse_value(tok, item, &mut l.values, p, t.start, overflow)?;
                }
                l.end_row(n as usize);
            }
            _ => unreachable!("builders follow the declaration"),
        }
    }
    if let Some(tok) = t.next() {
        let last = def.properties.len().saturating_sub(1);
        return Err(RowErr {
            kind: ErrorKind::ExtraTokens {
                found: show_token(tok),
            },
            prop: last,
            at: t.start,
        });
    }
    Ok(())
}

fn is_blank(line: &[u8]) -> bool {
    line.iter().all(|&b| b == b' ' || b == b'\t')
}

/// Decodes an ascii body. `first_line` is the file line number of the body's first line.
pub(crate) fn decode(
    bytes: &[u8],
    parsed: &ParsedHeader,
    warnings: &mut Warnings,
    progress: &Progress<'_>,
    parallel: Parallel,
) -> Result<Vec<ElementData>, Error> {
    let (body, header) = (parsed.body_offset, &parsed.header);
    // Rows of an element without properties still take a line each; only
    // the sequential driver walks them.
    let empty_rows = header
        .elements
        .iter()
        .any(|e| e.properties.is_empty() && e.count > 0);
    let split = !empty_rows
        && match parallel {
            Parallel::Auto => {
                bytes.len() - body >= PARALLEL_BYTES && rayon::current_num_threads() > 1
            }
            Parallel::Always => true,
            Parallel::Never => false,
        };
    if split
        && let Some(elements) =
            decode_parallel(bytes, body, header, parsed.line_end, progress, parallel)
    {
        // The parallel driver only succeeds on clean bodies; the one warning it can
        // meet is a last row without a line end, reported as the sequential driver does.
        let data = &bytes[body..];
        let tail_start = memchr::memrchr2(b'\n', b'\r', data).map_or(0, |i| i + 1);
        if !data[tail_start..].iter().all(u8::is_ascii_whitespace) {
            let line = parsed.lines + 1 + bytecount::count(data, b'\n') as u64;
            warnings.warn(
                WarningKind::NoFinalNewline,
                Location::line(bytes.len() as u64, line),
            )?;
        }
        return Ok(elements);
    }
    decode_sequential(bytes, parsed, warnings, progress)
}

fn row_location(
    def: &ElementDef,
    offset: usize,
    line: u64,
    row: u64,
    prop: Option<usize>,
) -> Location {
    Location {
        offset: offset as u64,
        line: Some(line),
        element: Some(def.name.clone()),
        row: Some(row),
        property: prop.map(|p| def.properties[p].name.clone()),
    }
}

fn decode_sequential(
    bytes: &[u8],
    parsed: &ParsedHeader,
    warnings: &mut Warnings,
    progress: &Progress<'_>,
) -> Result<Vec<ElementData>, Error> {
    let mut cursor = BodyCursor::new(parsed);
    cursor.advance(bytes, parsed, warnings, progress, usize::MAX)?;
    Ok(cursor.elements)
}

/// The sequential driver's place in an ascii body, so that it can stop
/// after any row and go on later (a caller without threads reads a big
/// body a slice at a time, see [`crate::SteppedRead`]).
pub(crate) struct BodyCursor {
    pos: usize,
    line_no: u64,
    mixed: bool,
    last_end: LineEnd,
    /// The element being read, and its next row.
    element: usize,
    row: usize,
    /// Its builders (made at its first row) and the byte where it began.
    cols: Option<Vec<PropBuilder>>,
    start: usize,
    /// The elements read so far.
    pub(crate) elements: Vec<ElementData>,
    done: bool,
}

impl BodyCursor {
    pub(crate) fn new(parsed: &ParsedHeader) -> BodyCursor {
        BodyCursor {
            pos: parsed.body_offset,
            line_no: parsed.lines,
            mixed: false,
            last_end: LineEnd::Lf,
            element: 0,
            row: 0,
            cols: None,
            start: parsed.body_offset,
            elements: Vec::with_capacity(parsed.header.elements.len()),
            done: false,
        }
    }

    /// Whether the whole body is read.
    pub(crate) fn finished(&self) -> bool {
        self.done
    }

    /// The byte the next row starts at.
    pub(crate) fn pos(&self) -> usize {
        self.pos
    }

    /// Reads rows until the next one would start at or after `until`, or
    /// the body ends (then the trailing data is checked): `true` when the
    /// whole body is read.
    #[allow(clippy::too_many_lines)]
    pub(crate) fn advance(
        &mut self,
        bytes: &[u8],
        parsed: &ParsedHeader,
        warnings: &mut Warnings,
        progress: &Progress<'_>,
        until: usize,
    ) -> Result<bool, Error> {
        let (body, header, header_end) = (parsed.body_offset, &parsed.header, parsed.line_end);
        while let Some(def) = header.elements.get(self.element) {
            if def.properties.is_empty() {
                // Each row is a line with nothing on it: a value there is extra
                // (as plyfile says of the first such row). Every row consumes at
                // least a line end, so a lying count stops at the end of the file.
                while (self.row as u64) < def.count {
                    if self.pos >= until {
                        return Ok(false);
                    }
                    let row = self.row as u64;
                    if self.pos >= bytes.len() {
                        return Err(Error::new(
                            ErrorKind::UnexpectedEof {
                                expected: format!("{} rows, found {row}", def.count),
                            },
                            row_location(def, self.pos, self.line_no + 1, row, None),
                        ));
                    }
                    let (end, next, _) = crate::header::next_line(bytes, self.pos, false);
                    self.line_no += 1;
                    let line = &bytes[self.pos..end];
                    if let Some(at) = line.iter().position(|&b| b != b' ' && b != b'\t') {
                        let len = line[at..]
                            .iter()
                            .position(|&b| b == b' ' || b == b'\t')
                            .unwrap_or(line.len() - at);
                        return Err(Error::new(
                            ErrorKind::ExtraTokens {
                                found: show_token(&line[at..at + len]),
                            },
                            row_location(def, self.pos + at, self.line_no, row, None),
                        ));
                    }
                    self.pos = next;
                    self.row += 1;
                }
                self.elements.push(ElementData {
                    def: def.clone(),
                    properties: Vec::new(),
                });
                self.element += 1;
                self.row = 0;
                continue;
            }
            if self.cols.is_none() {
                let available = (bytes.len() - self.pos) as u64;
                let min_row = 2 * def.properties.len() as u64;
                if def.count.saturating_mul(min_row) > available + 1 {
                    return Err(Error::new(
                        ErrorKind::TooManyRows {
                            rows: def.count,
                            min_row_bytes: min_row,
                            available,
                        },
                        row_location(def, self.pos, self.line_no + 1, 0, None),
                    ));
                }
                self.cols = Some(builders(def, def.count as usize));
                self.start = self.pos;
            }
            let count = def.count as usize;
            let cols = self.cols.as_mut().expect("made above");
            while self.row < count {
                if self.pos >= until {
                    progress.consumed(self.start, self.pos);
                    self.start = self.pos;
                    return Ok(false);
                }
                let row = self.row;
                if self.pos >= bytes.len() {
                    return Err(Error::new(
                        ErrorKind::UnexpectedEof {
                            expected: format!("{} rows, found {row}", def.count),
                        },
                        row_location(def, self.pos, self.line_no + 1, row as u64, None),
                    ));
                }
                let (end, next, le) = crate::header::next_line(bytes, self.pos, false);
                self.line_no += 1;
                let line_no = self.line_no;
                let line = &bytes[self.pos..end];
                let line_start = self.pos;
                self.pos = next;
                self.last_end = le;
                if le != LineEnd::Eof && le != header_end && !self.mixed {
                    self.mixed = true;
                    warnings.warn(
                        WarningKind::MixedLineEndings,
                        Location::line(line_start as u64, line_no),
                    )?;
                }
                if is_blank(line) {
                    warnings.warn(
                        WarningKind::BlankLine,
                        Location::line(line_start as u64, line_no),
                    )?;
                    continue;
                }
                let mut overflow = None;
                parse_row(line, def, cols, &mut overflow).map_err(|e| {
                    let mut l =
                        row_location(def, line_start + e.at, line_no, row as u64, Some(e.prop));
                    l.offset = (line_start + e.at) as u64;
                    Error::new(e.kind, l)
                })?;
                if let Some(o) = overflow {
                    let tok = show_token(&line[o.at..o.at + o.len]);
                    warnings.warn(
                        WarningKind::FloatOverflow(tok),
                        row_location(def, line_start + o.at, line_no, row as u64, Some(o.prop)),
                    )?;
                }
                self.row += 1;
            }
            progress.consumed(self.start, self.pos);
            let cols = self.cols.take().expect("made above");
            let properties = cols.into_iter().map(PropBuilder::finish).collect();
            self.elements.push(ElementData {
                def: def.clone(),
                properties,
            });
            self.element += 1;
            self.row = 0;
        }
        if self.done {
            return Ok(true);
        }
        self.done = true;
        let pos = self.pos;
        let rest = &bytes[pos..];
        let junk = rest.iter().filter(|b| !b.is_ascii_whitespace()).count();
        if junk > 0 {
            warnings.warn(
                WarningKind::TrailingData {
                    bytes: rest.len() as u64,
                },
                Location::line(pos as u64, self.line_no + 1),
            )?;
        } else if self.last_end == LineEnd::Eof && pos > body {
            warnings.warn(
                WarningKind::NoFinalNewline,
                Location::line(bytes.len() as u64, self.line_no),
            )?;
        }
        Ok(true)
    }
}

/// One chunk's result: for each element it touches, the builders of its rows.
type ChunkOut = Vec<(usize, Vec<PropBuilder>)>;

/// How the parallel driver cut the body: chunk byte ranges, lines per chunk,
/// the global row where each chunk starts, and where each element starts.
struct Layout {
    ranges: Vec<(usize, usize)>,
    lines: Vec<u64>,
    line_start: Vec<u64>,
    first_row: Vec<u64>,
}

fn layout(data: &[u8], header: &Header, parallel: Parallel) -> Option<Layout> {
    let threads = rayon::current_num_threads();
    let mut n_chunks = (data.len() / CHUNK_BYTES).clamp(threads, threads * 64);
    if parallel == Parallel::Always {
        // Small test bodies still get several chunk boundaries.
        n_chunks = n_chunks.max(16);
    }
    // Chunk starts at line starts.
    let mut starts = Vec::with_capacity(n_chunks + 1);
    starts.push(0usize);
    for k in 1..n_chunks {
        let target = (data.len() / n_chunks * k).max(*starts.last()?);
        match memchr::memchr(b'\n', &data[target..]) {
            Some(i) if target + i + 1 < data.len() => starts.push(target + i + 1),
            _ => break,
        }
    }
    starts.dedup();
    starts.push(data.len());
    let ranges: Vec<(usize, usize)> = starts.windows(2).map(|w| (w[0], w[1])).collect();
    // Lines per chunk: '\n' count, plus an unterminated last line.
    let lines: Vec<u64> = ranges
        .par_iter()
        .map(|&(a, b)| {
            let c = &data[a..b];
            (bytecount::count(c, b'\n') + usize::from(!c.is_empty() && c[c.len() - 1] != b'\n'))
                as u64
        })
        .collect();
    // Global row index where each element starts (elements with no properties take no lines).
    let mut first_row = Vec::with_capacity(header.elements.len() + 1);
    let mut total = 0u64;
    for e in &header.elements {
        first_row.push(total);
        if !e.properties.is_empty() {
            total = total.checked_add(e.count)?;
        }
    }
    first_row.push(total);
    let mut line_start = Vec::with_capacity(ranges.len());
    let mut acc = 0u64;
    for &n in &lines {
        line_start.push(acc);
        acc += n;
    }
    (acc >= total).then_some(Layout {
        ranges,
        lines,
        line_start,
        first_row,
    })
}

fn decode_parallel(
    bytes: &[u8],
    body: usize,
    header: &Header,
    header_end: LineEnd,
    progress: &Progress<'_>,
    parallel: Parallel,
) -> Option<Vec<ElementData>> {
    let data = &bytes[body..];
    let lay = layout(data, header, parallel)?;
    let release = |a: usize, b: usize| progress.consumed(body + a, body + b);
    let ends = AtomicU8::new(0);
    let elements = direct::decode(data, header, &lay, &release, &ends)
        .or_else(|| decode_with_builders(data, body, header, &lay, progress, &ends))?;
    // Rows whose line ends differ from the header's are a warning, which only the
    // sequential driver reports with its line.
    let expected = match header_end {
        LineEnd::Lf => ENDS_LF,
        LineEnd::CrLf => ENDS_CRLF,
        LineEnd::Cr | LineEnd::Eof => 0,
    };
    let seen = ends.load(Ordering::Relaxed);
    (seen & !expected == 0).then_some(elements)
}

/// The parallel driver for lists whose lengths vary: each chunk builds its own
/// columns, which are then appended in file order.
fn decode_with_builders(
    data: &[u8],
    body: usize,
    header: &Header,
    lay: &Layout,
    progress: &Progress<'_>,
    ends: &AtomicU8,
) -> Option<Vec<ElementData>> {
    let Layout {
        ranges,
        lines,
        line_start,
        first_row,
    } = lay;
    let outs: Vec<Option<ChunkOut>> = ranges
        .par_iter()
        .zip(line_start.par_iter())
        .zip(lines.par_iter())
        .map(|((&(a, b), &g0), &n)| {
            let out = parse_chunk(&data[a..b], g0, n, header, first_row, ends);
            progress.consumed(body + a, body + b);
            out
        })
        .collect();
    // Merge the chunks' builders, element by element, in file order.
    let mut merged: Vec<Option<Vec<PropBuilder>>> = header.elements.iter().map(|_| None).collect();
    for out in outs {
        for (e, cols) in out? {
            match &mut merged[e] {
                None => merged[e] = Some(cols),
                Some(acc) => {
                    for (a, c) in acc.iter_mut().zip(cols) {
                        a.append(c);
                    }
                }
            }
        }
    }
    let elements = header
        .elements
        .iter()
        .zip(merged)
        .map(|(def, cols)| {
            let cols = cols.unwrap_or_else(|| builders(def, 0));
            ElementData {
                def: def.clone(),
                properties: cols.into_iter().map(PropBuilder::finish).collect(),
            }
        })
        .collect::<Vec<_>>();
    // Every element must have exactly its declared rows.
    for e in &elements {
        if e.properties.iter().any(|p| p.rows() as u64 != e.def.count) {
            return None;
        }
    }
    Some(elements)
}

/// Parses the lines of one chunk; `g0` is the global row of its first line.
///
/// Rows are parsed in place, straight from the chunk's bytes: no line split,
/// no token slices. Any deviation from a clean row (a blank line, a lone CR, an
/// extra value, a bad number, a float overflow) returns `None`.
fn parse_chunk(
    chunk: &[u8],
    g0: u64,
    n_lines: u64,
    header: &Header,
    first_row: &[u64],
    ends: &AtomicU8,
) -> Option<ChunkOut> {
    let total = *first_row.last()?;
    let mut out: ChunkOut = Vec::new();
    let mut e = first_row.partition_point(|&r| r <= g0).saturating_sub(1);
    let mut c = Cursor {
        b: chunk,
        pos: 0,
        ends: 0,
    };
    let mut g = g0;
    while c.pos < chunk.len() {
        if g >= total {
            // Only blank lines may follow the last row.
            return chunk[c.pos..]
                .iter()
                .all(u8::is_ascii_whitespace)
                .then_some(out);
        }
        while first_row[e + 1] <= g || header.elements[e].properties.is_empty() {
            e += 1;
        }
        let def = &header.elements[e];
        let run_end = first_row[e + 1].min(g0 + n_lines);
        let mut cols = builders(def, (run_end - g) as usize);
        while g < run_end && c.pos < chunk.len() {
            fast_row(&mut c, def, &mut cols)?;
            g += 1;
        }
        out.push((e, cols));
    }
    ends.fetch_or(c.ends, Ordering::Relaxed);
    chunk[c.pos..]
        .iter()
        .all(u8::is_ascii_whitespace)
        .then_some(out)
}

/// A position in a chunk of clean ascii rows.
pub(super) struct Cursor<'a> {
    pub(super) b: &'a [u8],
    pub(super) pos: usize,
    /// Line ends seen: [`ENDS_LF`] and/or [`ENDS_CRLF`].
    pub(super) ends: u8,
}

/// A row ended in a bare LF.
pub(super) const ENDS_LF: u8 = 1;
/// A row ended in CR LF.
pub(super) const ENDS_CRLF: u8 = 2;

impl Cursor<'_> {
    #[inline(always)]
    fn skip_blanks(&mut self) {
        while self.pos < self.b.len() && (self.b[self.pos] == b' ' || self.b[self.pos] == b'\t') {
            self.pos += 1;
        }
    }

    /// Whether a value ends here (a separator, a line end, or the end of the chunk).
    #[inline(always)]
    fn at_value_end(&self) -> bool {
        self.b
            .get(self.pos)
            .is_none_or(|&x| matches!(x, b' ' | b'\t' | b'\n' | b'\r'))
    }

    #[inline(always)]
    pub(super) fn int(&mut self, lo: i64, hi: i64) -> Option<i64> {
        self.skip_blanks();
        let b = self.b;
        let mut i = self.pos;
        let neg = b.get(i) == Some(&b'-');
        if neg || b.get(i) == Some(&b'+') {
            i += 1;
        }
        let start = i;
        let mut v: i64 = 0;
        while i < b.len() && b[i].is_ascii_digit() && i - start < 18 {
            v = v * 10 + i64::from(b[i] - b'0');
            i += 1;
        }
        if i == start {
            return None;
        }
        self.pos = i;
        if !self.at_value_end() {
            return None;
        }
        let v = if neg { -v } else { v };
        (v >= lo && v <= hi).then_some(v)
    }

    #[inline(always)]
    pub(super) fn float(&mut self, ty: ScalarType) -> Option<f64> {
        self.skip_blanks();
        let rest = &self.b[self.pos..];
        let (v, n) = if ty == ScalarType::F32 {
            let (v, n) = fast_float2::parse_partial::<f32, _>(rest).ok()?;
            (f64::from(v), n)
        } else {
            fast_float2::parse_partial::<f64, _>(rest).ok()?
        };
        if n == 0 || !v.is_finite() {
            return None;
        }
        self.pos += n;
        self.at_value_end().then_some(v)
    }

    #[inline(always)]
    fn value(&mut self, ty: ScalarType, col: &mut crate::Column) -> Option<()> {
        if ty.is_float() {
            push_float(col, self.float(ty)?);
        } else {
            let (lo, hi) = ty.int_range()?;
            push_int(col, self.int(lo, hi)?);
        }
        Some(())
    }

    /// Consumes the end of a row: blanks, an optional CR, then LF or the end of the chunk.
    #[inline(always)]
    pub(super) fn end_row(&mut self) -> Option<()> {
        self.skip_blanks();
        let cr = self.b.get(self.pos) == Some(&b'\r');
        if cr {
            self.pos += 1;
        }
        match self.b.get(self.pos) {
            None => Some(()),
            Some(b'\n') => {
                self.pos += 1;
                self.ends |= if cr { ENDS_CRLF } else { ENDS_LF };
                Some(())
            }
            Some(_) => None,
        }
    }
}

#[inline(always)]
pub(super) fn fast_row(
    c: &mut Cursor<'_>,
    def: &ElementDef,
    cols: &mut [PropBuilder],
) -> Option<()> {
    for (prop, col) in def.properties.iter().zip(cols.iter_mut()) {
        match (prop.ty, col) {
            (PropertyType::Scalar(ty), PropBuilder::Scalar(col)) => c.value(ty, col)?,
            (PropertyType::List { count, item }, PropBuilder::List(l)) => {
                let n = if count.is_float() {
                    let v = c.float(count)?;
                    if v < 0.0 || v.fract() != 0.0 || v > f64::from(u32::MAX) {
                        return None;
                    }
                    v as i64
                } else {
                    let (_, hi) = count.int_range()?;
                    c.int(0, hi)?
                };
                for _ in 0..n {
                    c.value(item, &mut l.values)?;
                }
                l.end_row(n as usize);
            }
            _ => return None,
        }
    }
    c.end_row()
}
