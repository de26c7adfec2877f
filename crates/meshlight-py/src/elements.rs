//! Every element and property of a file as numpy arrays (`read_elements`),
//! and such arrays written as a PLY file (`write_elements`, under
//! `meshlight.write`).

use std::path::PathBuf;

use meshlight_ply::{
    Column, ElementData, ElementDef, Format, Header, ListColumn, ListLengths, PlyData,
    PropertyData, PropertyDef, ReadOptions, ScalarType,
};
use numpy::{IntoPyArray, PyReadonlyArray1};
use pyo3::exceptions::{PyTypeError, PyValueError};
use pyo3::prelude::*;
use pyo3::types::{PyBytes, PyDict};

use crate::{compute, os_error, ply_error};

/// A column as a numpy array (moved).
fn column(py: Python<'_>, c: Column) -> Py<PyAny> {
    match c {
        Column::I8(v) => v.into_pyarray(py).into_any().unbind(),
        Column::U8(v) => v.into_pyarray(py).into_any().unbind(),
        Column::I16(v) => v.into_pyarray(py).into_any().unbind(),
        Column::U16(v) => v.into_pyarray(py).into_any().unbind(),
        Column::I32(v) => v.into_pyarray(py).into_any().unbind(),
        Column::U32(v) => v.into_pyarray(py).into_any().unbind(),
        Column::F32(v) => v.into_pyarray(py).into_any().unbind(),
        Column::F64(v) => v.into_pyarray(py).into_any().unbind(),
    }
}

/// An element's properties as a dict of numpy arrays (moved): scalars
/// (rows,), a list whose rows all have n items (rows, n), other lists
/// (offsets, values) with rows + 1 offsets.
pub fn element_dict(py: Python<'_>, e: ElementData) -> PyResult<Bound<'_, PyDict>> {
    let props = PyDict::new(py);
    for (def, values) in e.def.properties.iter().zip(e.properties) {
        let v: Py<PyAny> = match values {
            PropertyData::Scalar(c) => column(py, c),
            PropertyData::List(l) => match l.lengths {
                ListLengths::Fixed(n) => column(py, l.values)
                    .bind(py)
                    .call_method1("reshape", ((l.rows, n),))?
                    .unbind(),
                ListLengths::Offsets(o) => (o.into_pyarray(py), column(py, l.values))
                    .into_pyobject(py)?
                    .into_any()
                    .unbind(),
            },
        };
        props.set_item(&def.name, v)?;
    }
    Ok(props)
}

/// `read_elements(path_or_bytes, *, strict=False)`: every element and
/// property as numpy arrays in the file's own types, with no mesh
/// interpretation (see [`element_dict`]).
#[pyfunction]
#[pyo3(signature = (source, *, strict = false))]
pub fn read_elements<'py>(
    py: Python<'py>,
    source: &Bound<'py, PyAny>,
    strict: bool,
) -> PyResult<Bound<'py, PyDict>> {
    let opts = ReadOptions::new().with_strict(strict);
    let data = if let Ok(b) = source.cast::<PyBytes>() {
        let bytes = b.as_bytes();
        compute(py, None, || meshlight_ply::read(bytes, &opts))?.map_err(|e| ply_error(py, &e))?
    } else {
        let path: PathBuf = source.extract().map_err(|_| {
            PyTypeError::new_err("read_elements() takes a path (str or PathLike) or bytes")
        })?;
        let file = meshlight_ply::FileBytes::open(&path).map_err(|e| os_error(&e))?;
        compute(py, None, || meshlight_ply::read(&file, &opts))?
            .map_err(|e| ply_error(py, &e.with_path(&path)))?
    };
    let out = PyDict::new(py);
    for e in data.elements {
        let name = e.def.name.clone();
        out.set_item(name, element_dict(py, e)?)?;
    }
    Ok(out)
}

/// A PLY type name (classic or sized) and whether it was the sized one.
fn scalar_type(name: &str) -> PyResult<(ScalarType, bool)> {
    let t = ScalarType::from_name(name.as_bytes()).ok_or_else(|| {
        PyValueError::new_err(format!(
            "unknown PLY type {name:?}: char uchar short ushort int uint float double, or int8 .. float64"
        ))
    })?;
    Ok((t, t.sized_name() == name))
}

