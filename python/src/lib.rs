//! `respmap._respmap`: the engine for the Python package `respmap` (python/respmap/). It
//! runs the CLI's own commands in-process on the CLI's code paths — so a map written from
//! Python has the CLI's bytes — without the GIL, on a thread of its own while the caller's
//! thread watches for Ctrl-C and reports progress; and it turns the engine's typed errors
//! into `SpecError` (bad input, with the key), `OSError` (files) and `RuntimeError`.

use std::time::Duration;

use clap::Parser;
use pyo3::create_exception;
use pyo3::exceptions::{PyKeyboardInterrupt, PyOSError, PyRuntimeError, PyValueError};
use pyo3::prelude::*;
use pyo3::types::{PyBool, PyDict, PyFloat, PyInt, PyList, PyString, PyTuple};
use respmap::error::Error;
use respmap::jobs::host;

#[global_allocator]
static GLOBAL: mimalloc::MiMalloc = mimalloc::MiMalloc;

/// How often the caller's thread looks for Ctrl-C and reports progress.
const POLL: Duration = Duration::from_millis(50);

create_exception!(
    _respmap,
    SpecError,
    PyValueError,
    "Bad input: a spec key or an argument; `.key` names it."
);

/// The engine's error as the Python exception it is.
fn to_py(py: Python<'_>, e: Error) -> PyErr {
    match &e {
        Error::Input { key, .. } => {
            let err = SpecError::new_err(e.chain());
            let _ = err.value(py).setattr("key", key.clone());
            err
        }
        Error::File { .. } => PyOSError::new_err(e.chain()),
        Error::Interrupted => PyKeyboardInterrupt::new_err(e.chain()),
        Error::Internal(_) => PyRuntimeError::new_err(e.chain()),
    }
}

/// Runs `work` on a thread of its own without the GIL; every [`POLL`] the caller's thread
/// checks for signals (Ctrl-C: the work is asked to stop, waited for and the signal's
/// exception raised) and calls `progress(points_done)`.
fn watched<T: Send>(
    py: Python<'_>,
    progress: Option<&Bound<'_, PyAny>>,
    work: impl FnOnce() -> respmap::error::Result<T> + Send,
) -> PyResult<T> {
    host::reset();
    let out = std::thread::scope(|s| {
        let handle = s.spawn(work);
        loop {
            py.allow_threads(|| {
                let t0 = std::time::Instant::now();
                while !handle.is_finished() && t0.elapsed() < POLL {
                    std::thread::sleep(Duration::from_millis(2));
                }
            });
            if handle.is_finished() {
                break;
            }
            let seen = py
                .check_signals()
                .and_then(|()| progress.map_or(Ok(()), |p| p.call1((host::done(),)).map(|_| ())));
            if let Err(e) = seen {
                host::stop();
                py.allow_threads(|| {
                    let _ = handle.join();
                });
                return Err(e);
            }
        }
        let r = handle
            .join()
            .map_err(|_| PyRuntimeError::new_err("respmap: the run panicked"))?;
        if let Some(p) = progress {
            p.call1((host::done(),))?;
        }
        r.map_err(|e| to_py(py, e))
    });
    host::reset();
    out
}

/// Runs `respmap ARGS…` in-process (a pool of `threads` workers, or one per core). Raises
/// SpecError, OSError, KeyboardInterrupt (after Ctrl-C; nothing is left half-written) or
/// RuntimeError; a bad command line is a SpecError naming the flag.
#[pyfunction]
#[pyo3(signature = (args, threads=None, progress=None))]
fn cli(
    py: Python<'_>,
    args: Vec<String>,
    threads: Option<usize>,
    progress: Option<Bound<'_, PyAny>>,
) -> PyResult<()> {
    let argv = std::iter::once("respmap".to_string()).chain(args);
    let parsed = respmap::cli::Cli::try_parse_from(argv).map_err(|e| {
        to_py(
            py,
            Error::input("arguments", e.to_string().trim().to_string()),
        )
    })?;
    let mut builder = rayon::ThreadPoolBuilder::new();
    if let Some(n) = threads {
        if n == 0 {
            return Err(to_py(py, Error::input("threads", "must be at least 1")));
        }
        builder = builder.num_threads(n);
    }
    let pool = builder
        .build()
        .map_err(|e| PyRuntimeError::new_err(format!("worker pool: {e}")))?;
    watched(py, progress.as_ref(), move || {
        pool.install(|| respmap::cli::main_with(parsed))
    })
}

