//! Typed errors and warnings, each with the place in the file where it arose.

use std::fmt;
use std::path::PathBuf;

use crate::types::ScalarType;

/// Where in a file something happened.
///
/// `offset` is always set (a byte offset from the start of the file). The
/// other fields are set where they are known: `line` for the header and
/// ascii bodies, `element`/`row`/`property` inside a body.
#[derive(Debug, Clone, Default, PartialEq, Eq)]
pub struct Location {
    /// Byte offset from the start of the file.
    pub offset: u64,
    /// 1-based line number (header and ascii body only).
    pub line: Option<u64>,
    /// Element name.
    pub element: Option<String>,
    /// 0-based row within the element.
    pub row: Option<u64>,
    /// Property name.
    pub property: Option<String>,
}

impl Location {
    /// A location with only a byte offset.
    #[must_use]
    pub fn at(offset: u64) -> Location {
        Location {
            offset,
            ..Location::default()
        }
    }

    /// A location with a byte offset and a line number.
    #[must_use]
    pub fn line(offset: u64, line: u64) -> Location {
        Location {
            offset,
            line: Some(line),
            ..Location::default()
        }
    }
}

impl fmt::Display for Location {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        if let Some(line) = self.line {
            write!(f, "line {line}, ")?;
        }
        write!(f, "byte {}", self.offset)?;
        if let Some(element) = &self.element {
            write!(f, ", element '{element}'")?;
        }
        if let Some(row) = self.row {
            write!(f, " row {row}")?;
        }
        if let Some(property) = &self.property {
            write!(f, " property '{property}'")?;
        }
        Ok(())
    }
}

/// What was wrong with the input.
#[derive(Debug, Clone, PartialEq, Eq)]
#[non_exhaustive]
pub enum ErrorKind {
    /// The file does not start with the `ply` magic line.
    NotPly,
    /// A header line that does not have the expected shape.
    HeaderSyntax {
        /// What the header grammar expected.
        expected: String,
        /// What the file had.
        found: String,
    },
    /// The `format` line names an unknown format.
    UnknownFormat(String),
    /// The `format` line gives a version other than 1.0.
    UnsupportedVersion(String),
    /// The header has no `format` line, or more than one.
    BadFormatLine(String),
    /// A property type that is not one of the eight PLY scalar types.
    UnknownType(String),
    /// A list whose count type is not an integer type (strict mode only).
    ListCountType(ScalarType),
    /// Two elements with the same name.
    DuplicateElement(String),
    /// Two properties with the same name in one element.
    DuplicateProperty(String),
    /// A `property` line before any `element` line.
    PropertyOutsideElement,
    /// An element count that is not a non-negative integer.
    BadCount(String),
    /// The header never ends with `end_header`.
    MissingEndHeader,
    /// The body ends before all declared rows were read.
    UnexpectedEof {
        /// What the reader needed next.
        expected: String,
    },
    /// The declared rows cannot fit in what is left of the file.
    TooManyRows {
        /// Rows declared by the header.
        rows: u64,
        /// Smallest number of bytes a row can take.
        min_row_bytes: u64,
        /// Bytes left in the file.
        available: u64,
    },
    /// An ascii row line ended before the row was complete.
    UnexpectedEol {
        /// What the reader needed next.
        expected: String,
    },
    /// An ascii token that is not a number of the property's type.
    BadNumber {
        /// The property's type.
        ty: ScalarType,
        /// The token, lossily decoded and shortened.
        found: String,
    },
    /// A number that does not fit the property's type.
    OutOfRange {
        /// The property's type.
        ty: ScalarType,
        /// The token or value.
        found: String,
    },
    /// A list count that is negative, or not a whole number.
    BadListCount(String),
    /// More tokens on an ascii row line than the row has properties.
    ExtraTokens {
        /// The first extra token.
        found: String,
    },
    /// A face refers to a vertex that does not exist.
    IndexOutOfRange {
        /// The index found.
        index: i64,
        /// How many vertices there are.
        vertices: u64,
    },
    /// A mesh property that exists but cannot be used (for example `x` as a list).
    BadMeshProperty(String),
    /// Strict mode: a warning turned into an error.
    Strict(WarningKind),
    /// Reading or writing the file failed.
    Io(String),
    /// Writing: the data does not match its own declaration.
    InvalidData(String),
    /// A bug in the reader, not in the input.
    Internal(String),
}

