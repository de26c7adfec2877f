//! Decoded element data: one typed column per property, lists in CSR form.

use crate::header::{ElementDef, Header, PropertyType};
use crate::types::ScalarType;

/// A Rust type that stores one PLY scalar type.
pub trait Scalar:
    Copy + Default + Send + Sync + PartialEq + std::fmt::Debug + bytemuck::Pod + 'static
{
    /// The PLY type this Rust type stores.
    const TYPE: ScalarType;
    /// Size in bytes.
    const SIZE: usize;
    /// Decodes from little-endian bytes (`b.len() == SIZE`).
    fn from_le(b: &[u8]) -> Self;
    /// Decodes from big-endian bytes (`b.len() == SIZE`).
    fn from_be(b: &[u8]) -> Self;
    /// Appends the little-endian encoding.
    fn put_le(self, out: &mut Vec<u8>);
    /// Appends the big-endian encoding.
    fn put_be(self, out: &mut Vec<u8>);
    /// The value as f64 (exact for every type).
    fn to_f64(self) -> f64;
    /// The value as i64 when it is a whole number in range.
    fn to_i64(self) -> Option<i64>;
}

/// `Scalar` for one Rust type: the byte codecs are the type's own; `to_i64`
/// is the given expression of the value `$v` (every integer type converts;
/// a float only when it is a whole number in range).
macro_rules! scalar {
    ($t:ty, $st:ident, |$v:ident| $to_i64:expr) => {
        impl Scalar for $t {
            const TYPE: ScalarType = ScalarType::$st;
            const SIZE: usize = std::mem::size_of::<$t>();
            #[inline(always)]
            fn from_le(b: &[u8]) -> Self {
                let mut a = [0u8; std::mem::size_of::<$t>()];
                a.copy_from_slice(&b[..std::mem::size_of::<$t>()]);
                <$t>::from_le_bytes(a)
            }
            #[inline(always)]
            fn from_be(b: &[u8]) -> Self {
                let mut a = [0u8; std::mem::size_of::<$t>()];
                a.copy_from_slice(&b[..std::mem::size_of::<$t>()]);
                <$t>::from_be_bytes(a)
            }
            #[inline(always)]
            fn put_le(self, out: &mut Vec<u8>) {
                out.extend_from_slice(&self.to_le_bytes());
            }
            #[inline(always)]
            fn put_be(self, out: &mut Vec<u8>) {
                out.extend_from_slice(&self.to_be_bytes());
            }
            #[inline(always)]
            fn to_f64(self) -> f64 {
                self as f64
            }
            #[inline(always)]
            fn to_i64(self) -> Option<i64> {
                let $v = self;
                $to_i64
            }
        }
    };
}

/// A float as an i64 when it is a whole number in range.
#[inline(always)]
fn whole(v: f64) -> Option<i64> {
    if v.fract() == 0.0 && v >= i64::MIN as f64 && v < i64::MAX as f64 {
        Some(v as i64)
    } else {
        None
    }
}

scalar!(i8, I8, |v| Some(v as i64));
scalar!(u8, U8, |v| Some(v as i64));
scalar!(i16, I16, |v| Some(v as i64));
scalar!(u16, U16, |v| Some(v as i64));
scalar!(i32, I32, |v| Some(v as i64));
scalar!(u32, U32, |v| Some(v as i64));
scalar!(f32, F32, |v| whole(v as f64));
scalar!(f64, F64, |v| whole(v));

/// A typed column of values (one variant per PLY scalar type; the format fixes these eight).
#[derive(Debug, Clone, PartialEq)]
pub enum Column {
    /// `char` values.
    I8(Vec<i8>),
    /// `uchar` values.
    U8(Vec<u8>),
    /// `short` values.
    I16(Vec<i16>),
    /// `ushort` values.
    U16(Vec<u16>),
    /// `int` values.
    I32(Vec<i32>),
    /// `uint` values.
    U32(Vec<u32>),
    /// `float` values.
    F32(Vec<f32>),
    /// `double` values.
    F64(Vec<f64>),
}

