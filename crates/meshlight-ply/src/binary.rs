//! Binary bodies, in either byte order on any host.
//!
//! Each element picks its strategy once:
//! 1. every property a scalar: fixed-stride rows, one strided (or `memcpy`)
//!    pass per column, split over threads for big elements;
//! 2. lists whose counts are the same in every row (all-triangle faces):
//!    verified in parallel by comparing the count bytes, then decoded as in 1;
//! 3. anything else: one sequential walk over the rows.

use rayon::prelude::*;

use crate::builder::{PropBuilder, builders};
use crate::data::{Column, ColumnVec, ElementData, ListColumn, ListLengths, PropertyData, Scalar};
use crate::error::{Error, ErrorKind, Location};
use crate::header::{ElementDef, PropertyType};
use crate::read::{Parallel, Progress};
use crate::types::ScalarType;
use crate::{with_column, with_scalar_type};

/// Rows per parallel task.
const ROWS_PER_TASK: usize = 1 << 16;
/// Below this many bytes an element is decoded on one thread.
const PARALLEL_BYTES: usize = 1 << 20;

#[derive(Clone, Copy)]
pub(crate) struct Ctx<'a> {
    pub(crate) bytes: &'a [u8],
    pub(crate) big_endian: bool,
    pub(crate) progress: &'a Progress<'a>,
    pub(crate) parallel: Parallel,
}

impl Ctx<'_> {
    /// Whether a block of `len` bytes is split over threads.
    fn split(&self, len: usize) -> bool {
        match self.parallel {
            Parallel::Auto => len >= PARALLEL_BYTES,
            Parallel::Always => true,
            Parallel::Never => false,
        }
    }
}

#[inline(always)]
fn load<T: Scalar>(b: &[u8], big_endian: bool) -> T {
    if big_endian {
        T::from_be(b)
    } else {
        T::from_le(b)
    }
}

fn loc(def: &ElementDef, offset: usize, row: u64, prop: Option<usize>) -> Location {
    Location {
        offset: offset as u64,
        line: None,
        element: Some(def.name.clone()),
        row: Some(row),
        property: prop.map(|p| def.properties[p].name.clone()),
    }
}

/// Decodes one element starting at `pos`; returns its data and the end offset.
pub(crate) fn decode_element(
    ctx: Ctx<'_>,
    def: &ElementDef,
    pos: usize,
) -> Result<(ElementData, usize), Error> {
    let available = (ctx.bytes.len() - pos) as u64;
    let min_row = def.min_binary_row_size();
    if def.properties.is_empty() {
        // Rows of zero properties take no bytes.
        return Ok((
            ElementData {
                def: def.clone(),
                properties: Vec::new(),
            },
            pos,
        ));
    }
    let too_many = || too_many_rows(def, pos, min_row, available);
    // Fail before allocating anything when the rows cannot fit in the file;
    // fixed-size rows report the exact row and property where the data ends.
    if def.count.saturating_mul(min_row) > available && def.fixed_row_size().is_none() {
        return Err(too_many());
    }
    let count = usize::try_from(def.count).map_err(|_| too_many())?;
    if let Some(stride) = def.fixed_row_size() {
        let widths = vec![1usize; def.properties.len()];
        let decoded = decode_fixed(ctx, def, pos, count, stride, &widths, None)?;
        // Without a row check the fixed-stride decoder cannot give up.
        return decoded.ok_or_else(|| {
            Error::new(
                ErrorKind::Internal("fixed-stride decoding gave up".into()),
                loc(def, pos, 0, None),
            )
        });
    }
    if let Some(UniformLayout {
        stride,
        widths,
        count_spans: spans,
    }) = uniform_layout(ctx, def, pos, count)
    {
        // Every row must carry row 0's count bytes; compare them raw.
        let first = &ctx.bytes[pos..pos + stride];
        let decoded = if let [(o, 1)] = spans[..] {
            // One one-byte count (`list uchar ...`, the usual face): compare one byte per row.
            let b = first[o];
            let same = move |rows: &[u8]| rows.chunks_exact(stride).all(|r| r[o] == b);
            decode_fixed(ctx, def, pos, count, stride, &widths, Some(&same))?
        } else {
            let same = |rows: &[u8]| {
                rows.chunks_exact(stride).all(|r| {
                    spans.iter().all(|&(o, n)| {
                        r[o..o + n]
                            .iter()
                            .zip(&first[o..o + n])
                            .all(|(a, b)| a == b)
                    })
                })
            };
            decode_fixed(ctx, def, pos, count, stride, &widths, Some(&same))?
        };
        if let Some(decoded) = decoded {
            return Ok(decoded);
        }
    }
    decode_general(ctx, def, pos, count)
}