/// The plan of the spec at `path`: its points, axes, jobs and estimate, as a dict.
#[pyfunction]
fn plan(py: Python<'_>, path: &str) -> PyResult<Py<PyDict>> {
    let plan = respmap::spec::SpecFile::read(path)
        .and_then(|sf| respmap::plan::Plan::new(&sf, respmap::plan::DEFAULT_MAX_POINTS))
        .map_err(|e| to_py(py, e))?;
    let d = PyDict::new(py);
    d.set_item("name", &plan.name)?;
    d.set_item("points", plan.total)?;
    let axes = PyList::empty(py);
    for a in &plan.axes {
        let ax = PyDict::new(py);
        ax.set_item("key", &a.key)?;
        ax.set_item("spacing", a.spacing)?;
        ax.set_item("len", a.len())?;
        match &a.values {
            respmap::plan::AxisValues::Param(_, v) | respmap::plan::AxisValues::Own(_, _, v) => {
                ax.set_item("values", v.clone())?
            }
            respmap::plan::AxisValues::Layout(v) => ax.set_item("values", v.clone())?,
            _ => ax.set_item("values", a.describe())?,
        }
        axes.append(ax)?;
    }
    d.set_item("axes", axes)?;
    let jobs: Vec<&str> = respmap::jobs::run::stems(&plan);
    d.set_item("jobs", jobs)?;
    let est = plan.estimate();
    let e = PyDict::new(py);
    e.set_item("core_seconds", est.core_seconds)?;
    e.set_item("fixed_seconds", est.fixed_seconds)?;
    e.set_item("bytes", est.bytes)?;
    d.set_item("estimate", e)?;
    d.set_item("text", plan.to_string())?;
    Ok(d.unbind())
}

/// The swept values of grid point `index` of the spec at `path`, by axis key (the values
/// `simulate --set` takes).
#[pyfunction]
fn point(py: Python<'_>, path: &str, index: u64) -> PyResult<Py<PyDict>> {
    let plan = respmap::spec::SpecFile::read(path)
        .and_then(|sf| respmap::plan::Plan::new(&sf, respmap::plan::DEFAULT_MAX_POINTS))
        .map_err(|e| to_py(py, e))?;
    if index >= plan.total {
        let err = SpecError::new_err(format!(
            "point: {index} is not a grid point of {path}; it has {} (0 … {})",
            plan.total,
            plan.total.saturating_sub(1)
        ));
        let _ = err.value(py).setattr("key", "point");
        return Err(err);
    }
    let p = plan.point(index);
    let d = PyDict::new(py);
    for a in &plan.axes {
        match &a.values {
            respmap::plan::AxisValues::Param(q, _) => d.set_item(&a.key, p.values[q.index()])?,
            respmap::plan::AxisValues::Own(slot, _, _) => d.set_item(&a.key, p.values[*slot])?,
            respmap::plan::AxisValues::Layout(_) => d.set_item(&a.key, &p.layout)?,
            respmap::plan::AxisValues::Law(_) => d.set_item(&a.key, p.law.name())?,
            respmap::plan::AxisValues::Sensor(_) => d.set_item(&a.key, p.sensor.name())?,
        }
    }
    Ok(d.unbind())
}