/// Runs `$body` with `$v` bound to the inner `Vec` of a [`Column`].
#[macro_export]
#[doc(hidden)]
macro_rules! with_column {
    ($col:expr, $v:ident => $body:expr) => {
        match $col {
            $crate::Column::I8($v) => $body,
            $crate::Column::U8($v) => $body,
            $crate::Column::I16($v) => $body,
            $crate::Column::U16($v) => $body,
            $crate::Column::I32($v) => $body,
            $crate::Column::U32($v) => $body,
            $crate::Column::F32($v) => $body,
            $crate::Column::F64($v) => $body,
        }
    };
}

/// Runs `$body` with the type alias `$T` set to the Rust type of a [`ScalarType`].
#[macro_export]
#[doc(hidden)]
macro_rules! with_scalar_type {
    ($ty:expr, $T:ident => $body:expr) => {
        match $ty {
            $crate::ScalarType::I8 => {
                type $T = i8;
                $body
            }
            $crate::ScalarType::U8 => {
                type $T = u8;
                $body
            }
            $crate::ScalarType::I16 => {
                type $T = i16;
                $body
            }
            $crate::ScalarType::U16 => {
                type $T = u16;
                $body
            }
            $crate::ScalarType::I32 => {
                type $T = i32;
                $body
            }
            $crate::ScalarType::U32 => {
                type $T = u32;
                $body
            }
            $crate::ScalarType::F32 => {
                type $T = f32;
                $body
            }
            $crate::ScalarType::F64 => {
                type $T = f64;
                $body
            }
        }
    };
}

/// Conversion between a `Vec<T>` and a [`Column`].
pub trait ColumnVec: Scalar {
    /// Wraps a vector into a column.
    fn into_column(v: Vec<Self>) -> Column;
    /// The vector inside a column of this type.
    fn slice(c: &Column) -> Option<&[Self]>;
    /// The vector inside a column of this type, mutably.
    fn vec_mut(c: &mut Column) -> Option<&mut Vec<Self>>;
}

macro_rules! column_vec {
    ($t:ty, $v:ident) => {
        impl ColumnVec for $t {
            fn into_column(v: Vec<Self>) -> Column {
                Column::$v(v)
            }
            fn slice(c: &Column) -> Option<&[Self]> {
                match c {
                    Column::$v(v) => Some(v),
                    _ => None,
                }
            }
            fn vec_mut(c: &mut Column) -> Option<&mut Vec<Self>> {
                match c {
                    Column::$v(v) => Some(v),
                    _ => None,
                }
            }
        }
    };
}
column_vec!(i8, I8);
column_vec!(u8, U8);
column_vec!(i16, I16);
column_vec!(u16, U16);
column_vec!(i32, I32);
column_vec!(u32, U32);
column_vec!(f32, F32);
column_vec!(f64, F64);

impl Column {
    /// An empty column of a type, with room for `cap` values.
    #[must_use]
    pub fn with_capacity(ty: ScalarType, cap: usize) -> Column {
        with_scalar_type!(ty, T => T::into_column(Vec::<T>::with_capacity(cap)))
    }

    /// The column's scalar type.
    #[must_use]
    pub fn scalar_type(&self) -> ScalarType {
        match self {
            Column::I8(_) => ScalarType::I8,
            Column::U8(_) => ScalarType::U8,
            Column::I16(_) => ScalarType::I16,
            Column::U16(_) => ScalarType::U16,
            Column::I32(_) => ScalarType::I32,
            Column::U32(_) => ScalarType::U32,
            Column::F32(_) => ScalarType::F32,
            Column::F64(_) => ScalarType::F64,
        }
    }

    /// Number of values.
    #[must_use]
    pub fn len(&self) -> usize {
        with_column!(self, v => v.len())
    }

    /// Whether the column is empty.
    #[must_use]
    pub fn is_empty(&self) -> bool {
        self.len() == 0
    }

    /// Value `i` as f64.
    ///
    /// # Panics
    /// If `i` is out of bounds.
    #[must_use]
    pub fn get_f64(&self, i: usize) -> f64 {
        with_column!(self, v => v[i].to_f64())
    }

