//! `lbmdem._native`: the Rust half of the `lbmdem` Python module (pyo3, abi3 >= 3.11).
//!
//! It holds `Bridge` (bridge.rs: one coupled session with `lbm-server serve` over
//! iceoryx2), the protocol version, the error type, the search for the `lbm-server`
//! executable and the reading of a scene: what every DEM module of the package
//! (lbmdem.yade, lbmdem.lammps) shares.

mod bridge;

use std::path::{Path, PathBuf};

use pyo3::create_exception;
use pyo3::exceptions::PyRuntimeError;
use pyo3::intern;
use pyo3::prelude::*;

create_exception!(lbmdem, LbmdemError, PyRuntimeError, "Error raised by lbmdem (server not found, protocol mismatch, peer gone, ...).");

/// Directory of the installed `lbmdem` package (the folder holding `__init__.py` and this
/// extension), where build_plugin.sh puts a copy of `lbm-server`.
fn package_dir(py: Python<'_>) -> PyResult<PathBuf> {
    let file: PathBuf = py.import("lbmdem")?.getattr(intern!(py, "__file__"))?.extract()?;
    Ok(file.parent().map(Path::to_path_buf).unwrap_or_default())
}

/// Finds the `lbm-server` executable: `$LBMDEM_SERVER` if set (it must then name an
/// executable file), else `lbm-server` in the lbmdem package directory, else the first
/// `lbm-server` on `PATH` (protocol::client::find_server). Raises `LbmdemError` listing
/// the places tried.
#[pyfunction]
pub(crate) fn server_path(py: Python<'_>) -> PyResult<PathBuf> {
    protocol::client::find_server(Some(&package_dir(py)?)).map_err(LbmdemError::new_err)
}

/// `(toml_text, scene_dir)` of a scene given as TOML text or as the path of a file
/// (protocol::client::scene_text: text when it holds a line break or starts with `[`).
#[pyfunction]
fn scene_text(scene: &str) -> PyResult<(String, PathBuf)> {
    protocol::client::scene_text(scene).map_err(|e| LbmdemError::new_err(e.to_string()))
}

#[pymodule]
fn _native(m: &Bound<'_, PyModule>) -> PyResult<()> {
    m.add("PROTOCOL_VERSION", protocol::PROTOCOL_VERSION)?;
    m.add("LbmdemError", m.py().get_type::<LbmdemError>())?;
    m.add("FLAG_DIAGNOSTICS", protocol::wire::FLAG_DIAGNOSTICS)?;
    m.add("FLAG_FRAME", protocol::wire::FLAG_FRAME)?;
    m.add("FLAG_ANALYSIS", protocol::wire::FLAG_ANALYSIS)?;
    m.add("FLAG_CHECKPOINT", protocol::wire::FLAG_CHECKPOINT)?;
    m.add_function(wrap_pyfunction!(server_path, m)?)?;
    m.add_function(wrap_pyfunction!(scene_text, m)?)?;
    m.add_class::<bridge::Bridge>()?;
    Ok(())
}
