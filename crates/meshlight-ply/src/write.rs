//! The writer: any element/property table, in any of the three formats.
//!
//! Binary output is bit-exact with what was read. Ascii output writes floats
//! in their shortest form that reads back to the same value (ryu), so ascii
//! round trips are value-exact.

use std::io::Write;
use std::path::Path;

use crate::data::{ElementData, ListColumn, PlyData, PropertyData, Scalar};
use crate::error::{Error, ErrorKind, Location};
use crate::header::{Header, NotePlace, PropertyType};
use crate::types::{Format, ScalarType};
use crate::{with_column, with_scalar_type};

const FLUSH_BYTES: usize = 1 << 20;

fn invalid(msg: String) -> Error {
    Error::new(ErrorKind::InvalidData(msg), Location::default())
}

fn io_err(e: &std::io::Error) -> Error {
    Error::new(ErrorKind::Io(e.to_string()), Location::default())
}

/// Writes the header text for `header` in `format`.
fn write_header(header: &Header, elements: &[ElementData], format: Format, out: &mut Vec<u8>) {
    let start = out.len();
    write_header_lf(header, elements, format, out);
    // A header read with CR LF line ends is written with them.
    if header.crlf {
        let lf = out.split_off(start);
        for &b in &lf {
            if b == b'\n' {
                out.push(b'\r');
            }
            out.push(b);
        }
    }
}

fn write_header_lf(header: &Header, elements: &[ElementData], format: Format, out: &mut Vec<u8>) {
    out.extend_from_slice(b"ply\n");
    out.extend_from_slice(format!("format {} 1.0\n", format.keyword()).as_bytes());
    // Comments and obj_info go back where the file had them, when the
    // places still describe these elements; otherwise first.
    let places = note_places(header, elements);
    let note = |out: &mut Vec<u8>, n: &NotePlace| {
        let (key, text) = if n.obj_info {
            ("obj_info", &header.obj_info[n.index])
        } else {
            ("comment", &header.comments[n.index])
        };
        out.extend_from_slice(format!("{key} {}\n", single_line(text)).as_bytes());
    };
    let notes_at = |out: &mut Vec<u8>, elements: usize, properties: usize| {
        for n in places
            .iter()
            .filter(|n| n.elements == elements && n.properties == properties)
        {
            note(out, n);
        }
    };
    notes_at(out, 0, 0);
    for (k, e) in elements.iter().enumerate() {
        out.extend_from_slice(format!("element {} {}\n", e.def.name, e.def.count).as_bytes());
        notes_at(out, k + 1, 0);
        for (j, p) in e.def.properties.iter().enumerate() {
            let name = |t: ScalarType, sized: bool| if sized { t.sized_name() } else { t.name() };
            let line = match p.ty {
                PropertyType::Scalar(t) => {
                    format!("property {} {}\n", name(t, p.spelling.item_sized), p.name)
                }
                PropertyType::List { count, item } => format!(
                    "property list {} {} {}\n",
                    name(count, p.spelling.count_sized),
                    name(item, p.spelling.item_sized),
                    p.name
                ),
            };
            out.extend_from_slice(line.as_bytes());
            notes_at(out, k + 1, j + 1);
        }
    }
    out.extend_from_slice(b"end_header\n");
}

/// The header's note places when they name every comment and obj_info
/// line once and fit these elements (obj_info always before the
/// elements); else all of them first, comments then obj_info.
fn note_places(header: &Header, elements: &[ElementData]) -> Vec<NotePlace> {
    let (nc, no) = (header.comments.len(), header.obj_info.len());
    let p = &header.note_places;
    let fits = |n: &NotePlace| {
        n.elements <= elements.len()
            && (n.elements == 0 && n.properties == 0
                || n.elements > 0 && n.properties <= elements[n.elements - 1].def.properties.len())
    };
    let seen = |obj: bool, len: usize| {
        let mut v: Vec<usize> = p
            .iter()
            .filter(|n| n.obj_info == obj)
            .map(|n| n.index)
            .collect();
        v.sort_unstable();
        v == (0..len).collect::<Vec<_>>()
    };
    if p.len() == nc + no && seen(false, nc) && seen(true, no) && p.iter().all(fits) {
        // obj_info belongs before the elements (readers warn otherwise).
        return p
            .iter()
            .map(|n| NotePlace {
                elements: if n.obj_info { 0 } else { n.elements },
                properties: if n.obj_info { 0 } else { n.properties },
                ..*n
            })
            .collect();
    }
    let first = |obj_info: bool, index: usize| NotePlace {
        obj_info,
        index,
        elements: 0,
        properties: 0,
    };
    (0..nc)
        .map(|i| first(false, i))
        .chain((0..no).map(|i| first(true, i)))
        .collect()
}