fn too_many_rows(def: &ElementDef, pos: usize, min_row: u64, available: u64) -> Error {
    Error::new(
        ErrorKind::TooManyRows {
            rows: def.count,
            min_row_bytes: min_row,
            available,
        },
        loc(def, pos, 0, None),
    )
}

/// What [`decode_element`] checks of a whole element before decoding any of
/// it (that its rows can fit in what is left of the file), for a caller
/// that then decodes it a slice of rows at a time.
pub(crate) fn check_element(ctx: Ctx<'_>, def: &ElementDef, pos: usize) -> Result<(), Error> {
    let available = (ctx.bytes.len() - pos) as u64;
    let min_row = def.min_binary_row_size();
    if def.properties.is_empty() {
        return Ok(());
    }
    let count =
        usize::try_from(def.count).map_err(|_| too_many_rows(def, pos, min_row, available))?;
    match def.fixed_row_size() {
        Some(stride) => {
            let widths = vec![1usize; def.properties.len()];
            check_fixed_len(ctx, def, pos, count, stride, &widths).map(|_| ())
        }
        None if def.count.saturating_mul(min_row) > available => {
            Err(too_many_rows(def, pos, min_row, available))
        }
        None => Ok(()),
    }
}

/// The indices of `x`, `y` and `z` when the rows are fixed-size and all three are `float`.
pub(crate) fn xyz_f32(def: &ElementDef) -> Option<[usize; 3]> {
    def.fixed_row_size()?;
    let xyz = ["x", "y", "z"].map(|n| def.property_index(n));
    let xyz = [xyz[0]?, xyz[1]?, xyz[2]?];
    xyz.iter()
        .all(|&i| def.properties[i].ty == PropertyType::Scalar(ScalarType::F32))
        .then_some(xyz)
}

/// Decodes a fixed-size element, with x, y and z (see [`xyz_f32`]) going straight
/// into triples in one pass; their columns are left empty.
pub(crate) fn decode_with_positions(
    ctx: Ctx<'_>,
    def: &ElementDef,
    pos: usize,
    xyz: [usize; 3],
) -> Result<(ElementData, Vec<[f32; 3]>, usize), Error> {
    let count = usize::try_from(def.count).unwrap_or(usize::MAX);
    let stride = def.fixed_row_size().unwrap_or(0);
    let widths = vec![1usize; def.properties.len()];
    let end = check_fixed_len(ctx, def, pos, count, stride, &widths)?;
    let block = &ctx.bytes[pos..end];
    let mut offsets = Vec::with_capacity(def.properties.len());
    let mut off = 0;
    for p in &def.properties {
        offsets.push(off);
        off += def_size(p.ty);
    }
    let at = xyz.map(|i| offsets[i]);
    let be = ctx.big_endian;
    let fill = |dst: &mut [[f32; 3]], src: &[u8]| {
        for (d, row) in dst.iter_mut().zip(src.chunks_exact(stride)) {
            // One by one: `at.map(...)` compiled to a call per row that
            // built the triple on the stack and copied it out.
            let get = |o: usize| load::<f32>(&row[o..o + 4], be);
            *d = [get(at[0]), get(at[1]), get(at[2])];
        }
    };
    let mut positions = vec![[0f32; 3]; count];
    if ctx.split(block.len()) {
        positions
            .par_chunks_mut(ROWS_PER_TASK)
            .zip(block.par_chunks(ROWS_PER_TASK * stride))
            .for_each(|(d, s)| fill(d, s));
    } else {
        fill(&mut positions, block);
    }
    let mut properties = Vec::with_capacity(def.properties.len());
    for (p, prop) in def.properties.iter().enumerate() {
        let PropertyType::Scalar(t) = prop.ty else {
            unreachable!("fixed-size rows have only scalars")
        };
        if xyz.contains(&p) {
            properties.push(PropertyData::Scalar(Column::F32(Vec::new())));
            continue;
        }
        let hooks = Hooks {
            verify: None,
            release: None,
        };
        let col = with_scalar_type!(t, T =>
            strided::<T>(block, stride, offsets[p], 1, count, ctx, hooks).map(T::into_column));
        properties.push(PropertyData::Scalar(col.unwrap_or(Column::F32(Vec::new()))));
    }
    ctx.progress.consumed(pos, end);
    Ok((
        ElementData {
            def: def.clone(),
            properties,
        },
        positions,
        end,
    ))
}

