//! `lbmdem._native`: the Rust half of the `lbmdem` Python module (pyo3, abi3 >= 3.11).
//!
//! It holds `Bridge` (bridge.rs: one coupled session with `lbm-server serve` over
//! iceoryx2), the protocol version, the error type, and the search for the `lbm-server`
//! executable.

mod bridge;

use std::os::unix::fs::PermissionsExt;
use std::path::{Path, PathBuf};

use pyo3::create_exception;
use pyo3::exceptions::PyRuntimeError;
use pyo3::intern;
use pyo3::prelude::*;

create_exception!(lbmdem, LbmdemError, PyRuntimeError, "Error raised by lbmdem (server not found, protocol mismatch, peer gone, ...).");

/// Name of the solver executable that `server_path` looks for.
const SERVER_EXE: &str = "lbm-server";
/// Environment variable that names the solver executable explicitly.
const SERVER_ENV: &str = "LBMDEM_SERVER";

fn is_executable_file(path: &Path) -> bool {
    std::fs::metadata(path).is_ok_and(|m| m.is_file() && m.permissions().mode() & 0o111 != 0)
}

/// Directory of the installed `lbmdem` package (the folder holding `__init__.py` and this
/// extension), where build_plugin.sh puts a copy of `lbm-server`.
fn package_dir(py: Python<'_>) -> PyResult<PathBuf> {
    let file: PathBuf = py.import("lbmdem")?.getattr(intern!(py, "__file__"))?.extract()?;
    Ok(file.parent().map(Path::to_path_buf).unwrap_or_default())
}

/// Finds the `lbm-server` executable: `$LBMDEM_SERVER` if set (it must then name an
/// executable file: a wrong explicit choice is an error, not a reason to pick another
/// binary), else `lbm-server` in the lbmdem package directory, else the first `lbm-server`
/// on `PATH`. Raises `LbmdemError` listing the places tried.
#[pyfunction]
pub(crate) fn server_path(py: Python<'_>) -> PyResult<PathBuf> {
    if let Some(explicit) = std::env::var_os(SERVER_ENV).filter(|v| !v.is_empty()) {
        let path = PathBuf::from(&explicit);
        if is_executable_file(&path) {
            return Ok(path);
        }
        return Err(LbmdemError::new_err(format!("{SERVER_ENV}={} is not an executable file", path.display())));
    }
    let mut tried = vec![format!("${SERVER_ENV} (not set)")];
    let beside = package_dir(py)?.join(SERVER_EXE);
    if is_executable_file(&beside) {
        return Ok(beside);
    }
    tried.push(beside.display().to_string());
    let path_var = std::env::var_os("PATH").unwrap_or_default();
    for dir in std::env::split_paths(&path_var) {
        let candidate = dir.join(SERVER_EXE);
        if is_executable_file(&candidate) {
            return Ok(candidate);
        }
    }
    tried.push(format!("{SERVER_EXE} on PATH ({})", path_var.to_string_lossy()));
    Err(LbmdemError::new_err(format!(
        "cannot find the {SERVER_EXE} executable; tried: {} (build and install it with \
         scripts/build_plugin.sh, or set {SERVER_ENV})",
        tried.join("; ")
    )))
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
    m.add_class::<bridge::Bridge>()?;
    Ok(())
}
