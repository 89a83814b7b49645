//! `floquet._floquet`: the Rust engine as a Python extension module. The Python package
//! (`python/floquet/__init__.py`) is the user's face; this module is the thin layer under
//! it: the command line's own facade (`floquet::api`), numpy arrays out, the GIL released
//! during a run, Ctrl-C turned into a stop of the run and a `KeyboardInterrupt`.

use faer::{c64, Mat};
use floquet::api::{self, Failure, KeyValue, Options};
use numpy::ndarray::{Array1, Array2, Array3};
use numpy::{Complex64, IntoPyArray};
use pyo3::exceptions::{PyException, PyKeyboardInterrupt, PyRuntimeError, PyValueError};
use pyo3::prelude::*;
use pyo3::types::PyDict;
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::mpsc;
use std::sync::Arc;
use std::time::Duration;

pyo3::create_exception!(
    _floquet,
    FloquetError,
    PyException,
    "A run of the engine failed."
);
pyo3::create_exception!(
    _floquet,
    CaseError,
    PyValueError,
    "A case or an option is not valid: the message names the file, the key and what was expected."
);
pyo3::create_exception!(
    _floquet,
    TrimError,
    FloquetError,
    "Newton's iteration did not converge; the result of the last iterate and its diagnosis travel with it."
);
pyo3::create_exception!(
    _floquet,
    NumericalError,
    FloquetError,
    "An integration went non-finite, or an eigenanalysis failed."
);

/// A failure as the exception its exit code stands for.
fn to_py(f: Failure) -> PyErr {
    match f.code {
        api::INPUT => CaseError::new_err(f.message),
        api::NOT_CONVERGED => TrimError::new_err(f.message),
        api::NUMERICAL => NumericalError::new_err(f.message),
        api::INTERRUPTED => PyKeyboardInterrupt::new_err(f.message),
        _ => FloquetError::new_err(f.message),
    }
}

/// `work` on a thread of its own, the GIL released; a signal Python sees meanwhile
/// (Ctrl-C) sets the stop flag and waits for the run to stop at its next chunk or Newton
/// iteration. Returns the work's value, or the signal's exception with the value the
/// stopped run still returned (a sweep's finished points).
fn interruptible<T: Send>(
    py: Python<'_>,
    work: impl FnOnce(&Arc<AtomicBool>) -> T + Send,
) -> Result<T, (PyErr, Option<T>)> {
    let stop = Arc::new(AtomicBool::new(false));
    std::thread::scope(|s| {
        let (tx, rx) = mpsc::channel();
        let flag = stop.clone();
        let handle = s.spawn(move || {
            let _ = tx.send(work(&flag));
        });
        let bug = || {
            PyRuntimeError::new_err(
                "the engine's thread ended without a result (a bug: please report it)",
            )
        };
        let mut rx = rx;
        loop {
            // The receiver is Send, not Sync: it goes into the GIL-free closure and back.
            let (got, back) = py.detach(move || (rx.recv_timeout(Duration::from_millis(50)), rx));
            rx = back;
            match got {
                Ok(v) => {
                    let _ = handle.join();
                    return Ok(v);
                }
                Err(mpsc::RecvTimeoutError::Disconnected) => {
                    // The thread panicked: join it here, so the panic does not resurface
                    // when the scope ends.
                    let _ = py.detach(move || handle.join());
                    return Err((bug(), None));
                }
                Err(mpsc::RecvTimeoutError::Timeout) => {
                    if let Err(e) = py.check_signals() {
                        stop.store(true, Ordering::SeqCst);
                        let (v, handle) = py.detach(move || (rx.recv().ok(), handle));
                        let _ = py.detach(move || handle.join());
                        return Err((e, v));
                    }
                }
            }
        }
    })
}