fn def_size(ty: PropertyType) -> usize {
    match ty {
        PropertyType::Scalar(t) | PropertyType::List { count: t, .. } => t.size(),
    }
}

/// Where the element's rows would end if every row had `stride` bytes, or the truncation error.
fn check_fixed_len(
    ctx: Ctx<'_>,
    def: &ElementDef,
    pos: usize,
    count: usize,
    stride: usize,
    widths: &[usize],
) -> Result<usize, Error> {
    let need = count.checked_mul(stride);
    let available = ctx.bytes.len() - pos;
    match need {
        Some(n) if n <= available => Ok(pos + n),
        _ => {
            let row = available / stride;
            let mut into = available % stride;
            let mut prop = 0;
            for (i, p) in def.properties.iter().enumerate() {
                let size = match p.ty {
                    PropertyType::Scalar(t) => t.size(),
                    PropertyType::List { count, item } => count.size() + widths[i] * item.size(),
                };
                if into < size {
                    prop = i;
                    break;
                }
                into -= size;
            }
            Err(Error::new(
                ErrorKind::UnexpectedEof {
                    expected: format!("{} rows of {} bytes, the file holds {}", count, stride, row),
                },
                loc(def, ctx.bytes.len(), row as u64, Some(prop)),
            ))
        }
    }
}

/// Checks a chunk of whole rows; `false` stops the strategy.
type RowCheck<'a> = &'a (dyn Fn(&[u8]) -> bool + Sync);

/// Per-pass hooks for [`strided`]: verify each chunk of rows before it is
/// decoded, and hand each decoded chunk's bytes back to the file's owner.
#[derive(Clone, Copy)]
struct Hooks<'a> {
    verify: Option<RowCheck<'a>>,
    /// The progress sink and the block's offset in the file, when this pass is the last one over it.
    release: Option<(&'a Progress<'a>, usize)>,
}

/// Fixed-stride rows: scalars (width 1) and lists with `widths[p]` items in every row.
/// With `verify`, the first pass checks every row; `None` means a row differed.
fn decode_fixed(
    ctx: Ctx<'_>,
    def: &ElementDef,
    pos: usize,
    count: usize,
    stride: usize,
    widths: &[usize],
    verify: Option<RowCheck<'_>>,
) -> Result<Option<(ElementData, usize)>, Error> {
    let end = check_fixed_len(ctx, def, pos, count, stride, widths)?;
    let block = &ctx.bytes[pos..end];
    let mut offset = 0usize;
    let mut properties = Vec::with_capacity(def.properties.len());
    let last = def.properties.len() - 1;
    for (p, prop) in def.properties.iter().enumerate() {
        let hooks = Hooks {
            verify: if p == 0 { verify } else { None },
            release: (p == last).then_some((ctx.progress, pos)),
        };
        let (ty, w) = match prop.ty {
            PropertyType::Scalar(t) => (t, 1),
            PropertyType::List { count: ct, item } => {
                offset += ct.size();
                (item, widths[p])
            }
        };
        let Some(values) = with_scalar_type!(ty, T =>
            strided::<T>(block, stride, offset, w, count, ctx, hooks).map(T::into_column))
        else {
            return Ok(None);
        };
        offset += w * ty.size();
        properties.push(match prop.ty {
            PropertyType::Scalar(_) => PropertyData::Scalar(values),
            PropertyType::List { .. } => PropertyData::List(ListColumn {
                lengths: ListLengths::Fixed(w),
                values,
                rows: count,
            }),
        });
    }
    Ok(Some((
        ElementData {
            def: def.clone(),
            properties,
        },
        end,
    )))
}

