//! The PLY header: its grammar, and the lenient parser that reads it.

use crate::error::{Error, ErrorKind, Location, WarningKind, Warnings, show_token};
use crate::types::{Format, ScalarType};

/// The type of one property: a scalar, or a list with a count type and an item type.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum PropertyType {
    /// One value per row.
    Scalar(ScalarType),
    /// A count, then that many items, per row.
    List {
        /// Type of the count.
        count: ScalarType,
        /// Type of each item.
        item: ScalarType,
    },
}

/// One `property` line. Two are equal when their names and types are (the
/// spelling is how the file wrote them, not what they are).
#[derive(Debug, Clone, Eq)]
pub struct PropertyDef {
    /// The property name.
    pub name: String,
    /// Its type.
    pub ty: PropertyType,
    /// How the file spelled its type names, so a writer can keep them.
    pub spelling: Spelling,
}

impl PartialEq for PropertyDef {
    fn eq(&self, o: &PropertyDef) -> bool {
        self.name == o.name && self.ty == o.ty
    }
}

/// Which of the two names of each type a `property` line used: the classic
/// ones (`uchar`, `float`) or the sized ones (`uint8`, `float32`). For a
/// scalar only `item` counts.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Hash)]
pub struct Spelling {
    /// The list count's type was written with its sized name.
    pub count_sized: bool,
    /// The (item) type was written with its sized name.
    pub item_sized: bool,
}

/// Where a `comment` or `obj_info` line stood in the header, so a writer
/// can put it back there.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub struct NotePlace {
    /// An `obj_info` line (else a `comment`).
    pub obj_info: bool,
    /// Its index in [`Header::comments`] or [`Header::obj_info`].
    pub index: usize,
    /// Elements declared before it.
    pub elements: usize,
    /// Properties of the last of those declared before it.
    pub properties: usize,
}

impl PropertyDef {
    /// A scalar property.
    #[must_use]
    pub fn scalar(name: &str, ty: ScalarType) -> PropertyDef {
        PropertyDef {
            name: name.to_owned(),
            ty: PropertyType::Scalar(ty),
            spelling: Spelling::default(),
        }
    }

    /// A list property.
    #[must_use]
    pub fn list(name: &str, count: ScalarType, item: ScalarType) -> PropertyDef {
        PropertyDef {
            name: name.to_owned(),
            ty: PropertyType::List { count, item },
            spelling: Spelling::default(),
        }
    }
}

/// One `element` line and its properties.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct ElementDef {
    /// The element name.
    pub name: String,
    /// How many rows the header declares.
    pub count: u64,
    /// Its properties, in file order.
    pub properties: Vec<PropertyDef>,
}

impl ElementDef {
    /// The index of a property by name.
    #[must_use]
    pub fn property_index(&self, name: &str) -> Option<usize> {
        self.properties.iter().position(|p| p.name == name)
    }

    /// Row size in bytes when every property is a scalar.
    #[must_use]
    pub fn fixed_row_size(&self) -> Option<usize> {
        self.properties
            .iter()
            .map(|p| match p.ty {
                PropertyType::Scalar(t) => Some(t.size()),
                PropertyType::List { .. } => None,
            })
            .sum()
    }

    /// Smallest number of bytes one binary row can take (lists empty).
    #[must_use]
    pub fn min_binary_row_size(&self) -> u64 {
        self.properties
            .iter()
            .map(|p| match p.ty {
                PropertyType::Scalar(t) | PropertyType::List { count: t, .. } => t.size() as u64,
            })
            .sum()
    }
}

/// A parsed header. Two are equal when they declare the same format,
/// elements and notes (where the notes stood and the line ends are layout).
#[derive(Debug, Clone, Eq)]
pub struct Header {
    /// The body encoding.
    pub format: Format,
    /// The elements, in file order.
    pub elements: Vec<ElementDef>,
    /// `comment` lines, without the keyword.
    pub comments: Vec<String>,
    /// `obj_info` lines, without the keyword.
    pub obj_info: Vec<String>,
    /// Where each comment and `obj_info` line stood, in file order (empty
    /// for a header made in memory: the writer then puts them first).
    pub note_places: Vec<NotePlace>,
    /// The header's lines ended in CR LF (a writer keeps them, and ends
    /// ascii rows so too).
    pub crlf: bool,
}

