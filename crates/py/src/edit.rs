//! Dotted paths into a scene's TOML document: "render.width", "material.0.shininess",
//! "light.1.power" (plural `materials`/`lights`/`objects` accepted too), and conversion of
//! values between Python and TOML.

use pyo3::exceptions::PyValueError;
use pyo3::prelude::*;
use pyo3::types::{PyBool, PyDict, PyFloat, PyInt, PyList, PyString, PyTuple};
use toml::{Table, Value};

fn canonical(seg: &str) -> &str {
    match seg {
        "materials" => "material",
        "lights" => "light",
        "objects" => "object",
        s => s,
    }
}

pub fn get<'a>(t: &'a Table, path: &str) -> Result<&'a Value, String> {
    let mut segs = path.split('.');
    let first = canonical(segs.next().unwrap_or(""));
    let mut cur = t.get(first).ok_or_else(|| format!("{path}: no key {first:?}"))?;
    for s in segs {
        cur = match cur {
            Value::Table(t) => t.get(s).ok_or_else(|| format!("{path}: no key {s:?}"))?,
            Value::Array(a) => {
                let i: usize = s.parse().map_err(|_| format!("{path}: {s:?} is not an index"))?;
                a.get(i).ok_or_else(|| format!("{path}: index {i} out of range (length {})", a.len()))?
            }
            _ => return Err(format!("{path}: {s:?} is inside a value that is not a table")),
        };
    }
    Ok(cur)
}

pub fn set(t: &mut Table, path: &str, value: Value) -> Result<(), String> {
    let segs: Vec<&str> = path.split('.').collect();
    let (last, init) = segs.split_last().ok_or_else(|| "empty path".to_string())?;
    if init.is_empty() {
        t.insert(canonical(last).to_string(), value);
        return Ok(());
    }
    let first = canonical(init[0]);
    let mut cur = t.entry(first.to_string()).or_insert_with(|| Value::Table(Table::new()));
    for s in &init[1..] {
        cur = match cur {
            Value::Table(t) => t.entry(s.to_string()).or_insert_with(|| Value::Table(Table::new())),
            Value::Array(a) => {
                let i: usize = s.parse().map_err(|_| format!("{path}: {s:?} is not an index"))?;
                let n = a.len();
                a.get_mut(i).ok_or_else(|| format!("{path}: index {i} out of range (length {n})"))?
            }
            _ => return Err(format!("{path}: {s:?} is inside a value that is not a table")),
        };
    }
    match cur {
        Value::Table(t) => {
            t.insert(last.to_string(), value);
            Ok(())
        }
        _ => Err(format!("{path}: the parent is not a table")),
    }
}

pub fn from_py(v: &Bound<'_, PyAny>) -> PyResult<Value> {
    if v.is_instance_of::<PyBool>() {
        return Ok(Value::Boolean(v.extract()?));
    }
    if v.is_instance_of::<PyInt>() {
        return Ok(Value::Integer(v.extract()?));
    }
    if v.is_instance_of::<PyFloat>() {
        return Ok(Value::Float(v.extract()?));
    }
    if v.is_instance_of::<PyString>() {
        return Ok(Value::String(v.extract()?));
    }
    if let Ok(d) = v.cast::<PyDict>() {
        let mut t = Table::new();
        for (k, x) in d.iter() {
            t.insert(k.extract::<String>()?, from_py(&x)?);
        }
        return Ok(Value::Table(t));
    }
    if v.is_instance_of::<PyList>() || v.is_instance_of::<PyTuple>() || v.hasattr("tolist")? {
        let seq = if v.hasattr("tolist")? { v.call_method0("tolist")? } else { v.clone() };
        if !(seq.is_instance_of::<PyList>() || seq.is_instance_of::<PyTuple>()) {
            return from_py(&seq); // numpy scalar
        }
        let mut out = Vec::new();
        for x in seq.try_iter()? {
            out.push(from_py(&x?)?);
        }
        return Ok(Value::Array(out));
    }
    if let Ok(x) = v.extract::<f64>() {
        return Ok(Value::Float(x));
    }
    Err(PyValueError::new_err(format!("cannot store a {} in a scene", v.get_type().name()?)))
}

pub fn to_py<'py>(py: Python<'py>, v: &Value) -> PyResult<Bound<'py, PyAny>> {
    Ok(match v {
        Value::String(s) => PyString::new(py, s).into_any(),
        Value::Integer(i) => i.into_pyobject(py)?.into_any(),
        Value::Float(f) => f.into_pyobject(py)?.into_any(),
        Value::Boolean(b) => PyBool::new(py, *b).to_owned().into_any(),
        Value::Datetime(d) => PyString::new(py, &d.to_string()).into_any(),
        Value::Array(a) => {
            let items: Vec<Bound<'py, PyAny>> = a.iter().map(|x| to_py(py, x)).collect::<PyResult<_>>()?;
            PyList::new(py, items)?.into_any()
        }
        Value::Table(t) => {
            let d = PyDict::new(py);
            for (k, x) in t {
                d.set_item(k, to_py(py, x)?)?;
            }
            d.into_any()
        }
    })
}