/// Decodes `width` values from each `stride`-byte row of `src` (at byte
/// `offset`) into `dst`, row after row, by `conv`.
#[inline(always)]
fn fill_rows<T: Scalar>(
    dst: &mut [T],
    src: &[u8],
    stride: usize,
    offset: usize,
    width: usize,
    conv: impl Fn(&[u8]) -> T + Copy,
) {
    // Inlined with each common width as a constant, so that each row's
    // cells are a slice of known length; any other width as it comes.
    #[inline(always)]
    fn rows<T: Scalar>(
        dst: &mut [T],
        src: &[u8],
        stride: usize,
        offset: usize,
        width: usize,
        conv: impl Fn(&[u8]) -> T,
    ) {
        for (d, row) in dst.chunks_exact_mut(width).zip(src.chunks_exact(stride)) {
            let cells = &row[offset..offset + width * T::SIZE];
            for (x, b) in d.iter_mut().zip(cells.chunks_exact(T::SIZE)) {
                *x = conv(b);
            }
        }
    }
    match width {
        // Nothing to decode: every row's list is empty.
        0 => {}
        1 => rows(dst, src, stride, offset, 1, conv),
        2 => rows(dst, src, stride, offset, 2, conv),
        3 => rows(dst, src, stride, offset, 3, conv),
        4 => rows(dst, src, stride, offset, 4, conv),
        _ => rows(dst, src, stride, offset, width, conv),
    }
}

/// Decodes `width` consecutive values at byte `offset` of every `stride`-byte row.
fn strided<T: Scalar>(
    block: &[u8],
    stride: usize,
    offset: usize,
    width: usize,
    rows: usize,
    ctx: Ctx<'_>,
    hooks: Hooks<'_>,
) -> Option<Vec<T>> {
    let big_endian = ctx.big_endian;
    let mut out = vec![T::default(); rows * width];
    let release = |start: usize, len: usize| {
        if let Some((progress, base)) = hooks.release {
            progress.consumed(base + start, base + start + len);
        }
    };
    let host_order = big_endian == cfg!(target_endian = "big");
    if hooks.verify.is_none() && host_order && stride == T::SIZE * width {
        // The rows are exactly this column: one copy.
        bytemuck::cast_slice_mut::<T, u8>(&mut out).copy_from_slice(block);
        release(0, block.len());
        return Some(out);
    }
    // The byte order and the common widths are chosen once, outside the
    // rows: each row's cells are then one slice of known length.
    let fill = |dst: &mut [T], src: &[u8]| {
        if big_endian {
            fill_rows(dst, src, stride, offset, width, T::from_be);
        } else {
            fill_rows(dst, src, stride, offset, width, T::from_le);
        }
    };
    let task = |k: usize, dst: &mut [T], src: &[u8]| -> Option<()> {
        if let Some(v) = hooks.verify
            && !v(src)
        {
            return None;
        }
        fill(dst, src);
        release(k * ROWS_PER_TASK * stride, src.len());
        Some(())
    };
    if rows == 0 {
        return Some(out);
    }
    if width == 0 {
        // Empty lists in every row: nothing to decode, but every row is still checked.
        let check = |(k, src): (usize, &[u8])| task(k, &mut [], src);
        return if ctx.split(block.len()) {
            block
                .par_chunks(ROWS_PER_TASK * stride)
                .enumerate()
                .try_for_each(check)
                .map(|()| out)
        } else {
            block
                .chunks(ROWS_PER_TASK * stride)
                .enumerate()
                .try_for_each(check)
                .map(|()| out)
        };
    }
    if !ctx.split(block.len()) {
        task(0, &mut out, block)?;
    } else {
        out.par_chunks_mut(ROWS_PER_TASK * width)
            .zip(block.par_chunks(ROWS_PER_TASK * stride))
            .enumerate()
            .try_for_each(|(k, (d, s))| task(k, d, s))?;
    }
    Some(out)
}

/// Reads a list count; `None` when it is negative or not a whole number.
#[inline]
fn read_count(b: &[u8], ty: ScalarType, big_endian: bool) -> Option<i64> {
    with_scalar_type!(ty, T => {
        let v: T = load(&b[..T::SIZE], big_endian);
        v.to_i64().filter(|&n| n >= 0)
    })
}

/// Row layout of an element whose list lengths are the same in every row.
struct UniformLayout {
    stride: usize,
    widths: Vec<usize>,
    /// (offset, size) of each list count within a row.
    count_spans: Vec<(usize, usize)>,
}