impl fmt::Display for ErrorKind {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            ErrorKind::NotPly => f.write_str("not a PLY file: expected the magic line 'ply'"),
            ErrorKind::HeaderSyntax { expected, found } => {
                write!(f, "expected {expected}, found '{found}'")
            }
            ErrorKind::UnknownFormat(s) => write!(
                f,
                "unknown format '{s}': expected ascii, binary_little_endian or binary_big_endian"
            ),
            ErrorKind::UnsupportedVersion(s) => {
                write!(f, "unsupported format version '{s}': expected 1.0")
            }
            ErrorKind::BadFormatLine(s) => f.write_str(s),
            ErrorKind::UnknownType(s) => write!(
                f,
                "unknown property type '{s}': expected one of char, uchar, short, ushort, int, \
                 uint, float, double, int8, uint8, int16, uint16, int32, uint32, float32, float64"
            ),
            ErrorKind::ListCountType(t) => {
                write!(f, "list count type '{t}' is not an integer type")
            }
            ErrorKind::DuplicateElement(s) => write!(f, "duplicate element name '{s}'"),
            ErrorKind::DuplicateProperty(s) => write!(f, "duplicate property name '{s}'"),
            ErrorKind::PropertyOutsideElement => {
                f.write_str("'property' line before any 'element' line")
            }
            ErrorKind::BadCount(s) => {
                write!(
                    f,
                    "expected a non-negative integer element count, found '{s}'"
                )
            }
            ErrorKind::MissingEndHeader => {
                f.write_str("unexpected end of file in the header: no 'end_header' line")
            }
            ErrorKind::UnexpectedEof { expected } => {
                write!(f, "unexpected end of file: expected {expected}")
            }
            ErrorKind::TooManyRows {
                rows,
                min_row_bytes,
                available,
            } => write!(
                f,
                "header declares {rows} rows of at least {min_row_bytes} bytes each, \
                 but only {available} bytes remain in the file"
            ),
            ErrorKind::UnexpectedEol { expected } => {
                write!(f, "unexpected end of line: expected {expected}")
            }
            ErrorKind::BadNumber { ty, found } => {
                write!(f, "expected a value of type {ty}, found '{found}'")
            }
            ErrorKind::OutOfRange { ty, found } => {
                write!(f, "value {found} is out of range for type {ty}")
            }
            ErrorKind::BadListCount(s) => {
                write!(f, "expected a non-negative whole list count, found {s}")
            }
            ErrorKind::ExtraTokens { found } => {
                write!(f, "expected end of line, found extra value '{found}'")
            }
            ErrorKind::IndexOutOfRange { index, vertices } => write!(
                f,
                "vertex index {index} is out of range: the mesh has {vertices} vertices"
            ),
            ErrorKind::BadMeshProperty(s) => f.write_str(s),
            ErrorKind::Strict(w) => write!(f, "strict mode: {w}"),
            ErrorKind::Io(s) => f.write_str(s),
            ErrorKind::InvalidData(s) => write!(f, "invalid data: {s}"),
            ErrorKind::Internal(s) => write!(f, "internal error (please report): {s}"),
        }
    }
}

/// The parts of an [`Error`], reached through `Deref` (`err.kind`, `err.location`).
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct ErrorDetail {
    /// What was wrong.
    pub kind: ErrorKind,
    /// Where.
    pub location: Location,
    /// The file, when the error came through a path-based API.
    pub path: Option<PathBuf>,
    /// The operating system's error number of an [`ErrorKind::Io`] error,
    /// when it gave one (`ENOENT`, `EACCES`, `EISDIR` for a directory).
    pub os_error: Option<i32>,
}

/// A PLY error: what was wrong, where, and (when known) in which file.
///
/// It is one pointer wide, so results stay small on the hot paths.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct Error(Box<ErrorDetail>);

impl std::ops::Deref for Error {
    type Target = ErrorDetail;
    fn deref(&self) -> &ErrorDetail {
        &self.0
    }
}

impl std::ops::DerefMut for Error {
    fn deref_mut(&mut self) -> &mut ErrorDetail {
        &mut self.0
    }
}

impl Error {
    /// A new error at a location.
    #[must_use]
    pub fn new(kind: ErrorKind, location: Location) -> Error {
        Error(Box::new(ErrorDetail {
            kind,
            location,
            path: None,
            os_error: None,
        }))
    }

    /// The same error, naming the file it came from.
    #[must_use]
    pub fn with_path(mut self, path: impl Into<PathBuf>) -> Error {
        self.0.path = Some(path.into());
        self
    }

    /// An I/O error on a file.
    #[must_use]
    pub fn io(err: &std::io::Error, path: impl Into<PathBuf>) -> Error {
        // The words without Rust's " (os error N)": the number is kept apart.
        let text = err.to_string();
        let words = match text.rfind(" (os error ") {
            Some(at) if text.ends_with(')') => text[..at].to_owned(),
            _ => text,
        };
        let mut e = Error::new(ErrorKind::Io(words), Location::default()).with_path(path);
        e.0.os_error = err.raw_os_error();
        e
    }

    /// A directory given where a file was expected (`EISDIR`).
    #[must_use]
    pub fn is_a_directory(path: impl Into<PathBuf>) -> Error {
        let mut e =
            Error::new(ErrorKind::Io("Is a directory".into()), Location::default()).with_path(path);
        // EISDIR: 21 on Linux, the BSDs and macOS.
        e.0.os_error = cfg!(unix).then_some(21);
        e
    }
}