fn key_value(key: &str, v: &Bound<'_, PyAny>) -> PyResult<KeyValue> {
    if v.is_instance_of::<pyo3::types::PyBool>() {
        return Err(CaseError::new_err(format!(
            "{key}: expected a number, found a bool"
        )));
    }
    if let Ok(i) = v.extract::<i64>() {
        if v.is_instance_of::<pyo3::types::PyInt>() {
            return Ok(KeyValue::Int(i));
        }
    }
    match v.extract::<f64>() {
        Ok(f) if f.is_finite() => Ok(KeyValue::Float(f)),
        _ => {
            let shown = v.repr().map(|r| r.to_string()).unwrap_or_default();
            Err(CaseError::new_err(format!(
                "{key}: expected a finite number, found {shown}"
            )))
        }
    }
}

/// Every built-in case, as `floquet cases --json` prints it.
#[pyfunction]
fn cases_json() -> String {
    api::cases_json()
}

/// (label, text) of a case from a path, a built-in name or TOML text, with dotted keys set.
#[pyfunction]
fn load_case(
    source: &str,
    overrides: Vec<(String, Bound<'_, PyAny>)>,
) -> PyResult<(String, String)> {
    let ov = overrides
        .iter()
        .map(|(k, v)| Ok((k.clone(), key_value(k, v)?)))
        .collect::<PyResult<Vec<_>>>()?;
    api::load(source, &ov).map_err(to_py)
}

fn options(o: &Bound<'_, PyDict>) -> PyResult<Options> {
    fn get<'py, T: for<'a> FromPyObjectOwned<'py>>(
        o: &Bound<'py, PyDict>,
        k: &str,
    ) -> PyResult<Option<T>> {
        match o.get_item(k)? {
            None => Ok(None),
            Some(v) if v.is_none() => Ok(None),
            Some(v) => v.extract::<T>().map(Some).map_err(|e| {
                let e: PyErr = e.into();
                CaseError::new_err(format!("{k}: {e}"))
            }),
        }
    }
    Ok(Options {
        theory: get(o, "theory")?,
        workers: get(o, "workers")?.unwrap_or(0),
        integrator: get(o, "integrator")?,
        steps_per_rev: get(o, "steps_per_rev")?,
        rtol: get(o, "rtol")?,
        atol: get(o, "atol")?,
        jacobian: get(o, "jacobian")?,
        derivatives: get(o, "derivatives")?,
        solver: get(o, "solver")?,
        modes: get(o, "modes")?,
        linearization: get(o, "linearization")?,
        allow_large: get(o, "allow_large")?.unwrap_or(false),
    })
}

use pyo3::conversion::FromPyObjectOwned;

fn real(py: Python<'_>, m: &Mat<f64>) -> Py<PyAny> {
    let (r, c) = (m.nrows(), m.ncols());
    Array2::from_shape_fn((r, c), |(i, j)| m[(i, j)])
        .into_pyarray(py)
        .into_any()
        .unbind()
}

fn cx(z: c64) -> Complex64 {
    Complex64::new(z.re, z.im)
}

fn complex(py: Python<'_>, m: &Mat<c64>) -> Py<PyAny> {
    let (r, c) = (m.nrows(), m.ncols());
    Array2::from_shape_fn((r, c), |(i, j)| cx(m[(i, j)]))
        .into_pyarray(py)
        .into_any()
        .unbind()
}

fn complex_vec(py: Python<'_>, v: &[c64]) -> Py<PyAny> {
    Array1::from_iter(v.iter().map(|&z| cx(z)))
        .into_pyarray(py)
        .into_any()
        .unbind()
}