/// Row 0's layout, assuming every row's list counts equal row 0's: the stride,
/// the list widths, and the (offset, size) of each count in a row. `None` when
/// row 0 is unreadable or the rows could not all fit at that stride.
fn uniform_layout(
    ctx: Ctx<'_>,
    def: &ElementDef,
    pos: usize,
    count: usize,
) -> Option<UniformLayout> {
    if count == 0 {
        return None;
    }
    let mut widths = Vec::with_capacity(def.properties.len());
    let mut count_spans = Vec::new();
    let mut off = 0usize;
    for p in &def.properties {
        match p.ty {
            PropertyType::Scalar(t) => {
                widths.push(1);
                off += t.size();
            }
            PropertyType::List { count: ct, item } => {
                let b = ctx.bytes.get(pos + off..pos + off + ct.size())?;
                let n = usize::try_from(read_count(b, ct, ctx.big_endian)?).ok()?;
                count_spans.push((off, ct.size()));
                widths.push(n);
                off = off
                    .checked_add(ct.size())?
                    .checked_add(n.checked_mul(item.size())?)?;
            }
        }
    }
    let end = pos.checked_add(count.checked_mul(off)?)?;
    (end <= ctx.bytes.len()).then_some(UniformLayout {
        stride: off,
        widths,
        count_spans,
    })
}

/// The sequential walk for elements whose list lengths vary.
fn decode_general(
    ctx: Ctx<'_>,
    def: &ElementDef,
    start: usize,
    count: usize,
) -> Result<(ElementData, usize), Error> {
    let bytes = ctx.bytes;
    let be = ctx.big_endian;
    let min_row = def.min_binary_row_size().max(1) as usize;
    let cap = count.min((bytes.len() - start) / min_row + 1);
    let mut cols = builders(def, cap);
    let mut pos = start;
    let eof = |row: usize, p: usize, what: String| {
        Error::new(
            ErrorKind::UnexpectedEof { expected: what },
            loc(def, bytes.len(), row as u64, Some(p)),
        )
    };
    for row in 0..count {
        for (p, (prop, col)) in def.properties.iter().zip(cols.iter_mut()).enumerate() {
            match (prop.ty, col) {
                (PropertyType::Scalar(t), PropBuilder::Scalar(c)) => {
                    let b = bytes
                        .get(pos..pos + t.size())
                        .ok_or_else(|| eof(row, p, format!("a {t} value")))?;
                    push_raw(c, b, be);
                    pos += t.size();
                }
                (PropertyType::List { count: ct, item }, PropBuilder::List(l)) => {
                    let b = bytes
                        .get(pos..pos + ct.size())
                        .ok_or_else(|| eof(row, p, format!("a {ct} list count")))?;
                    let n = read_count(b, ct, be).ok_or_else(|| {
                        Error::new(
                            ErrorKind::BadListCount(show_raw(b, ct, be)),
                            loc(def, pos, row as u64, Some(p)),
                        )
                    })?;
                    pos += ct.size();
                    let len = usize::try_from(n)
                        .ok()
                        .and_then(|n| n.checked_mul(item.size()));
                    let items = len
                        .and_then(|len| bytes.get(pos..pos.checked_add(len)?))
                        .ok_or_else(|| eof(row, p, format!("{n} list items of type {item}")))?;
                    push_items(&mut l.values, items, be);
                    l.end_row(n as usize);
                    pos += items.len();
                }
                _ => unreachable!("builders follow the declaration"),
            }
        }
    }
    ctx.progress.consumed(start, pos);
    let properties = cols.into_iter().map(PropBuilder::finish).collect();
    Ok((
        ElementData {
            def: def.clone(),
            properties,
        },
        pos,
    ))
}

fn show_raw(b: &[u8], ty: ScalarType, be: bool) -> String {
    with_scalar_type!(ty, T => format!("{:?}", load::<T>(&b[..T::SIZE], be)))
}

#[inline(always)]
fn push_raw(col: &mut Column, b: &[u8], be: bool) {
    with_column!(col, v => v.push(load(b, be)))
}

fn push_items(col: &mut Column, items: &[u8], be: bool) {
    fn go<T: Scalar>(v: &mut Vec<T>, items: &[u8], be: bool) {
        v.extend(items.chunks_exact(T::SIZE).map(|b| load::<T>(b, be)));
    }
    with_column!(col, v => go(v, items, be))
}