fn single_line(s: &str) -> String {
    s.replace(['\n', '\r'], " ")
}

fn check_names(data: &PlyData) -> Result<(), Error> {
    let bad = |s: &str| s.is_empty() || s.bytes().any(|b| b.is_ascii_whitespace());
    for e in &data.elements {
        if bad(&e.def.name) {
            return Err(invalid(format!(
                "element name '{}' is empty or has whitespace",
                e.def.name
            )));
        }
        for p in &e.def.properties {
            if bad(&p.name) {
                return Err(invalid(format!(
                    "property name '{}' is empty or has whitespace",
                    p.name
                )));
            }
        }
        e.check().map_err(invalid)?;
    }
    Ok(())
}

/// Writes `data` as a PLY file in `format`.
///
/// # Errors
/// Inconsistent data (a column that does not match its declaration, a list
/// longer than its count type can hold), or an I/O error.
pub fn write<W: Write>(data: &PlyData, format: Format, mut w: W) -> Result<(), Error> {
    check_names(data)?;
    let mut buf = Vec::with_capacity(FLUSH_BYTES + 4096);
    write_header(&data.header, &data.elements, format, &mut buf);
    for e in &data.elements {
        // Rows of an element with no properties take no bytes in binary,
        // and an empty line each in ascii (as the reader reads them).
        let rows = match (e.def.properties.is_empty(), format) {
            (true, Format::Ascii) => {
                if e.def.count > u64::from(u32::MAX) {
                    return Err(invalid(format!(
                        "element '{}' has no properties and {} rows: too many empty lines to write",
                        e.def.name, e.def.count
                    )));
                }
                e.def.count as usize
            }
            (true, _) => 0,
            (false, _) => e.def.count as usize,
        };
        for row in 0..rows {
            match format {
                Format::Ascii => ascii_row(e, row, data.header.crlf, &mut buf)?,
                Format::BinaryLittleEndian => binary_row(e, row, false, &mut buf)?,
                Format::BinaryBigEndian => binary_row(e, row, true, &mut buf)?,
            }
            if buf.len() >= FLUSH_BYTES {
                w.write_all(&buf).map_err(|e| io_err(&e))?;
                buf.clear();
            }
        }
    }
    w.write_all(&buf).map_err(|e| io_err(&e))?;
    w.flush().map_err(|e| io_err(&e))
}

fn count_fits(ty: ScalarType, n: usize) -> bool {
    match ty.int_range() {
        Some((_, hi)) => (n as u64) <= hi as u64,
        None => n <= (1 << 24),
    }
}

fn list_count(def_name: &str, ty: ScalarType, l: &ListColumn, row: usize) -> Result<usize, Error> {
    let n = l.row_len(row);
    if !count_fits(ty, n) {
        return Err(invalid(format!(
            "row {row} of list '{def_name}' has {n} items, more than a {ty} count can hold"
        )));
    }
    Ok(n)
}