impl PartialEq for Header {
    fn eq(&self, o: &Header) -> bool {
        self.format == o.format
            && self.elements == o.elements
            && self.comments == o.comments
            && self.obj_info == o.obj_info
    }
}

impl Header {
    /// A header with no elements.
    #[must_use]
    pub fn new(format: Format) -> Header {
        Header {
            format,
            elements: Vec::new(),
            comments: Vec::new(),
            obj_info: Vec::new(),
            note_places: Vec::new(),
            crlf: false,
        }
    }

    /// The index of an element by name.
    #[must_use]
    pub fn element_index(&self, name: &str) -> Option<usize> {
        self.elements.iter().position(|e| e.name == name)
    }
}

/// How a line was terminated.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub(crate) enum LineEnd {
    Lf,
    CrLf,
    Cr,
    Eof,
}

/// The result of parsing a header.
#[derive(Debug)]
pub(crate) struct ParsedHeader {
    pub(crate) header: Header,
    /// Byte offset of the first body byte.
    pub(crate) body_offset: usize,
    /// Number of header lines (the body starts on line `lines + 1`).
    pub(crate) lines: u64,
    /// Line ending style of the first line.
    pub(crate) line_end: LineEnd,
}

/// Splits the next line off `bytes[pos..]`. `cr_only` says that a lone CR
/// ends a line even when an LF follows (so a binary body that starts with
/// 0x0A after a CR-only header is not eaten).
pub(crate) fn next_line(bytes: &[u8], pos: usize, cr_only: bool) -> (usize, usize, LineEnd) {
    let rest = &bytes[pos..];
    match memchr::memchr2(b'\n', b'\r', rest) {
        None => (pos + rest.len(), bytes.len(), LineEnd::Eof),
        Some(i) if rest[i] == b'\n' => (pos + i, pos + i + 1, LineEnd::Lf),
        Some(i) if !cr_only && rest.get(i + 1) == Some(&b'\n') => {
            (pos + i, pos + i + 2, LineEnd::CrLf)
        }
        Some(i) => (pos + i, pos + i + 1, LineEnd::Cr),
    }
}

fn is_ws(b: u8) -> bool {
    b == b' ' || b == b'\t'
}

fn tokens(line: &[u8]) -> impl Iterator<Item = &[u8]> {
    line.split(|&b| is_ws(b)).filter(|t| !t.is_empty())
}

/// The text after the keyword on a comment-like line, with the single
/// separating space removed and the rest kept as written.
fn rest_after_keyword(line: &[u8], keyword_len: usize) -> String {
    let mut rest = &line[keyword_len.min(line.len())..];
    if let Some((&first, tail)) = rest.split_first()
        && is_ws(first)
    {
        rest = tail;
    }
    String::from_utf8_lossy(rest).into_owned()
}

struct HeaderParser<'a, 'w> {
    bytes: &'a [u8],
    warnings: &'w mut Warnings,
    line_no: u64,
    line_start: usize,
}

impl HeaderParser<'_, '_> {
    fn loc(&self) -> Location {
        Location::line(self.line_start as u64, self.line_no)
    }

    fn err(&self, kind: ErrorKind) -> Error {
        Error::new(kind, self.loc())
    }

    fn syntax(&self, expected: &str, found: &[u8]) -> Error {
        self.err(ErrorKind::HeaderSyntax {
            expected: expected.to_owned(),
            found: show_token(found),
        })
    }

    fn warn(&mut self, kind: WarningKind) -> Result<(), Error> {
        let loc = self.loc();
        self.warnings.warn(kind, loc)
    }
}