fn arrays<'py>(py: Python<'py>, m: &api::Matrices) -> PyResult<Bound<'py, PyDict>> {
    let d = PyDict::new(py);
    d.set_item("state_names", m.state_names.clone())?;
    d.set_item("monodromy", real(py, &m.monodromy))?;
    d.set_item("eftm", m.eftm.as_ref().map(|f| real(py, f)))?;
    d.set_item("eigenvalues", complex_vec(py, &m.eigenvalues))?;
    d.set_item("multipliers", complex_vec(py, &m.multipliers))?;
    d.set_item("right_vectors", complex(py, &m.right))?;
    d.set_item("left_vectors", complex(py, &m.left))?;
    if let Some(lin) = &m.linearization {
        let (psi, a, exact) = (&lin.azimuths, &lin.matrices, &lin.exact);
        let n = m.monodromy.nrows();
        let cube = Array3::from_shape_fn((a.len(), n, n), |(k, i, j)| a[k][(i, j)]);
        d.set_item("azimuths", Array1::from_vec(psi.clone()).into_pyarray(py))?;
        d.set_item("a_matrices", cube.into_pyarray(py))?;
        d.set_item("a_matrices_exact", *exact)?;
    }
    Ok(d)
}

/// A failure the result was still made for: (exit code, message).
type Late = Option<(u8, String)>;

/// (report JSON, arrays or None, failure (code, message) or None) of one analysis.
#[pyfunction]
fn analyze<'py>(
    py: Python<'py>,
    text: &str,
    label: &str,
    options: &Bound<'py, PyDict>,
) -> PyResult<(String, Option<Bound<'py, PyDict>>, Late)> {
    let o = self::options(options)?;
    let (text, label) = (text.to_string(), label.to_string());
    let out =
        interruptible(py, move |stop| api::analyze(&text, &label, &o, stop)).map_err(|(e, _)| e)?;
    let out = out.map_err(to_py)?;
    let a = match &out.matrices {
        Some(m) => Some(arrays(py, m)?),
        None => None,
    };
    Ok((out.json, a, out.failure.map(|f| (f.code, f.message))))
}

/// (sweep JSON, failure (code, message) or None) of a sweep of `key` over `values`.
#[pyfunction]
fn sweep(
    py: Python<'_>,
    text: &str,
    label: &str,
    key: &str,
    values: Vec<Bound<'_, PyAny>>,
    options: &Bound<'_, PyDict>,
) -> PyResult<(String, Late)> {
    let o = self::options(options)?;
    let vals = values
        .iter()
        .map(|v| key_value(key, v))
        .collect::<PyResult<Vec<_>>>()?;
    let (text, label, key) = (text.to_string(), label.to_string(), key.to_string());
    let out = match interruptible(py, move |stop| {
        api::sweep(&text, &label, &key, &vals, &o, stop)
    }) {
        Ok(v) => v,
        // Ctrl-C: the points finished travel with the KeyboardInterrupt.
        Err((e, Some(Ok((json, _))))) => {
            e.value(py).setattr("partial_json", json)?;
            return Err(e);
        }
        Err((e, _)) => return Err(e),
    };
    let (json, failure) = out.map_err(to_py)?;
    Ok((json, failure.map(|f| (f.code, f.message))))
}

#[pymodule]
fn _floquet(m: &Bound<'_, PyModule>) -> PyResult<()> {
    let py = m.py();
    m.add("FloquetError", py.get_type::<FloquetError>())?;
    m.add("CaseError", py.get_type::<CaseError>())?;
    m.add("TrimError", py.get_type::<TrimError>())?;
    m.add("NumericalError", py.get_type::<NumericalError>())?;
    m.add("EXIT_INPUT", api::INPUT)?;
    m.add("EXIT_NOT_CONVERGED", api::NOT_CONVERGED)?;
    m.add("EXIT_NUMERICAL", api::NUMERICAL)?;
    m.add("EXIT_INTERRUPTED", api::INTERRUPTED)?;
    m.add_function(wrap_pyfunction!(cases_json, m)?)?;
    m.add_function(wrap_pyfunction!(load_case, m)?)?;
    m.add_function(wrap_pyfunction!(analyze, m)?)?;
    m.add_function(wrap_pyfunction!(sweep, m)?)?;
    Ok(())
}
