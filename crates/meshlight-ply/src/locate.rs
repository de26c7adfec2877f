//! Where a row is in the file, for errors found after decoding (a face
//! index out of range is seen by the mesh view, which has rows, not bytes).

use crate::data::Scalar;
use crate::error::{Error, ErrorKind, Warnings};
use crate::header::{ElementDef, PropertyType, parse_header};
use crate::types::Format;
use crate::types::ScalarType;
use crate::with_scalar_type;

/// Fills in the byte offset (and, for ascii, the line) of an error that
/// names an element and a row but no place in the file: the value itself
/// when the error is an index out of range in a list, else the row's start.
/// Left as it is when the file cannot be walked to that row.
pub(crate) fn place(bytes: &[u8], mut err: Error) -> Error {
    if err.location.offset != 0 || err.location.line.is_some() {
        return err;
    }
    let (Some(element), Some(row)) = (err.location.element.clone(), err.location.row) else {
        return err;
    };
    let Ok(parsed) = parse_header(bytes, &mut Warnings::new(false)) else {
        return err;
    };
    let header = &parsed.header;
    let Some(e) = header.elements.iter().position(|d| d.name == element) else {
        return err;
    };
    let target = match &err.kind {
        ErrorKind::IndexOutOfRange { index, .. } => err
            .location
            .property
            .as_deref()
            .and_then(|p| header.elements[e].property_index(p))
            .map(|p| (p, *index)),
        _ => None,
    };
    let found = match header.format {
        Format::Ascii => ascii_place(
            bytes,
            parsed.body_offset,
            parsed.lines,
            &header.elements,
            e,
            row,
            target,
        ),
        Format::BinaryLittleEndian | Format::BinaryBigEndian => binary_place(
            bytes,
            parsed.body_offset,
            header.format == Format::BinaryBigEndian,
            &header.elements,
            e,
            row,
            target,
        )
        .map(|o| (o, None)),
    };
    if let Some((offset, line)) = found {
        err.location.offset = offset as u64;
        err.location.line = line;
    }
    err
}

/// Ascii: each row is a line (blank lines between rows are skipped, as the
/// reader skips them), so the row is the line after the rows before it.
fn ascii_place(
    bytes: &[u8],
    body: usize,
    header_lines: u64,
    elements: &[ElementDef],
    e: usize,
    row: u64,
    target: Option<(usize, i64)>,
) -> Option<(usize, Option<u64>)> {
    let before: u64 = elements[..e].iter().map(|d| d.count).sum::<u64>() + row;
    let mut pos = body;
    let mut line = header_lines;
    let mut rows = 0u64;
    loop {
        if pos >= bytes.len() {
            return None;
        }
        let (end, next, _) = crate::header::next_line(bytes, pos, false);
        line += 1;
        let text = &bytes[pos..end];
        let blank = text.iter().all(|&b| b == b' ' || b == b'\t');
        // A property-less element's rows are lines with nothing on them.
        let empty_rows = elements.iter().enumerate().any(|(k, d)| {
            d.properties.is_empty() && {
                let first: u64 = elements[..k].iter().map(|d| d.count).sum();
                (first..first + d.count).contains(&rows)
            }
        });
        if !blank || empty_rows {
            if rows == before {
                let at = target
                    .and_then(|(p, index)| ascii_value(text, &elements[e], p, index))
                    .unwrap_or(0);
                return Some((pos + at, Some(line)));
            }
            rows += 1;
        }
        pos = next;
    }
}

/// The byte within an ascii row of the first item of list property `p`
/// equal to `index`.
fn ascii_value(text: &[u8], def: &ElementDef, p: usize, index: i64) -> Option<usize> {
    let mut toks = Vec::new();
    let mut i = 0;
    while i < text.len() {
        while i < text.len() && matches!(text[i], b' ' | b'\t' | b'\r') {
            i += 1;
        }
        let start = i;
        while i < text.len() && !matches!(text[i], b' ' | b'\t' | b'\r') {
            i += 1;
        }
        if i > start {
            toks.push((start, &text[start..i]));
        }
    }
    let num = |t: &[u8]| std::str::from_utf8(t).ok()?.parse::<f64>().ok();
    let mut k = 0;
    for (q, prop) in def.properties.iter().enumerate() {
        match prop.ty {
            PropertyType::Scalar(_) => k += 1,
            PropertyType::List { .. } => {
                let n = num(toks.get(k)?.1)? as usize;
                if q == p {
                    return toks
                        .get(k + 1..k + 1 + n)?
                        .iter()
                        .find(|(_, t)| num(t) == Some(index as f64))
                        .map(|(at, _)| *at);
                }
                k += 1 + n;
            }
        }
    }
    None
}

/// One binary value as a number.
fn value(b: &[u8], at: usize, ty: ScalarType, big_endian: bool) -> Option<f64> {
    let s = b.get(at..at + ty.size())?;
    Some(with_scalar_type!(ty, T => {
        let v: T = if big_endian {
            <T as Scalar>::from_be(s)
        } else {
            <T as Scalar>::from_le(s)
        };
        v.to_f64()
    }))
}

/// Binary: the rows before it are walked (fixed-size rows at once, rows
/// with lists by their counts).
fn binary_place(
    bytes: &[u8],
    body: usize,
    big_endian: bool,
    elements: &[ElementDef],
    e: usize,
    row: u64,
    target: Option<(usize, i64)>,
) -> Option<usize> {
    let fixed = |d: &ElementDef| -> Option<usize> {
        d.properties
            .iter()
            .map(|p| match p.ty {
                PropertyType::Scalar(t) => Some(t.size()),
                PropertyType::List { .. } => None,
            })
            .sum()
    };
    // One row's size at `at`, and where each property starts in it.
    let row_size = |d: &ElementDef, at: usize| -> Option<(usize, Vec<usize>)> {
        let mut o = at;
        let mut starts = Vec::with_capacity(d.properties.len());
        for p in &d.properties {
            starts.push(o);
            match p.ty {
                PropertyType::Scalar(t) => o += t.size(),
                PropertyType::List { count, item } => {
                    let n = value(bytes, o, count, big_endian)?;
                    if !(n >= 0.0 && n.fract() == 0.0) {
                        return None;
                    }
                    o += count.size() + n as usize * item.size();
                }
            }
        }
        Some((o - at, starts))
    };
    let mut pos = body;
    for (k, d) in elements.iter().enumerate() {
        let rows = if k == e { row } else { d.count };
        match fixed(d) {
            Some(size) => pos = pos.checked_add(size.checked_mul(rows as usize)?)?,
            None => {
                for _ in 0..rows {
                    pos += row_size(d, pos)?.0;
                    if pos > bytes.len() {
                        return None;
                    }
                }
            }
        }
        if k == e {
            break;
        }
    }
    if pos >= bytes.len() {
        return None;
    }
    let Some((p, index)) = target else {
        return Some(pos);
    };
    let def = &elements[e];
    let (_, starts) = row_size(def, pos)?;
    let PropertyType::List { count, item } = def.properties.get(p)?.ty else {
        return Some(pos);
    };
    let at = starts[p];
    let n = value(bytes, at, count, big_endian)? as usize;
    (0..n)
        .map(|i| at + count.size() + i * item.size())
        .find(|&o| value(bytes, o, item, big_endian) == Some(index as f64))
        .or(Some(pos))
}