/// Parses the header at the start of `bytes`.
pub(crate) fn parse_header(bytes: &[u8], warnings: &mut Warnings) -> Result<ParsedHeader, Error> {
    if !bytes.starts_with(b"ply") {
        return Err(Error::new(ErrorKind::NotPly, Location::line(0, 1)));
    }
    let mut p = HeaderParser {
        bytes,
        warnings,
        line_no: 0,
        line_start: 0,
    };
    let (_, _, first_end) = next_line(bytes, 0, false);
    let cr_only = first_end == LineEnd::Cr;
    let mut format: Option<Format> = None;
    let mut header = Header::new(Format::Ascii);
    let mut pos = 0usize;
    let mut mixed_reported = false;

    loop {
        if pos >= bytes.len() && p.line_no > 0 {
            p.line_start = bytes.len();
            p.line_no += 1;
            return Err(p.err(ErrorKind::MissingEndHeader));
        }
        let (end, next, line_end) = next_line(bytes, pos, cr_only);
        p.line_no += 1;
        p.line_start = pos;
        let line = &p.bytes[pos..end];
        pos = next;

        if line_end != first_end && line_end != LineEnd::Eof && !mixed_reported {
            mixed_reported = true;
            p.warn(WarningKind::MixedLineEndings)?;
        }
        if p.line_no == 1 && cr_only {
            p.warn(WarningKind::CrLineEndings)?;
        }

        let trimmed_start = line.iter().position(|&b| !is_ws(b));
        let Some(first_non_ws) = trimmed_start else {
            if p.line_no == 1 {
                return Err(p.err(ErrorKind::NotPly));
            }
            p.warn(WarningKind::BlankLine)?;
            continue;
        };
        let last_non_ws = line.iter().rposition(|&b| !is_ws(b)).unwrap_or(0);
        let keyword_end = line[first_non_ws..]
            .iter()
            .position(|&b| is_ws(b))
            .map_or(line.len(), |i| first_non_ws + i);
        let keyword = &line[first_non_ws..keyword_end];
        let is_comment_like = keyword == b"comment" || keyword == b"obj_info";
        if !is_comment_like && (first_non_ws > 0 || last_non_ws + 1 < line.len()) {
            p.warn(WarningKind::HeaderWhitespace)?;
        }

        if p.line_no == 1 {
            if line[first_non_ws..=last_non_ws] != *b"ply" || first_non_ws != 0 {
                return Err(p.err(ErrorKind::NotPly));
            }
            continue;
        }

        let body = &line[first_non_ws..];
        let mut toks = tokens(body);
        let _ = toks.next();
        match keyword {
            b"comment" => {
                if format.is_none() {
                    p.warn(WarningKind::CommentBeforeFormat)?;
                }
                let place = note_place(&header, false, header.comments.len());
                header.note_places.push(place);
                header.comments.push(rest_after_keyword(body, 7));
            }
            b"obj_info" => {
                if format.is_none() {
                    p.warn(WarningKind::CommentBeforeFormat)?;
                } else if !header.elements.is_empty() {
                    p.warn(WarningKind::ObjInfoAfterElement)?;
                }
                let place = note_place(&header, true, header.obj_info.len());
                header.note_places.push(place);
                header.obj_info.push(rest_after_keyword(body, 8));
            }
            b"format" => {
                if format.is_some() {
                    return Err(p.err(ErrorKind::BadFormatLine("second 'format' line".into())));
                }
                let kind = toks
                    .next()
                    .ok_or_else(|| p.syntax("'format <type> 1.0'", body))?;
                let f = Format::from_keyword(kind)
                    .ok_or_else(|| p.err(ErrorKind::UnknownFormat(show_token(kind))))?;
                let version = toks
                    .next()
                    .ok_or_else(|| p.syntax("'format <type> 1.0'", body))?;
                if version != b"1.0" {
                    return Err(p.err(ErrorKind::UnsupportedVersion(show_token(version))));
                }
                if let Some(extra) = toks.next() {
                    return Err(p.syntax("end of 'format' line", extra));
                }
                format = Some(f);
                header.format = f;
            }
            b"element" => {
                need_format(&p, format)?;
                let name = toks
                    .next()
                    .ok_or_else(|| p.syntax("'element <name> <count>'", body))?;
                let count = toks
                    .next()
                    .ok_or_else(|| p.syntax("'element <name> <count>'", body))?;
                if let Some(extra) = toks.next() {
                    return Err(p.syntax("end of 'element' line", extra));
                }
                let name = String::from_utf8_lossy(name).into_owned();
                if header.element_index(&name).is_some() {
                    return Err(p.err(ErrorKind::DuplicateElement(name)));
                }
                let count = parse_count(count)
                    .ok_or_else(|| p.err(ErrorKind::BadCount(show_token(count))))?;
                header.elements.push(ElementDef {
                    name,
                    count,
                    properties: Vec::new(),
                });
            }
            b"property" => {
                need_format(&p, format)?;
                let prop = parse_property(&p, toks, body)?;
                let Some(element) = header.elements.last_mut() else {
                    return Err(p.err(ErrorKind::PropertyOutsideElement));
                };
                if element.property_index(&prop.name).is_some() {
                    return Err(p.err(ErrorKind::DuplicateProperty(prop.name)));
                }
                if let PropertyType::List { count, .. } = prop.ty
                    && count.is_float()
                {
                    p.warn(WarningKind::FloatListCount)?;
                }
                element.properties.push(prop);
            }
            b"end_header" => {
                if let Some(extra) = toks.next() {
                    return Err(p.syntax("end of 'end_header' line", extra));
                }
                need_format(&p, format)?;
                let body_offset = match line_end {
                    LineEnd::Eof => bytes.len(),
                    _ => next,
                };
                if line_end == LineEnd::Eof {
                    p.warn(WarningKind::NoFinalNewline)?;
                }
                header.crlf = first_end == LineEnd::CrLf;
                return Ok(ParsedHeader {
                    header,
                    body_offset,
                    lines: p.line_no,
                    line_end: first_end,
                });
            }
            _ => {
                let word = show_token(keyword);
                p.warn(WarningKind::UnknownKeyword(word))?;
                header
                    .comments
                    .push(String::from_utf8_lossy(body).into_owned());
            }
        }
    }
}