    /// Appends all values of `other`, which must have the same type (the
    /// builders of one property always do; a mismatch appends nothing).
    pub(crate) fn append(&mut self, other: &mut Column) {
        with_column!(self, v => {
            if let Some(o) = ColumnVec::vec_mut(other) {
                v.append(o);
            } else {
                debug_assert!(false, "append: column types differ");
            }
        })
    }

    /// Values converted to f32 (rounded for f64 and wide integers).
    #[must_use]
    pub fn to_f32_vec(&self) -> Vec<f32> {
        with_column!(self, v => v.iter().map(|&x| x.to_f64() as f32).collect())
    }
}

/// How the rows of a list column are laid out.
#[derive(Debug, Clone, PartialEq, Eq)]
pub enum ListLengths {
    /// Every row has this many items (row `i` is `values[i*n..(i+1)*n]`).
    Fixed(usize),
    /// CSR offsets: row `i` is `values[offsets[i]..offsets[i+1]]`; `rows + 1` entries.
    Offsets(Vec<u64>),
}

/// A list property: the items of all rows in one flat column.
#[derive(Debug, Clone, PartialEq)]
pub struct ListColumn {
    /// Row lengths.
    pub lengths: ListLengths,
    /// All items, row after row.
    pub values: Column,
    /// Number of rows.
    pub rows: usize,
}

impl ListColumn {
    /// The item range of row `i`.
    ///
    /// # Panics
    /// If `i >= rows`.
    #[must_use]
    pub fn row_range(&self, i: usize) -> std::ops::Range<usize> {
        assert!(i < self.rows, "row {i} out of {}", self.rows);
        match &self.lengths {
            ListLengths::Fixed(n) => i * n..(i + 1) * n,
            ListLengths::Offsets(o) => o[i] as usize..o[i + 1] as usize,
        }
    }

    /// The length of row `i`.
    #[must_use]
    pub fn row_len(&self, i: usize) -> usize {
        self.row_range(i).len()
    }

    /// The CSR offsets (`rows + 1` entries), computing them for fixed lengths.
    #[must_use]
    pub fn offsets(&self) -> Vec<u64> {
        match &self.lengths {
            ListLengths::Fixed(n) => (0..=self.rows as u64).map(|i| i * *n as u64).collect(),
            ListLengths::Offsets(o) => o.clone(),
        }
    }

    /// Makes a list column from CSR offsets, turning it into `Fixed` when all rows agree.
    #[must_use]
    pub fn from_offsets(offsets: Vec<u64>, values: Column) -> ListColumn {
        let rows = offsets.len().saturating_sub(1);
        let fixed = if rows == 0 {
            Some(0)
        } else {
            let n = offsets[1] - offsets[0];
            offsets
                .windows(2)
                .all(|w| w[1] - w[0] == n)
                .then_some(n as usize)
        };
        let lengths = match fixed {
            Some(n) => ListLengths::Fixed(n),
            None => ListLengths::Offsets(offsets),
        };
        ListColumn {
            lengths,
            values,
            rows,
        }
    }
}

/// Builds the same variant of [`Column`] from each variant's values.
macro_rules! map_column {
    ($col:expr, $v:ident => $body:expr) => {
        match $col {
            Column::I8($v) => Column::I8($body),
            Column::U8($v) => Column::U8($body),
            Column::I16($v) => Column::I16($body),
            Column::U16($v) => Column::U16($body),
            Column::I32($v) => Column::I32($body),
            Column::U32($v) => Column::U32($body),
            Column::F32($v) => Column::F32($body),
            Column::F64($v) => Column::F64($body),
        }
    };
}

impl Column {
    /// The values at `rows`, in that order (a row may repeat).
    ///
    /// # Panics
    /// If a row is out of range.
    #[must_use]
    pub fn gather(&self, rows: impl Iterator<Item = usize>) -> Column {
        map_column!(self, v => rows.map(|r| v[r]).collect())
    }
}

