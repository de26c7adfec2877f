//! # meshlight-py
//!
//! The Python module `meshlight._meshlight`, wrapped by the `meshlight`
//! package (crates/meshlight-py/python): PLY files read into numpy arrays
//! that own the Rust buffers (moved, never copied), written back
//! atomically, and rendered headless through the same pipeline as
//! `meshlight render`, so the same scene gives the same bytes. Every call
//! that reads, computes or renders releases the GIL and runs in the
//! module's own, fork-safe thread pool (`pool.rs`).
//!
//! It stays a layer on top: the core crates know nothing of Python.

mod elements;
mod mesh;
mod pool;
mod render;

use meshlight_pipeline::PipelineError;
use numpy::{IntoPyArray, PyArray2, PyArrayMethods};
use pyo3::exceptions::{PyOSError, PyRuntimeError, PyValueError};
use pyo3::prelude::*;
use pyo3::types::PyDict;

/// Big buffers (a 7.2M-triangle mesh's are 40 to 90 MB) on transparent huge
/// pages, as in the binary: a fault per 2 MiB instead of per 4 KiB. The
/// arrays handed to numpy are freed through Rust (their base owns the
/// `Vec`), so they go back to this allocator.
#[global_allocator]
static ALLOC: meshlight_alloc::HugePages = meshlight_alloc::HugePages;

pyo3::create_exception!(
    meshlight,
    PlyError,
    PyValueError,
    "A PLY file that cannot be read: `kind`, `line`, `byte_offset`, `element`, `property`."
);

pyo3::create_exception!(
    meshlight,
    FormatError,
    PyValueError,
    "An OBJ, STL or OFF file that cannot be read: `format`, `line`, `byte_offset`."
);

/// Another format's error as a [`FormatError`] with its place as attributes.
fn format_error(py: Python<'_>, e: &meshlight_formats::ForeignError) -> PyErr {
    let err = FormatError::new_err(e.to_string());
    let value = err.value(py);
    let _ = value.setattr("format", e.format.name());
    let (line, offset) = match e.place {
        meshlight_formats::Place::Line(l) => (Some(l), None),
        meshlight_formats::Place::Offset(o) => (None, Some(o)),
        meshlight_formats::Place::File => (None, None),
    };
    let _ = value.setattr("line", line);
    let _ = value.setattr("byte_offset", offset);
    err
}

/// The name of an enum value's variant (`UnexpectedEof` of
/// `UnexpectedEof { .. }`), for a `kind` attribute.
fn variant_name(debug: &str) -> String {
    debug
        .split(|c: char| !c.is_alphanumeric())
        .next()
        .unwrap_or("")
        .to_owned()
}

/// A PLY error as a [`PlyError`] with its place as attributes.
fn ply_error(py: Python<'_>, e: &meshlight_ply::Error) -> PyErr {
    let err = PlyError::new_err(e.to_string());
    let value = err.value(py);
    let l = &e.location;
    let _ = value.setattr("kind", variant_name(&format!("{:?}", e.kind)));
    let _ = value.setattr("line", l.line);
    let _ = value.setattr("byte_offset", l.offset);
    let _ = value.setattr("element", l.element.clone());
    let _ = value.setattr("row", l.row);
    let _ = value.setattr("property", l.property.clone());
    err
}

fn pipeline_error(py: Python<'_>, e: PipelineError) -> PyErr {
    match e {
        PipelineError::Ply(p) => ply_error(py, &p),
        PipelineError::Foreign(f) => format_error(py, &f),
        other => PyValueError::new_err(other.to_string()),
    }
}

/// Runs `f` with the GIL released, in the module's thread pool (or in one
/// of `threads` made for this call).
fn compute<T: Send>(
    py: Python<'_>,
    threads: Option<usize>,
    f: impl FnOnce() -> T + Send,
) -> PyResult<T> {
    py.detach(|| pool::run(threads, || catching(f)))
        .and_then(|r| r)
        .map_err(PyRuntimeError::new_err)
}

/// An I/O error of the reader or writer as the right `OSError` subclass
/// (`FileNotFoundError`, `IsADirectoryError`, `PermissionError`, ...),
/// with `errno`, `strerror` and `filename` set: Python's own
/// `OSError(errno, strerror, filename)` picks the subclass, and its text
/// names the path once ("[Errno 2] No such file or directory: 'a.ply'").
fn os_error(e: &meshlight_ply::Error) -> PyErr {
    let words = match &e.kind {
        meshlight_ply::ErrorKind::Io(w) => w.clone(),
        other => other.to_string(),
    };
    let file = e.path.as_ref().map(|p| p.display().to_string());
    match (e.os_error, file) {
        (Some(errno), Some(file)) => PyOSError::new_err((errno, words, file)),
        (Some(errno), None) => PyOSError::new_err((errno, words)),
        (None, _) => PyOSError::new_err(e.to_string()),
    }
}

