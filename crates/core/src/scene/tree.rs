//! A format-neutral value tree with source lines, and a reader that validates it.
//!
//! TOML is parsed with spans (so every error names `file:line: key.path: …`); JSON with the
//! same schema is accepted too (serde_json keeps no spans, so JSON errors name the key path
//! only). Every table is read through [`Table`], which records the keys it was asked for, so
//! that unknown keys are reported with the closest known key as a suggestion.

use std::cell::RefCell;
use std::collections::HashSet;
use std::fmt;

use glam::Vec3;

/// An error in a scene file: which file, which line (when known), which key, what is wrong.
#[derive(Debug, Clone, PartialEq)]
pub struct SceneError {
    pub file: String,
    pub line: Option<usize>, // 1-based
    pub key: String,         // e.g. "light[2].power"; empty for file-level errors
    pub message: String,
}

impl fmt::Display for SceneError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(f, "{}", self.file)?;
        if let Some(l) = self.line {
            write!(f, ":{l}")?;
        }
        if self.key.is_empty() {
            write!(f, ": {}", self.message)
        } else {
            write!(f, ": {}: {}", self.key, self.message)
        }
    }
}

impl std::error::Error for SceneError {}

#[derive(Debug, Clone)]
pub enum Val {
    Int(i64),
    Float(f64),
    Str(String),
    Bool(bool),
    Array(Vec<Node>),
    Table(Vec<(String, Node)>),
    Other(&'static str),
}

#[derive(Debug, Clone)]
pub struct Node {
    pub val: Val,
    /// Byte offset in the source where the key (or element) stands, when known.
    pub offset: Option<usize>,
}

impl Val {
    fn type_name(&self) -> &'static str {
        match self {
            Val::Int(_) => "an integer",
            Val::Float(_) => "a float",
            Val::Str(_) => "a string",
            Val::Bool(_) => "a boolean",
            Val::Array(_) => "an array",
            Val::Table(_) => "a table",
            Val::Other(t) => t,
        }
    }
}

/// The source a tree was read from, to turn offsets into line numbers.
pub struct Source<'a> {
    pub file: String,
    pub text: &'a str,
}

impl Source<'_> {
    pub fn line_of(&self, offset: Option<usize>) -> Option<usize> {
        let o = offset?;
        Some(self.text[..o.min(self.text.len())].matches('\n').count() + 1)
    }
    pub fn error(&self, offset: Option<usize>, key: &str, message: impl Into<String>) -> SceneError {
        SceneError {
            file: self.file.clone(),
            line: self.line_of(offset),
            key: key.to_string(),
            message: message.into(),
        }
    }
}

/// Parses TOML (with spans) or JSON into a [`Node`].
pub fn parse(src: &Source, json: bool) -> Result<Node, SceneError> {
    if json {
        let v: serde_json::Value = serde_json::from_str(src.text).map_err(|e| SceneError {
            file: src.file.clone(),
            line: Some(e.line()),
            key: String::new(),
            message: format!("invalid JSON: {e}"),
        })?;
        Ok(from_json(&v))
    } else {
        let doc = toml::de::DeTable::parse(src.text).map_err(|e| {
            let msg = e.message().trim().to_string();
            src.error(e.span().map(|s| s.start), "", format!("invalid TOML: {msg}"))
        })?;
        let span = doc.span();
        Ok(from_toml_table(doc.get_ref(), Some(span.start)))
    }
}

fn from_toml_table(t: &toml::de::DeTable, offset: Option<usize>) -> Node {
    let mut entries: Vec<(String, Node)> = t
        .iter()
        .map(|(k, v)| {
            let mut n = from_toml(v.get_ref(), v.span().start);
            n.offset = Some(k.span().start);
            (k.get_ref().to_string(), n)
        })
        .collect();
    entries.sort_by_key(|(_, n)| n.offset);
    Node { val: Val::Table(entries), offset }
}