fn need_format(p: &HeaderParser<'_, '_>, format: Option<Format>) -> Result<(), Error> {
    match format {
        Some(_) => Ok(()),
        None => Err(p.err(ErrorKind::BadFormatLine(
            "expected a 'format' line before elements and 'end_header'".into(),
        ))),
    }
}

fn parse_count(tok: &[u8]) -> Option<u64> {
    if tok.is_empty() || !tok.iter().all(u8::is_ascii_digit) {
        return None;
    }
    std::str::from_utf8(tok).ok()?.parse::<u64>().ok()
}

fn parse_type(p: &HeaderParser<'_, '_>, tok: &[u8]) -> Result<ScalarType, Error> {
    ScalarType::from_name(tok).ok_or_else(|| p.err(ErrorKind::UnknownType(show_token(tok))))
}

fn parse_property<'b>(
    p: &HeaderParser<'_, '_>,
    mut toks: impl Iterator<Item = &'b [u8]>,
    body: &[u8],
) -> Result<PropertyDef, Error> {
    const SCALAR: &str = "'property <type> <name>'";
    const LIST: &str = "'property list <count type> <item type> <name>'";
    let first = toks.next().ok_or_else(|| p.syntax(SCALAR, body))?;
    let sized = |t: &[u8]| t.last().is_some_and(u8::is_ascii_digit);
    let mut spelling = Spelling::default();
    let (ty, shape) = if first == b"list" {
        let c = toks.next().ok_or_else(|| p.syntax(LIST, body))?;
        let count = parse_type(p, c)?;
        let i = toks.next().ok_or_else(|| p.syntax(LIST, body))?;
        let item = parse_type(p, i)?;
        spelling.count_sized = sized(c);
        spelling.item_sized = sized(i);
        (PropertyType::List { count, item }, LIST)
    } else {
        spelling.item_sized = sized(first);
        (PropertyType::Scalar(parse_type(p, first)?), SCALAR)
    };
    let name = toks.next().ok_or_else(|| p.syntax(shape, body))?;
    if let Some(extra) = toks.next() {
        return Err(p.syntax("end of 'property' line", extra));
    }
    Ok(PropertyDef {
        name: String::from_utf8_lossy(name).into_owned(),
        ty,
        spelling,
    })
}

/// The place of a note line about to be added to `header`.
fn note_place(header: &Header, obj_info: bool, index: usize) -> NotePlace {
    NotePlace {
        obj_info,
        index,
        elements: header.elements.len(),
        properties: header.elements.last().map_or(0, |e| e.properties.len()),
    }
}