impl ListColumn {
    /// The lists of `rows`, in that order (a row may repeat).
    ///
    /// # Panics
    /// If a row is out of range.
    #[must_use]
    pub fn gather(&self, rows: impl Iterator<Item = usize> + Clone) -> ListColumn {
        let mut offsets = vec![0u64];
        for r in rows.clone() {
            let last = offsets[offsets.len() - 1];
            offsets.push(last + self.row_len(r) as u64);
        }
        let values = self.values.gather(rows.flat_map(|r| self.row_range(r)));
        ListColumn::from_offsets(offsets, values)
    }
}

impl PropertyData {
    /// The rows `rows` of this property, in that order (a row may repeat):
    /// an element's rows picked, reordered or copied.
    ///
    /// # Panics
    /// If a row is out of range.
    #[must_use]
    pub fn gather(&self, rows: impl Iterator<Item = usize> + Clone) -> PropertyData {
        match self {
            PropertyData::Scalar(c) => PropertyData::Scalar(c.gather(rows)),
            PropertyData::List(l) => PropertyData::List(l.gather(rows)),
        }
    }
}

/// The data of one property.
#[derive(Debug, Clone, PartialEq)]
pub enum PropertyData {
    /// One value per row.
    Scalar(Column),
    /// A list per row.
    List(ListColumn),
}

impl PropertyData {
    /// Number of rows.
    #[must_use]
    pub fn rows(&self) -> usize {
        match self {
            PropertyData::Scalar(c) => c.len(),
            PropertyData::List(l) => l.rows,
        }
    }
}

/// One element: its declaration and one column per property.
#[derive(Debug, Clone, PartialEq)]
pub struct ElementData {
    /// The declaration, with `count` equal to the rows read.
    pub def: ElementDef,
    /// One entry per property of `def`, in the same order.
    pub properties: Vec<PropertyData>,
}

impl ElementData {
    /// The data of a property by name.
    #[must_use]
    pub fn property(&self, name: &str) -> Option<&PropertyData> {
        self.def.property_index(name).map(|i| &self.properties[i])
    }

    /// Checks that every column has `count` rows and matches its declared type.
    ///
    /// # Errors
    /// A description of the first mismatch.
    pub fn check(&self) -> Result<(), String> {
        if self.properties.len() != self.def.properties.len() {
            return Err(format!(
                "element '{}' declares {} properties but has {} columns",
                self.def.name,
                self.def.properties.len(),
                self.properties.len()
            ));
        }
        for (def, data) in self.def.properties.iter().zip(&self.properties) {
            let ok = match (def.ty, data) {
                (PropertyType::Scalar(t), PropertyData::Scalar(c)) => c.scalar_type() == t,
                (PropertyType::List { item, .. }, PropertyData::List(l)) => {
                    l.values.scalar_type() == item && list_consistent(l)
                }
                _ => false,
            };
            if !ok || data.rows() as u64 != self.def.count {
                return Err(format!(
                    "property '{}' of element '{}' does not match its declaration \
                     ({} rows, {} declared)",
                    def.name,
                    self.def.name,
                    data.rows(),
                    self.def.count
                ));
            }
        }
        Ok(())
    }
}

fn list_consistent(l: &ListColumn) -> bool {
    match &l.lengths {
        ListLengths::Fixed(n) => n.checked_mul(l.rows) == Some(l.values.len()),
        ListLengths::Offsets(o) => {
            o.len() == l.rows + 1
                && o.first() == Some(&0)
                && o.last().copied() == Some(l.values.len() as u64)
                && o.windows(2).all(|w| w[0] <= w[1])
        }
    }
}

/// A whole PLY file: header, every element's data, and the warnings met reading it.
#[derive(Debug, Clone, PartialEq)]
pub struct PlyData {
    /// The header (element counts are the rows read).
    pub header: Header,
    /// One entry per element of the header, in file order.
    pub elements: Vec<ElementData>,
    /// Cosmetic deviations accepted while reading.
    pub warnings: Vec<crate::Warning>,
}

impl PlyData {
    /// An element's data by name.
    #[must_use]
    pub fn element(&self, name: &str) -> Option<&ElementData> {
        self.elements.iter().find(|e| e.def.name == name)
    }
}