fn from_toml(v: &toml::de::DeValue, offset: usize) -> Node {
    use toml::de::DeValue as D;
    let val = match v {
        D::String(s) => Val::Str(s.to_string()),
        D::Integer(i) => match i64::from_str_radix(&i.as_str().replace('_', ""), i.radix()) {
            Ok(x) => Val::Int(x),
            Err(_) => Val::Other("an integer out of range"),
        },
        D::Float(f) => {
            let s = f.as_str().replace('_', "");
            let x = match s.trim_start_matches('+') {
                "inf" => f64::INFINITY,
                "-inf" => f64::NEG_INFINITY,
                "nan" | "-nan" => f64::NAN,
                t => t.parse().unwrap_or(f64::NAN),
            };
            Val::Float(x)
        }
        D::Boolean(b) => Val::Bool(*b),
        D::Datetime(_) => Val::Other("a datetime"),
        D::Array(a) => Val::Array(a.iter().map(|e| from_toml(e.get_ref(), e.span().start)).collect()),
        D::Table(t) => return from_toml_table(t, Some(offset)),
    };
    Node { val, offset: Some(offset) }
}

fn from_json(v: &serde_json::Value) -> Node {
    use serde_json::Value as J;
    let val = match v {
        J::Null => Val::Other("null"),
        J::Bool(b) => Val::Bool(*b),
        J::Number(n) => match n.as_i64() {
            Some(i) => Val::Int(i),
            None => Val::Float(n.as_f64().unwrap_or(f64::NAN)),
        },
        J::String(s) => Val::Str(s.clone()),
        J::Array(a) => Val::Array(a.iter().map(from_json).collect()),
        J::Object(o) => Val::Table(o.iter().map(|(k, v)| (k.clone(), from_json(v))).collect()),
    };
    Node { val, offset: None }
}

/// Levenshtein distance, for "did you mean" suggestions.
fn edit_distance(a: &str, b: &str) -> usize {
    let b: Vec<char> = b.chars().collect();
    let mut prev: Vec<usize> = (0..=b.len()).collect();
    for (i, ca) in a.chars().enumerate() {
        let mut cur = vec![i + 1; b.len() + 1];
        for (j, &cb) in b.iter().enumerate() {
            cur[j + 1] = (prev[j] + usize::from(ca != cb)).min(prev[j + 1] + 1).min(cur[j] + 1);
        }
        prev = cur;
    }
    prev[b.len()]
}

/// The closest of `known` to `key`, if it is close enough to be a plausible typo.
pub fn suggest<'k>(key: &str, known: impl IntoIterator<Item = &'k str>) -> Option<&'k str> {
    known
        .into_iter()
        .map(|k| (edit_distance(key, k), k))
        .filter(|(d, k)| *d <= 2.max(k.len() / 3))
        .min()
        .map(|(_, k)| k)
}

/// A table being read: records which keys were asked for, to report the others.
pub struct Table<'s, 'n> {
    pub src: &'s Source<'s>,
    pub path: String,
    pub offset: Option<usize>,
    entries: &'n [(String, Node)],
    asked: RefCell<Vec<&'static str>>,
}

/// A number with where it came from, for range errors.
pub struct At<T> {
    pub value: T,
    pub offset: Option<usize>,
    pub key: String,
}

impl<'s, 'n> Table<'s, 'n> {
    pub fn new(src: &'s Source<'s>, path: impl Into<String>, node: &'n Node) -> Result<Self, SceneError> {
        let path = path.into();
        match &node.val {
            Val::Table(entries) => {
                Ok(Table { src, path, offset: node.offset, entries, asked: RefCell::new(Vec::new()) })
            }
            v => Err(src.error(node.offset, &path, format!("expected a table, got {}", v.type_name()))),
        }
    }

    pub fn key_path(&self, key: &str) -> String {
        if self.path.is_empty() {
            key.to_string()
        } else {
            format!("{}.{key}", self.path)
        }
    }

    pub fn err(&self, key: &str, message: impl Into<String>) -> SceneError {
        let off = self.node(key).map(|n| n.offset).unwrap_or(self.offset);
        self.src.error(off, &self.key_path(key), message)
    }

