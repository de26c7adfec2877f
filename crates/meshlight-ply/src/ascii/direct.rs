//! The fastest parallel strategy: every column is allocated once, at its final
//! size, and each chunk writes its rows straight into its own slice of it.
//!
//! This needs every row's position in the output to be known before parsing:
//! scalar columns always qualify, and lists qualify when every row has as many
//! items as the element's first row (all-triangle faces). Any row that differs
//! makes the strategy give up, and the caller tries the next one.

use rayon::prelude::*;

use std::sync::atomic::{AtomicU8, Ordering};

use super::{Cursor, Layout, fast_row};
use crate::builder::{PropBuilder, builders};
use crate::data::{Column, ElementData, ListColumn, ListLengths, PropertyData};
use crate::header::{ElementDef, Header, PropertyType};
use crate::types::ScalarType;
use crate::with_scalar_type;

/// A mutable window into one column.
enum SliceMut<'a> {
    I8(&'a mut [i8]),
    U8(&'a mut [u8]),
    I16(&'a mut [i16]),
    U16(&'a mut [u16]),
    I32(&'a mut [i32]),
    U32(&'a mut [u32]),
    F32(&'a mut [f32]),
    F64(&'a mut [f64]),
}

macro_rules! each_slice {
    ($s:expr, $v:ident => $body:expr, $wrap:ident) => {
        match $s {
            SliceMut::I8($v) => $wrap!(I8, $body),
            SliceMut::U8($v) => $wrap!(U8, $body),
            SliceMut::I16($v) => $wrap!(I16, $body),
            SliceMut::U16($v) => $wrap!(U16, $body),
            SliceMut::I32($v) => $wrap!(I32, $body),
            SliceMut::U32($v) => $wrap!(U32, $body),
            SliceMut::F32($v) => $wrap!(F32, $body),
            SliceMut::F64($v) => $wrap!(F64, $body),
        }
    };
}

macro_rules! pair {
    ($var:ident, $body:expr) => {{
        let (a, b) = $body;
        (SliceMut::$var(a), SliceMut::$var(b))
    }};
}

impl<'a> SliceMut<'a> {
    fn of(c: &'a mut Column) -> SliceMut<'a> {
        match c {
            Column::I8(v) => SliceMut::I8(v),
            Column::U8(v) => SliceMut::U8(v),
            Column::I16(v) => SliceMut::I16(v),
            Column::U16(v) => SliceMut::U16(v),
            Column::I32(v) => SliceMut::I32(v),
            Column::U32(v) => SliceMut::U32(v),
            Column::F32(v) => SliceMut::F32(v),
            Column::F64(v) => SliceMut::F64(v),
        }
    }

    fn split(self, n: usize) -> (SliceMut<'a>, SliceMut<'a>) {
        each_slice!(self, v => v.split_at_mut(n), pair)
    }

    /// Parses one value of `ty` (the slice's own type) into slot `i`.
    #[inline(always)]
    fn put(&mut self, i: usize, ty: ScalarType, c: &mut Cursor<'_>) -> Option<()> {
        let (lo, hi) = ty.int_range().unwrap_or((0, 0));
        match self {
            SliceMut::I8(s) => s[i] = c.int(lo, hi)? as i8,
            SliceMut::U8(s) => s[i] = c.int(lo, hi)? as u8,
            SliceMut::I16(s) => s[i] = c.int(lo, hi)? as i16,
            SliceMut::U16(s) => s[i] = c.int(lo, hi)? as u16,
            SliceMut::I32(s) => s[i] = c.int(lo, hi)? as i32,
            SliceMut::U32(s) => s[i] = c.int(lo, hi)? as u32,
            SliceMut::F32(s) => s[i] = c.float(ScalarType::F32)? as f32,
            SliceMut::F64(s) => s[i] = c.float(ScalarType::F64)?,
        }
        Some(())
    }
}

/// The rows of one element that fall in one chunk, and their output windows.
struct Segment<'a> {
    element: usize,
    rows: usize,
    cols: Vec<SliceMut<'a>>,
}

/// Byte offset of global row `g` (a line start).
fn row_offset(data: &[u8], lay: &Layout, g: u64) -> Option<usize> {
    let k = lay.line_start.partition_point(|&s| s <= g).checked_sub(1)?;
    let (mut pos, end) = lay.ranges[k];
    for _ in 0..g - lay.line_start[k] {
        pos += memchr::memchr(b'\n', &data[pos..end])? + 1;
    }
    Some(pos)
}

/// Items per row of each property (1 for scalars), read from the element's first row.
fn widths(data: &[u8], lay: &Layout, e: usize, def: &ElementDef) -> Option<Vec<usize>> {
    let has_list = def
        .properties
        .iter()
        .any(|p| matches!(p.ty, PropertyType::List { .. }));
    if !has_list || def.count == 0 {
        // Scalars take one slot per row; lists of an empty element are `Fixed(0)`, as elsewhere.
        let w = |p: &crate::PropertyDef| {
            usize::from(matches!(p.ty, PropertyType::Scalar(_)) || def.count > 0)
        };
        return Some(def.properties.iter().map(w).collect());
    }
    let mut c = Cursor {
        b: data,
        pos: row_offset(data, lay, lay.first_row[e])?,
        ends: 0,
    };
    let mut tmp = builders(def, 1);
    fast_row(&mut c, def, &mut tmp)?;
    Some(
        tmp.iter()
            .map(|b| match b {
                PropBuilder::Scalar(_) => 1,
                PropBuilder::List(l) => l.values.len(),
            })
            .collect(),
    )
}

/// `release` is told each chunk's byte range once it is parsed.
pub(super) fn decode(
    data: &[u8],
    header: &Header,
    lay: &Layout,
    release: &(dyn Fn(usize, usize) + Sync),
    ends: &AtomicU8,
) -> Option<Vec<ElementData>> {
    let widths: Vec<Vec<usize>> = header
        .elements
        .iter()
        .enumerate()
        .map(|(e, def)| widths(data, lay, e, def))
        .collect::<Option<_>>()?;
    // Every value takes at least two bytes (a digit and a separator), so sizes
    // guessed from the first row's list widths that the body cannot hold are a
    // lie (one long first row): leave those to the growing strategy.
    let values: u128 = header
        .elements
        .iter()
        .zip(&widths)
        .map(|(def, w)| u128::from(def.count) * w.iter().map(|&x| x as u128 + 1).sum::<u128>())
        .sum();
    if values * 2 > data.len() as u128 + 2 {
        return None;
    }
    // Every column at its final size.
    let mut columns: Vec<Vec<Column>> = header
        .elements
        .iter()
        .zip(&widths)
        .map(|(def, w)| {
            def.properties
                .iter()
                .zip(w)
                .map(|(p, &w)| {
                    let ty = match p.ty {
                        PropertyType::Scalar(t) | PropertyType::List { item: t, .. } => t,
                    };
                    let n = def.count as usize * w;
                    with_scalar_type!(ty, T => <T as crate::ColumnVec>::into_column(vec![T::default(); n]))
                })
                .collect()
        })
        .collect();
    // Cut every column into per-chunk windows.
    let n_chunks = lay.ranges.len();
    let mut per_chunk: Vec<Vec<Segment<'_>>> = (0..n_chunks).map(|_| Vec::new()).collect();
    for (e, cols) in columns.iter_mut().enumerate() {
        let (r0, r1) = (lay.first_row[e], lay.first_row[e + 1]);
        if header.elements[e].properties.is_empty() || r0 == r1 {
            continue;
        }
        let overlaps: Vec<(usize, usize)> = (0..n_chunks)
            .filter_map(|k| {
                let a = lay.line_start[k].max(r0);
                let b = (lay.line_start[k] + lay.lines[k]).min(r1);
                (a < b).then(|| (k, (b - a) as usize))
            })
            .collect();
        let mut pieces: Vec<Vec<SliceMut<'_>>> = overlaps.iter().map(|_| Vec::new()).collect();
        for (col, &w) in cols.iter_mut().zip(&widths[e]) {
            let mut rest = SliceMut::of(col);
            for (j, &(_, rows)) in overlaps.iter().enumerate() {
                let (mine, tail) = rest.split(rows * w);
                pieces[j].push(mine);
                rest = tail;
            }
        }
        for ((k, rows), cols) in overlaps.into_iter().zip(pieces) {
            per_chunk[k].push(Segment {
                element: e,
                rows,
                cols,
            });
        }
    }
    let ok = per_chunk
        .into_par_iter()
        .zip(lay.ranges.par_iter())
        .all(|(mut segments, &(a, b))| {
            let ok = parse_segments(&data[a..b], header, &widths, &mut segments, ends).is_some();
            release(a, b);
            ok
        });
    if !ok {
        return None;
    }
    Some(
        header
            .elements
            .iter()
            .zip(columns)
            .zip(&widths)
            .map(|((def, cols), w)| {
                let properties = def
                    .properties
                    .iter()
                    .zip(cols)
                    .zip(w)
                    .map(|((p, values), &w)| match p.ty {
                        PropertyType::Scalar(_) => PropertyData::Scalar(values),
                        PropertyType::List { .. } => PropertyData::List(ListColumn {
                            lengths: ListLengths::Fixed(w),
                            values,
                            rows: def.count as usize,
                        }),
                    })
                    .collect();
                ElementData {
                    def: def.clone(),
                    properties,
                }
            })
            .collect(),
    )
}

fn parse_segments(
    chunk: &[u8],
    header: &Header,
    widths: &[Vec<usize>],
    segments: &mut [Segment<'_>],
    ends: &AtomicU8,
) -> Option<()> {
    let mut c = Cursor {
        b: chunk,
        pos: 0,
        ends: 0,
    };
    for seg in segments.iter_mut() {
        let def = &header.elements[seg.element];
        let w = &widths[seg.element];
        for row in 0..seg.rows {
            for (p, (prop, col)) in def.properties.iter().zip(seg.cols.iter_mut()).enumerate() {
                match prop.ty {
                    PropertyType::Scalar(ty) => col.put(row, ty, &mut c)?,
                    PropertyType::List { count, item } => {
                        let n = if count.is_float() {
                            let v = c.float(count)?;
                            if v.fract() != 0.0 || v < 0.0 {
                                return None;
                            }
                            v as usize
                        } else {
                            let (_, hi) = count.int_range()?;
                            c.int(0, hi)? as usize
                        };
                        if n != w[p] {
                            return None;
                        }
                        for j in 0..n {
                            col.put(row * n + j, item, &mut c)?;
                        }
                    }
                }
            }
            c.end_row()?;
        }
    }
    ends.fetch_or(c.ends, Ordering::Relaxed);
    // Only blank lines may follow the last row.
    chunk[c.pos..]
        .iter()
        .all(u8::is_ascii_whitespace)
        .then_some(())
}
