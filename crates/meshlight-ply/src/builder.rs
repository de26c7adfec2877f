//! Growable columns used while decoding, and how partial results are merged.

use crate::data::{Column, ListColumn, ListLengths, PropertyData};
use crate::header::{ElementDef, PropertyType};

/// A list column being built: fixed-length until a row differs.
#[derive(Debug)]
pub(crate) struct ListBuilder {
    pub(crate) values: Column,
    rows: usize,
    fixed: usize,
    offsets: Option<Vec<u64>>,
}

impl ListBuilder {
    pub(crate) fn new(values: Column) -> ListBuilder {
        ListBuilder {
            values,
            rows: 0,
            fixed: 0,
            offsets: None,
        }
    }

    /// Records that a row of `n` items was appended to `values`.
    #[inline]
    pub(crate) fn end_row(&mut self, n: usize) {
        if let Some(o) = &mut self.offsets {
            o.push(self.values.len() as u64);
        } else if self.rows == 0 {
            self.fixed = n;
        } else if n != self.fixed {
            let mut o: Vec<u64> = (0..=self.rows as u64)
                .map(|i| i * self.fixed as u64)
                .collect();
            o.push(self.values.len() as u64);
            self.offsets = Some(o);
        }
        self.rows += 1;
    }

    fn offsets_vec(&self) -> Vec<u64> {
        match &self.offsets {
            Some(o) => o.clone(),
            None => (0..=self.rows as u64)
                .map(|i| i * self.fixed as u64)
                .collect(),
        }
    }

    /// Appends another builder's rows.
    pub(crate) fn append(&mut self, mut other: ListBuilder) {
        if other.rows == 0 {
            return;
        }
        if self.rows == 0 {
            *self = other;
            return;
        }
        let both_fixed = self.offsets.is_none() && other.offsets.is_none();
        if !(both_fixed && self.fixed == other.fixed) {
            let mut mine = self.offsets.take().unwrap_or_else(|| self.offsets_vec());
            let base = self.values.len() as u64;
            let theirs = other.offsets_vec();
            mine.extend(theirs[1..].iter().map(|&x| x + base));
            self.offsets = Some(mine);
        }
        self.values.append(&mut other.values);
        self.rows += other.rows;
    }

    pub(crate) fn finish(self) -> ListColumn {
        let lengths = match self.offsets {
            Some(o) => ListLengths::Offsets(o),
            None => ListLengths::Fixed(if self.rows == 0 { 0 } else { self.fixed }),
        };
        ListColumn {
            lengths,
            values: self.values,
            rows: self.rows,
        }
    }
}

/// One property being built.
#[derive(Debug)]
pub(crate) enum PropBuilder {
    Scalar(Column),
    List(ListBuilder),
}

impl PropBuilder {
    pub(crate) fn finish(self) -> PropertyData {
        match self {
            PropBuilder::Scalar(c) => PropertyData::Scalar(c),
            PropBuilder::List(l) => PropertyData::List(l.finish()),
        }
    }

    pub(crate) fn append(&mut self, other: PropBuilder) {
        match (self, other) {
            (PropBuilder::Scalar(a), PropBuilder::Scalar(mut b)) => a.append(&mut b),
            (PropBuilder::List(a), PropBuilder::List(b)) => a.append(b),
            _ => unreachable!("builders of one property have one shape"),
        }
    }
}

/// Builders for all properties of an element, with room for `rows` rows.
pub(crate) fn builders(def: &ElementDef, rows: usize) -> Vec<PropBuilder> {
    def.properties
        .iter()
        .map(|p| match p.ty {
            PropertyType::Scalar(t) => PropBuilder::Scalar(Column::with_capacity(t, rows)),
            PropertyType::List { item, .. } => PropBuilder::List(ListBuilder::new(
                Column::with_capacity(item, rows.saturating_mul(3)),
            )),
        })
        .collect()
}

/// Pushes an f64 into a float column.
#[inline(always)]
pub(crate) fn push_float(col: &mut Column, v: f64) {
    match col {
        Column::F32(c) => c.push(v as f32),
        Column::F64(c) => c.push(v),
        _ => unreachable!("float value for an integer column"),
    }
}

/// Pushes an i64 that was range-checked against the column's integer type.
#[inline(always)]
pub(crate) fn push_int(col: &mut Column, v: i64) {
    // The caller range-checked `v`, so each `as` here is exact.
    match col {
        Column::I8(c) => c.push(v as i8),
        Column::U8(c) => c.push(v as u8),
        Column::I16(c) => c.push(v as i16),
        Column::U16(c) => c.push(v as u16),
        Column::I32(c) => c.push(v as i32),
        Column::U32(c) => c.push(v as u32),
        Column::F32(c) => c.push(v as f32),
        Column::F64(c) => c.push(v as f64),
    }
}