/// Runs `f`, turning a panic inside it into an error in words: a bug of
/// meshlight's must reach Python as a `RuntimeError` that `except
/// Exception` catches, never as pyo3's `PanicException`.
fn catching<T>(f: impl FnOnce() -> T) -> Result<T, String> {
    std::panic::catch_unwind(std::panic::AssertUnwindSafe(f)).map_err(|p| panic_text(p.as_ref()))
}

/// A panic's payload in words.
fn panic_text(p: &(dyn std::any::Any + Send)) -> String {
    let what = meshlight_pipeline::panic_message(p);
    format!("internal error in meshlight (a bug; please report it): {what}")
}

/// A read-only numpy array that owns `data` (moved, not copied), shaped
/// (rows, cols).
fn owned<'py, T: numpy::Element>(
    py: Python<'py>,
    data: Vec<T>,
    cols: usize,
) -> PyResult<Bound<'py, PyArray2<T>>> {
    let rows = data.len() / cols.max(1);
    // The flat array is made read-only before the shaped view of it, so
    // that no view of the Rust buffer can be made writable again: numpy
    // allows `setflags(write=True)` only while some base is writable, and
    // the last base (rust-numpy's owner of the Vec) offers no buffer.
    let a = data.into_pyarray(py).reshape([rows, cols])?;
    freeze(a.as_any())?;
    Ok(a)
}

/// Marks a numpy array read-only (`a.setflags(write=False)`).
fn read_only(a: &Bound<'_, PyAny>) -> PyResult<()> {
    let kw = PyDict::new(a.py());
    kw.set_item("write", false)?;
    a.call_method("setflags", (), Some(&kw))?;
    Ok(())
}

/// Makes arrays that share Rust memory read-only for good: the array and
/// every array it is a view of (the items of a tuple, the values of a
/// dict). numpy lets `setflags(write=True)` through only while some base
/// is writable, and the last base, rust-numpy's owner of the `Vec`, offers
/// no buffer; so once the whole chain is read-only, it stays so.
fn freeze(a: &Bound<'_, PyAny>) -> PyResult<()> {
    if let Ok(d) = a.cast::<PyDict>() {
        return d.values().iter().try_for_each(|v| freeze(&v));
    }
    if let Ok(t) = a.cast::<pyo3::types::PyTuple>() {
        return t.iter().try_for_each(|v| freeze(&v));
    }
    let mut cur = a.clone();
    while cur.hasattr("setflags")? {
        read_only(&cur)?;
        let base = cur.getattr("base")?;
        if base.is_none() {
            break;
        }
        cur = base;
    }
    Ok(())
}

/// Sets the size of the thread pool the calls that follow use; 0 goes
/// back to the default (`MESHLIGHT_NUM_THREADS`, else `RAYON_NUM_THREADS`,
/// else `OMP_NUM_THREADS`, else the CPUs this process may use).
#[pyfunction]
fn set_num_threads(n: usize) {
    pool::set_threads(n);
}

/// The size of the thread pool the next call uses.
#[pyfunction]
fn get_num_threads() -> PyResult<usize> {
    let pool = pool::pool().map_err(PyRuntimeError::new_err)?;
    Ok(pool.current_num_threads())
}

/// For the tests only: panics inside meshlight's pool, so a test can see a
/// panic reach Python as `RuntimeError` (which `except Exception` catches),
/// never as pyo3's `PanicException`.
#[pyfunction]
fn _panic_in_pool(py: Python<'_>, message: &str) -> PyResult<()> {
    let message = message.to_owned();
    compute(py, None, move || -> () { panic!("{message}") })
}

#[pymodule]
fn _meshlight(m: &Bound<'_, PyModule>) -> PyResult<()> {
    // A batch frees and asks again for the same buffer sizes file after
    // file: a few freed big blocks are kept for that (Rust's own blocks
    // only; the interpreter's and numpy's malloc are left alone).
    meshlight_alloc::recycle_big_blocks();
    m.add_class::<mesh::Mesh>()?;
    m.add("PlyError", m.py().get_type::<PlyError>())?;
    m.add("FormatError", m.py().get_type::<FormatError>())?;
    m.add_function(wrap_pyfunction!(mesh::read, m)?)?;
    m.add_function(wrap_pyfunction!(mesh::vertex_normals, m)?)?;
    m.add_function(wrap_pyfunction!(mesh::estimate_normals, m)?)?;
    m.add_function(wrap_pyfunction!(mesh::_restore_mesh, m)?)?;
    m.add_function(wrap_pyfunction!(elements::read_elements, m)?)?;
    m.add_function(wrap_pyfunction!(elements::write_elements, m)?)?;
    m.add_function(wrap_pyfunction!(render::render_rgba, m)?)?;
    m.add_function(wrap_pyfunction!(render::render_png, m)?)?;
    m.add_function(wrap_pyfunction!(render::render_files_impl, m)?)?;
    m.add_function(wrap_pyfunction!(set_num_threads, m)?)?;
    m.add_function(wrap_pyfunction!(get_num_threads, m)?)?;
    m.add_function(wrap_pyfunction!(_panic_in_pool, m)?)?;
    Ok(())
}