fn binary_row(e: &ElementData, row: usize, be: bool, out: &mut Vec<u8>) -> Result<(), Error> {
    fn put<T: Scalar>(v: T, be: bool, out: &mut Vec<u8>) {
        if be { v.put_be(out) } else { v.put_le(out) }
    }
    for (def, data) in e.def.properties.iter().zip(&e.properties) {
        match (def.ty, data) {
            (PropertyType::Scalar(_), PropertyData::Scalar(c)) => {
                with_column!(c, v => put(v[row], be, out))
            }
            (PropertyType::List { count, .. }, PropertyData::List(l)) => {
                let n = list_count(&def.name, count, l, row)?;
                with_scalar_type!(count, T => put(count_value::<T>(n), be, out));
                let r = l.row_range(row);
                with_column!(&l.values, v => for &x in &v[r] { put(x, be, out) });
            }
            _ => {
                return Err(invalid(format!(
                    "property '{}' does not match its type",
                    def.name
                )));
            }
        }
    }
    Ok(())
}

/// `n` (already checked to fit) as a value of the count type.
fn count_value<T: Scalar>(n: usize) -> T {
    let mut bytes = Vec::with_capacity(8);
    match T::TYPE {
        ScalarType::F32 => (n as f32).put_le(&mut bytes),
        ScalarType::F64 => (n as f64).put_le(&mut bytes),
        _ => bytes.extend_from_slice(&(n as u64).to_le_bytes()[..T::SIZE]),
    }
    T::from_le(&bytes[..T::SIZE])
}

trait AsciiValue {
    fn write_ascii(self, out: &mut Vec<u8>);
}

macro_rules! ascii_int {
    ($($t:ty),*) => {$(
        impl AsciiValue for $t {
            #[inline]
            fn write_ascii(self, out: &mut Vec<u8>) {
                out.extend_from_slice(itoa::Buffer::new().format(self).as_bytes());
            }
        }
    )*};
}
ascii_int!(i8, u8, i16, u16, i32, u32);

macro_rules! ascii_float {
    ($($t:ty),*) => {$(
        impl AsciiValue for $t {
            #[inline]
            fn write_ascii(self, out: &mut Vec<u8>) {
                if self.is_finite() {
                    out.extend_from_slice(ryu::Buffer::new().format_finite(self).as_bytes());
                } else if self.is_nan() {
                    out.extend_from_slice(b"nan");
                } else if self > 0.0 {
                    out.extend_from_slice(b"inf");
                } else {
                    out.extend_from_slice(b"-inf");
                }
            }
        }
    )*};
}
ascii_float!(f32, f64);

fn ascii_row(e: &ElementData, row: usize, crlf: bool, out: &mut Vec<u8>) -> Result<(), Error> {
    let mut first = true;
    let mut sep = |out: &mut Vec<u8>| {
        if !first {
            out.push(b' ');
        }
        first = false;
    };
    for (def, data) in e.def.properties.iter().zip(&e.properties) {
        match (def.ty, data) {
            (PropertyType::Scalar(_), PropertyData::Scalar(c)) => {
                sep(out);
                with_column!(c, v => v[row].write_ascii(out));
            }
            (PropertyType::List { count, .. }, PropertyData::List(l)) => {
                let n = list_count(&def.name, count, l, row)?;
                sep(out);
                out.extend_from_slice(itoa::Buffer::new().format(n).as_bytes());
                let r = l.row_range(row);
                with_column!(&l.values, v => for &x in &v[r] { out.push(b' '); x.write_ascii(out) });
            }
            _ => {
                return Err(invalid(format!(
                    "property '{}' does not match its type",
                    def.name
                )));
            }
        }
    }
    if crlf {
        out.push(b'\r');
    }
    out.push(b'\n');
    Ok(())
}

/// Writes `data` to `path` by the rules of [`crate::output`]: through a
/// temporary file renamed into place, so a failed write never leaves a
/// partial file behind; a device or FIFO is written straight through, and a
/// symbolic link keeps pointing at the file it names.
///
/// # Errors
/// As [`write()`]; errors name `path`.
pub fn write_file(data: &PlyData, format: Format, path: &Path) -> Result<(), Error> {
    use crate::output::{OutputSource, write_output};
    if path.file_name().is_none() {
        return Err(invalid("output path has no file name".into()).with_path(path));
    }
    write_output(path, |w| write(data, format, w)).map_err(|e| match e.source {
        OutputSource::Produce(err) => err.with_path(path),
        OutputSource::Io(err) => Error::io(&err, &e.path),
    })
}