/// A 1-D numpy array of exactly `ty` as a column (copied).
fn to_column(a: &Bound<'_, PyAny>, ty: ScalarType) -> PyResult<Column> {
    fn get<T: numpy::Element + Copy>(a: &Bound<'_, PyAny>) -> PyResult<Vec<T>> {
        let r: PyReadonlyArray1<'_, T> = a.extract()?;
        Ok(r.as_slice()?.to_vec())
    }
    Ok(match ty {
        ScalarType::I8 => Column::I8(get(a)?),
        ScalarType::U8 => Column::U8(get(a)?),
        ScalarType::I16 => Column::I16(get(a)?),
        ScalarType::U16 => Column::U16(get(a)?),
        ScalarType::I32 => Column::I32(get(a)?),
        ScalarType::U32 => Column::U32(get(a)?),
        ScalarType::F32 => Column::F32(get(a)?),
        ScalarType::F64 => Column::F64(get(a)?),
    })
}

/// One property for [`write_elements`]: name, item type, list count type
/// (None for a scalar), the values (1-D, already of the item type), the
/// list's offsets (rows + 1, uint64) or its fixed length.
type PropSpec<'py> = (
    String,
    String,
    Option<String>,
    Bound<'py, PyAny>,
    Option<Bound<'py, PyAny>>,
    Option<usize>,
);

/// Writes elements as a PLY file, atomically (a temporary file renamed
/// into place). The Python side (`meshlight.write`) has chosen the types
/// and shaped the arrays.
#[pyfunction]
#[pyo3(signature = (path, format, elements, comments, obj_info))]
pub fn write_elements<'py>(
    py: Python<'py>,
    path: PathBuf,
    format: &str,
    elements: Vec<(String, u64, Vec<PropSpec<'py>>)>,
    comments: Vec<String>,
    obj_info: Vec<String>,
) -> PyResult<()> {
    let format = Format::from_keyword(format.as_bytes()).ok_or_else(|| {
        PyValueError::new_err(format!(
            "format must be \"ascii\", \"binary_little_endian\" or \"binary_big_endian\", not {format:?}"
        ))
    })?;
    let mut header = Header::new(format);
    header.comments = comments;
    header.obj_info = obj_info;
    let mut data = Vec::new();
    for (name, rows, props) in elements {
        let mut defs = Vec::new();
        let mut cols = Vec::new();
        for (pname, item, count, values, offsets, fixed) in props {
            let (item, item_sized) = scalar_type(&item)?;
            let values = to_column(&values, item)?;
            match count {
                None => {
                    let mut d = PropertyDef::scalar(&pname, item);
                    d.spelling.item_sized = item_sized;
                    defs.push(d);
                    cols.push(PropertyData::Scalar(values));
                }
                Some(count) => {
                    let (count, count_sized) = scalar_type(&count)?;
                    let mut d = PropertyDef::list(&pname, count, item);
                    d.spelling.item_sized = item_sized;
                    d.spelling.count_sized = count_sized;
                    let lengths = match (offsets, fixed) {
                        (Some(o), _) => {
                            let r: PyReadonlyArray1<'_, u64> = o.extract()?;
                            ListLengths::Offsets(r.as_slice()?.to_vec())
                        }
                        (None, Some(n)) => ListLengths::Fixed(n),
                        (None, None) => {
                            return Err(PyValueError::new_err(format!(
                                "list property {pname:?} of {name:?} has neither offsets nor a length"
                            )));
                        }
                    };
                    defs.push(d);
                    cols.push(PropertyData::List(ListColumn {
                        lengths,
                        values,
                        rows: rows as usize,
                    }));
                }
            }
        }
        data.push(ElementData {
            def: ElementDef {
                name,
                count: rows,
                properties: defs,
            },
            properties: cols,
        });
    }
    header.elements = data.iter().map(|e| e.def.clone()).collect();
    let data = PlyData {
        header,
        elements: data,
        warnings: Vec::new(),
    };
    compute(py, None, || meshlight_ply::write_file(&data, format, &path))?.map_err(|e| {
        if matches!(e.kind, meshlight_ply::ErrorKind::Io(_)) {
            os_error(&e)
        } else {
            ply_error(py, &e)
        }
    })
}