impl fmt::Display for Error {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        if let Some(path) = &self.path {
            write!(f, "{}: ", path.display())?;
        }
        if matches!(self.kind, ErrorKind::Io(_)) {
            return write!(f, "{}", self.kind);
        }
        write!(f, "{}: {}", self.location, self.kind)
    }
}

impl std::error::Error for Error {}

/// A cosmetic deviation from the format that the reader accepts by default.
#[derive(Debug, Clone, PartialEq, Eq, Hash)]
#[non_exhaustive]
pub enum WarningKind {
    /// A header line with leading or trailing spaces or tabs.
    HeaderWhitespace,
    /// A blank line in the header or the body.
    BlankLine,
    /// Lines end in a lone carriage return (old Mac style).
    CrLineEndings,
    /// Lines end in more than one style.
    MixedLineEndings,
    /// A `comment` or `obj_info` line before the `format` line.
    CommentBeforeFormat,
    /// An `obj_info` line after an element declaration.
    ObjInfoAfterElement,
    /// A header line with an unknown keyword, read as a comment.
    UnknownKeyword(String),
    /// The file does not end with a newline.
    NoFinalNewline,
    /// Bytes after the last element.
    TrailingData {
        /// How many bytes.
        bytes: u64,
    },
    /// A list count declared as a float type (its values are whole numbers).
    FloatListCount,
    /// An ascii float literal beyond the range of its type, read as infinity.
    FloatOverflow(String),
}

impl fmt::Display for WarningKind {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            WarningKind::HeaderWhitespace => {
                f.write_str("header line has leading or trailing whitespace")
            }
            WarningKind::BlankLine => f.write_str("blank line"),
            WarningKind::CrLineEndings => f.write_str("lines end in a lone carriage return"),
            WarningKind::MixedLineEndings => f.write_str("mixed line endings"),
            WarningKind::CommentBeforeFormat => f.write_str("comment before the 'format' line"),
            WarningKind::ObjInfoAfterElement => {
                f.write_str("'obj_info' after an element declaration")
            }
            WarningKind::UnknownKeyword(k) => {
                write!(f, "unknown header keyword '{k}', read as a comment")
            }
            WarningKind::NoFinalNewline => f.write_str("no newline at the end of the file"),
            WarningKind::TrailingData { bytes } => {
                write!(f, "{bytes} bytes after the last element, ignored")
            }
            WarningKind::FloatListCount => f.write_str("list count declared with a float type"),
            WarningKind::FloatOverflow(t) => {
                write!(f, "float literal '{t}' is out of range, read as infinity")
            }
        }
    }
}

/// A warning: its kind, where it first happened, and how often.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct Warning {
    /// What was found.
    pub kind: WarningKind,
    /// Where it first happened.
    pub location: Location,
    /// How many times it happened in the file.
    pub occurrences: u64,
    /// Where it happened, first place first, up to [`Warning::PLACES`].
    pub places: Vec<Location>,
}

impl Warning {
    /// How many places a warning keeps.
    pub const PLACES: usize = 10;
}

impl fmt::Display for Warning {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(f, "{}: {}", self.location, self.kind)?;
        if self.occurrences > 1 {
            write!(f, " ({} times)", self.occurrences)?;
        }
        Ok(())
    }
}

/// Collects warnings, one entry per kind; in strict mode the first becomes an error.
#[derive(Debug, Default)]
pub(crate) struct Warnings {
    pub(crate) strict: bool,
    pub(crate) list: Vec<Warning>,
}

impl Warnings {
    pub(crate) fn new(strict: bool) -> Warnings {
        Warnings {
            strict,
            list: Vec::new(),
        }
    }

    /// Records a warning, or fails in strict mode.
    pub(crate) fn warn(&mut self, kind: WarningKind, location: Location) -> Result<(), Error> {
        if self.strict {
            return Err(Error::new(ErrorKind::Strict(kind), location));
        }
        let same =
            |w: &&mut Warning| std::mem::discriminant(&w.kind) == std::mem::discriminant(&kind);
        if let Some(w) = self.list.iter_mut().find(same) {
            w.occurrences += 1;
            if w.places.len() < Warning::PLACES {
                w.places.push(location);
            }
        } else {
            self.list.push(Warning {
                kind,
                places: vec![location.clone()],
                location,
                occurrences: 1,
            });
        }
        Ok(())
    }
}

/// Shortens a token for an error message.
pub(crate) fn show_token(bytes: &[u8]) -> String {
    const MAX: usize = 40;
    let s = String::from_utf8_lossy(&bytes[..bytes.len().min(MAX)]);
    let mut out: String = s.chars().flat_map(char::escape_debug).collect();
    if bytes.len() > MAX {
        out.push_str("...");
    }
    out
}