/// A TOML value of a Python value (dict, list, tuple, str, int, float, bool).
fn toml_value(key: &str, v: &Bound<'_, PyAny>) -> PyResult<toml::Value> {
    if v.is_instance_of::<PyBool>() {
        return Ok(toml::Value::Boolean(v.extract()?));
    }
    if v.is_instance_of::<PyInt>() {
        return Ok(toml::Value::Integer(v.extract()?));
    }
    if v.is_instance_of::<PyFloat>() {
        return Ok(toml::Value::Float(v.extract()?));
    }
    if v.is_instance_of::<PyString>() {
        return Ok(toml::Value::String(v.extract()?));
    }
    if let Ok(d) = v.downcast::<PyDict>() {
        let mut t = toml::Table::new();
        for (k, x) in d.iter() {
            let k: String = k
                .extract()
                .map_err(|_| SpecError::new_err(format!("{key}: a spec's keys are strings")))?;
            let sub = if key.is_empty() {
                k.clone()
            } else {
                format!("{key}.{k}")
            };
            t.insert(k, toml_value(&sub, &x)?);
        }
        return Ok(toml::Value::Table(t));
    }
    if v.is_instance_of::<PyList>() || v.is_instance_of::<PyTuple>() {
        let items: Vec<Bound<'_, PyAny>> = v.try_iter()?.collect::<PyResult<_>>()?;
        let mut out = vec![];
        for (i, x) in items.iter().enumerate() {
            out.push(toml_value(&format!("{key}[{i}]"), x)?);
        }
        return Ok(toml::Value::Array(out));
    }
    let err = SpecError::new_err(format!(
        "{key}: {} is not a spec value (a dict, list, str, int, float or bool)",
        v.get_type().name()?
    ));
    let _ = err.value(v.py()).setattr("key", key);
    Err(err)
}

/// `v` as an inline TOML value (tables as `{ k = v, … }`), the order of every table kept.
fn inline(v: &toml::Value) -> String {
    match v {
        toml::Value::Array(a) => {
            let items: Vec<String> = a.iter().map(inline).collect();
            format!("[{}]", items.join(", "))
        }
        toml::Value::Table(t) => {
            let items: Vec<String> = t
                .iter()
                .map(|(k, x)| format!("{} = {}", key_text(k), inline(x)))
                .collect();
            format!("{{ {} }}", items.join(", "))
        }
        scalar => scalar.to_string(),
    }
}

/// A key as TOML writes it: bare where it can be, else quoted.
fn key_text(k: &str) -> String {
    let bare = !k.is_empty()
        && k.chars()
            .all(|c| c.is_ascii_alphanumeric() || c == '_' || c == '-');
    if bare {
        k.to_string()
    } else {
        toml::Value::String(k.to_string()).to_string()
    }
}

/// The TOML text of a spec given as a dict: its plain values first, then one `[table]` per
/// dict, each table's entries in the dict's order as inline values — the order of the
/// `[sweep]` axes is the order of the grid.
#[pyfunction]
fn toml_of(spec: &Bound<'_, PyDict>) -> PyResult<String> {
    let toml::Value::Table(t) = toml_value("", spec.as_any())? else {
        unreachable!("a dict is a table")
    };
    let mut text = String::new();
    for (k, v) in t.iter().filter(|(_, v)| !v.is_table()) {
        text.push_str(&format!("{} = {}\n", key_text(k), inline(v)));
    }
    for (k, v) in t.iter() {
        if let toml::Value::Table(sub) = v {
            text.push_str(&format!("[{}]\n", key_text(k)));
            for (sk, sv) in sub {
                text.push_str(&format!("{} = {}\n", key_text(sk), inline(sv)));
            }
        }
    }
    Ok(text)
}

#[pymodule]
fn _respmap(m: &Bound<'_, PyModule>) -> PyResult<()> {
    m.add("SpecError", m.py().get_type::<SpecError>())?;
    m.add("__version__", env!("CARGO_PKG_VERSION"))?;
    m.add("ENGINE_VERSION", respmap::ENGINE_VERSION)?;
    m.add_function(wrap_pyfunction!(cli, m)?)?;
    m.add_function(wrap_pyfunction!(plan, m)?)?;
    m.add_function(wrap_pyfunction!(point, m)?)?;
    m.add_function(wrap_pyfunction!(toml_of, m)?)?;
    Ok(())
}