    /// The error for a required key that is absent: a near-miss key (a typo) is named first.
    pub fn missing(&self, key: &str) -> SceneError {
        self.missing_msg(key, "missing (required)")
    }

    /// As [`Table::missing`], with a message saying what the key is for.
    pub fn missing_msg(&self, key: &str, message: &str) -> SceneError {
        let asked = self.asked.borrow();
        for (k, n) in self.entries {
            if !asked.contains(&k.as_str()) && suggest(k, [key]).is_some() {
                return self.src.error(n.offset, &self.key_path(k), format!("unknown key (did you mean `{key}`?)"));
            }
        }
        self.err(key, message)
    }

    fn node(&self, key: &str) -> Option<&'n Node> {
        self.entries.iter().find(|(k, _)| k == key).map(|(_, n)| n)
    }

    /// Looks a key up and marks it as known.
    pub fn get(&self, key: &'static str) -> Option<&'n Node> {
        self.asked.borrow_mut().push(key);
        self.node(key)
    }

    pub fn has(&self, key: &'static str) -> bool {
        self.get(key).is_some()
    }

    fn type_err(&self, key: &str, want: &str, node: &Node) -> SceneError {
        self.src.error(node.offset, &self.key_path(key), format!("expected {want}, got {}", node.val.type_name()))
    }

    pub fn f64_opt(&self, key: &'static str) -> Result<Option<At<f64>>, SceneError> {
        let Some(n) = self.get(key) else { return Ok(None) };
        let value = match n.val {
            Val::Int(i) => i as f64,
            Val::Float(x) => x,
            _ => return Err(self.type_err(key, "a number", n)),
        };
        Ok(Some(At { value, offset: n.offset, key: self.key_path(key) }))
    }

    /// A finite number (NaN and ±inf are errors unless `allow_inf`).
    pub fn num(&self, key: &'static str, default: Option<f64>) -> Result<f64, SceneError> {
        match self.f64_opt(key)? {
            Some(a) => {
                if a.value.is_nan() {
                    Err(self.err(key, "must be a number, got NaN"))
                } else if a.value.is_infinite() {
                    Err(self.err(key, format!("must be finite, got {}", a.value)))
                } else {
                    Ok(a.value)
                }
            }
            None => default.ok_or_else(|| self.missing(key)),
        }
    }

    /// A number that must satisfy `ok`, described by `range` in the error message.
    pub fn num_in(
        &self,
        key: &'static str,
        default: Option<f64>,
        range: &str,
        ok: impl Fn(f64) -> bool,
    ) -> Result<f64, SceneError> {
        let x = self.num(key, default)?;
        if ok(x) {
            Ok(x)
        } else {
            Err(self.err(key, format!("must be {range}, got {x}")))
        }
    }

    pub fn int_in(&self, key: &'static str, default: i64, lo: i64, hi: i64) -> Result<i64, SceneError> {
        let Some(n) = self.get(key) else { return Ok(default) };
        let x = match n.val {
            Val::Int(i) => i,
            Val::Float(f) if f.fract() == 0.0 && f.is_finite() => f as i64,
            _ => return Err(self.type_err(key, "an integer", n)),
        };
        if x < lo || x > hi {
            let range = if hi == i64::MAX { format!("≥ {lo}") } else { format!("in {lo} ..= {hi}") };
            return Err(self.err(key, format!("must be {range}, got {x}")));
        }
        Ok(x)
    }

    pub fn bool(&self, key: &'static str, default: bool) -> Result<bool, SceneError> {
        match self.get(key) {
            None => Ok(default),
            Some(Node { val: Val::Bool(b), .. }) => Ok(*b),
            Some(n) => Err(self.type_err(key, "true or false", n)),
        }
    }

    pub fn string(&self, key: &'static str) -> Result<Option<String>, SceneError> {
        match self.get(key) {
            None => Ok(None),
            Some(Node { val: Val::Str(s), .. }) => Ok(Some(s.clone())),
            Some(n) => Err(self.type_err(key, "a string", n)),
        }
    }

    /// A string that must be one of `choices`.
    pub fn choice(
        &self,
        key: &'static str,
        default: &'static str,
        choices: &[&'static str],
    ) -> Result<String, SceneError> {
        let s = self.string(key)?.unwrap_or_else(|| default.to_string());
        if choices.contains(&s.as_str()) {
            return Ok(s);
        }
        let list = choices.iter().map(|c| format!("\"{c}\"")).collect::<Vec<_>>().join(", ");
        let hint =
            suggest(&s, choices.iter().copied()).map(|c| format!(" (did you mean \"{c}\"?)")).unwrap_or_default();
        Err(self.err(key, format!("must be one of {list}, got \"{s}\"{hint}")))
    }

    /// Three finite numbers.
    pub fn vec3(&self, key: &'static str, default: Option<Vec3>) -> Result<Vec3, SceneError> {
        let Some(n) = self.get(key) else {
            return default.ok_or_else(|| self.missing(key));
        };
        let Val::Array(items) = &n.val else { return Err(self.type_err(key, "an array of 3 numbers", n)) };
        if items.len() != 3 {
            return Err(self.err(key, format!("expected an array of 3 numbers, got {} element(s)", items.len())));
        }
        let mut out = [0.0f32; 3];
        for (i, it) in items.iter().enumerate() {
            let x = match it.val {
                Val::Int(v) => v as f64,
                Val::Float(v) => v,
                _ => return Err(self.type_err(&format!("{key}[{i}]"), "a number", it)),
            };
            if !x.is_finite() {
                return Err(self.err(key, format!("element {i} must be a finite number, got {x}")));
            }
            out[i] = x as f32;
        }
        Ok(Vec3::from(out))
    }

    /// A colour: three finite numbers ≥ 0.
    pub fn color(&self, key: &'static str, default: Vec3) -> Result<Vec3, SceneError> {
        let c = self.vec3(key, Some(default))?;
        if c.min_element() < 0.0 {
            return Err(self.err(key, format!("colour components must be ≥ 0, got [{}, {}, {}]", c.x, c.y, c.z)));
        }
        Ok(c)
    }

    /// A direction: three numbers, not all zero; returned normalised.
    pub fn direction(&self, key: &'static str, default: Option<Vec3>) -> Result<Vec3, SceneError> {
        let d = self.vec3(key, default)?;
        let len = d.length();
        if !(len > 1e-12) || !len.is_finite() {
            return Err(self.err(key, "must be a non-zero direction, got [0, 0, 0]"));
        }
        // Already unit (as a saved scene writes it): keep the bits, so saving round-trips.
        if (len - 1.0).abs() < 1e-6 {
            return Ok(d);
        }
        Ok(d / len)
    }

    /// An array of tables (`[[light]]`), each as a node.
    pub fn array_of_tables(&self, key: &'static str) -> Result<&'n [Node], SceneError> {
        match self.get(key) {
            None => Ok(&[]),
            Some(Node { val: Val::Array(a), .. }) => Ok(a),
            Some(n) => Err(self.type_err(key, "an array of tables", n)),
        }
    }

    /// Errors on the first key that was never asked for, suggesting the closest known one.
    pub fn finish(&self) -> Result<(), SceneError> {
        let asked = self.asked.borrow();
        let known: HashSet<&str> = asked.iter().copied().collect();
        for (k, n) in self.entries {
            if !known.contains(k.as_str()) {
                let hint = match suggest(k, asked.iter().copied()) {
                    Some(s) => format!(" (did you mean `{s}`?)"),
                    None => {
                        let mut ks: Vec<&str> = known.iter().copied().collect();
                        ks.sort();
                        format!(" (known keys: {})", ks.join(", "))
                    }
                };
                return Err(self.src.error(n.offset, &self.key_path(k), format!("unknown key{hint}")));
            }
        }
        Ok(())
    }
}
