//! `--set path=value` overrides: edits of the scene document before it is loaded, so every
//! override passes the same validation as the file itself.
//!
//! A path is dot-separated keys and array indices: `render.width`, `camera.fov`,
//! `materials.0.shininess`, `light.1.position`. The arrays of tables may be named in the
//! singular (as in the file: `material`, `light`, `object`) or the plural. A value is read as
//! a TOML value (`64`, `0.5`, `[1, 2, 3]`, `true`, `"text"`); anything that is not valid TOML
//! is taken as a string, so `model=phong` needs no quotes. A key that does not exist yet is
//! added (the loader then rejects it if the format does not know it, with a suggestion); an
//! index past the end of an array, or a key inside a number, is an error here.

use std::fmt;
use std::path::{Path, PathBuf};

use super::tree::SceneError;
use super::{load_str, Format, Scene};

/// One `path=value` override.
#[derive(Debug, Clone, PartialEq)]
pub struct Assignment {
    pub path: String,
    pub value: String,
}

impl fmt::Display for Assignment {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(f, "{}={}", self.path, self.value)
    }
}

impl std::str::FromStr for Assignment {
    type Err = String;
    /// `path=value`; the value may itself contain `=`.
    fn from_str(s: &str) -> Result<Self, String> {
        match s.split_once('=') {
            Some((p, v)) if !p.trim().is_empty() => {
                Ok(Assignment { path: p.trim().to_string(), value: v.trim().to_string() })
            }
            _ => Err(format!("\"{s}\": expected path=value, e.g. materials.0.shininess=64")),
        }
    }
}

/// The text value as TOML (`64` → integer, `[1, 2, 3]` → array), else as a string.
pub fn parse_value(s: &str) -> toml::Value {
    match format!("v = {s}").parse::<toml::Table>() {
        Ok(mut t) => t.remove("v").unwrap_or_else(|| toml::Value::String(s.to_string())),
        Err(_) => toml::Value::String(s.to_string()),
    }
}

/// The file's key for the first path segment: plural names of the arrays of tables map to
/// the singular the format uses.
fn top_key(doc: &toml::Table, seg: &str) -> String {
    let singular = match seg {
        "materials" => "material",
        "lights" => "light",
        "objects" => "object",
        s => s,
    };
    if doc.contains_key(seg) {
        seg.to_string()
    } else {
        singular.to_string()
    }
}

/// Sets `path` to `value` in the document.
pub fn apply(doc: &mut toml::Table, path: &str, value: toml::Value) -> Result<(), String> {
    let segs: Vec<&str> = path.split('.').collect();
    if segs.iter().any(|s| s.is_empty()) {
        return Err(format!("{path}: empty path segment"));
    }
    let first = top_key(doc, segs[0]);
    if segs.len() == 1 {
        doc.insert(first, value);
        return Ok(());
    }
    let mut cur = doc.entry(first.clone()).or_insert_with(|| toml::Value::Table(toml::Table::new()));
    let mut at = first;
    for (k, seg) in segs[1..].iter().enumerate() {
        let last = k + 2 == segs.len();
        cur = match cur {
            toml::Value::Array(a) => {
                let i: usize =
                    seg.parse().map_err(|_| format!("{path}: `{at}` is an array: expected an index, got \"{seg}\""))?;
                let n = a.len();
                let slot = a.get_mut(i).ok_or_else(|| {
                    if n == 0 {
                        format!("{path}: `{at}` has no entries")
                    } else {
                        format!(
                            "{path}: index {i} is out of range: `{at}` has {n} entr{} (0 ..= {})",
                            if n == 1 { "y" } else { "ies" },
                            n - 1
                        )
                    }
                })?;
                if last {
                    *slot = value;
                    return Ok(());
                }
                slot
            }
            toml::Value::Table(t) => {
                if last {
                    t.insert(seg.to_string(), value);
                    return Ok(());
                }
                t.entry(seg.to_string()).or_insert_with(|| toml::Value::Table(toml::Table::new()))
            }
            other => return Err(format!("{path}: `{at}` is {}, not a table or an array", other.type_str())),
        };
        at = format!("{at}.{seg}");
    }
    Ok(())
}

/// A scene file's text, read once, to be loaded with different overrides.
#[derive(Debug, Clone)]
pub struct SceneText {
    pub text: String,
    /// Names the scene in errors.
    pub file: String,
    pub format: Format,
    /// Where relative mesh paths resolve.
    pub base_dir: Option<PathBuf>,
    pub source: Option<PathBuf>,
}

impl SceneText {
    pub fn read(path: &Path) -> Result<SceneText, SceneError> {
        let file = path.display().to_string();
        let text = std::fs::read_to_string(path).map_err(|e| SceneError {
            file: file.clone(),
            line: None,
            key: String::new(),
            message: format!("cannot read scene file: {e}"),
        })?;
        let json = path.extension().is_some_and(|e| e.eq_ignore_ascii_case("json"));
        Ok(SceneText {
            text,
            file,
            format: if json { Format::Json } else { Format::Toml },
            base_dir: path.parent().map(Path::to_path_buf),
            source: Some(path.to_path_buf()),
        })
    }

    pub fn from_str(text: &str, file: &str) -> SceneText {
        SceneText { text: text.to_string(), file: file.to_string(), format: Format::Toml, base_dir: None, source: None }
    }

    /// Loads the scene with the overrides applied in order. An error that the file has without
    /// them is reported as the file's (with its line); one the overrides cause names them.
    pub fn load(&self, sets: &[Assignment]) -> Result<Scene, SceneError> {
        let plain = || {
            load_str(&self.text, &self.file, self.format, self.base_dir.as_deref()).map(|mut s| {
                s.source = self.source.clone();
                s
            })
        };
        if sets.is_empty() {
            return plain();
        }
        let err = |message: String| SceneError { file: self.file.clone(), line: None, key: String::new(), message };
        let mut doc: toml::Table = match self.format {
            Format::Toml => {
                self.text.parse().map_err(|e: toml::de::Error| err(format!("invalid TOML: {}", e.message())))?
            }
            Format::Json => {
                serde_json::from_str(&self.text).map_err(|e| err(format!("cannot apply --set to this JSON: {e}")))?
            }
        };
        for a in sets {
            apply(&mut doc, &a.path, parse_value(&a.value)).map_err(|m| err(format!("--set {a}: {m}")))?;
        }
        let text = toml::to_string(&doc).map_err(|e| err(format!("cannot write the edited scene: {e}")))?;
        match load_str(&text, &self.file, Format::Toml, self.base_dir.as_deref()) {
            Ok(mut s) => {
                s.source = self.source.clone();
                Ok(s)
            }
            Err(mut e) => {
                plain()?; // the file's own error, with its line, comes first
                let list = sets.iter().map(|a| a.to_string()).collect::<Vec<_>>().join(" ");
                e.line = None; // a line of the edited text would mislead
                e.message = format!("{} (after the overrides {list})", e.message);
                Err(e)
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    const SCENE: &str = "[render]\nwidth = 40\nheight = 30\n[camera]\nposition = [0, 0, 5]\nlook_at = [0, 0, 0]\nfov = 40\n[[material]]\nname = \"a\"\nmodel = \"phong\"\nshininess = 8\n[[material]]\nname = \"b\"\n[[object]]\ntype = \"sphere\"\nmaterial = \"a\"\n[[light]]\ntype = \"point\"\nposition = [0, 2, 2]\npower = 10\n";

    fn sets(s: &[&str]) -> Vec<Assignment> {
        s.iter().map(|x| x.parse().unwrap()).collect()
    }

    #[test]
    fn plural_and_singular_paths_edit_the_same_table() {
        let st = SceneText::from_str(SCENE, "t.toml");
        let s = st
            .load(&sets(&[
                "materials.0.shininess=64",
                "material.1.model=blinn-phong",
                "render.width=12",
                "lights.0.power=2.5",
            ]))
            .unwrap();
        assert_eq!(s.materials[0].shininess, 64.0);
        assert_eq!(s.materials[1].model, crate::shading::Model::BlinnPhong);
        assert_eq!(s.render.width, 12);
        match s.lights[0].kind {
            crate::light::LightKind::Point { power, .. } => assert_eq!(power, 2.5),
            ref k => panic!("{k:?}"),
        }
    }

    #[test]
    fn values_parse_as_toml_else_as_strings() {
        assert_eq!(parse_value("64"), toml::Value::Integer(64));
        assert_eq!(parse_value("phong"), toml::Value::String("phong".into()));
        assert_eq!(parse_value("[1, 2, 3]").as_array().map(|a| a.len()), Some(3));
        let st = SceneText::from_str(SCENE, "t.toml");
        let s = st.load(&sets(&["camera.position=[0, 1, 9]"])).unwrap();
        assert_eq!(s.camera.position, glam::Vec3::new(0.0, 1.0, 9.0));
    }

    #[test]
    fn bad_paths_are_clear_errors() {
        let st = SceneText::from_str(SCENE, "t.toml");
        let e = st.load(&sets(&["materials.5.shininess=1"])).unwrap_err().to_string();
        assert!(e.contains("index 5 is out of range: `material` has 2 entries (0 ..= 1)"), "{e}");
        let e = st.load(&sets(&["materials.x.shininess=1"])).unwrap_err().to_string();
        assert!(e.contains("expected an index, got \"x\""), "{e}");
        let e = st.load(&sets(&["render.width.x=1"])).unwrap_err().to_string();
        assert!(e.contains("`render.width` is integer, not a table"), "{e}");
        // An unknown key reaches the loader, which suggests the right one.
        let e = st.load(&sets(&["materials.0.shinines=1"])).unwrap_err().to_string();
        assert!(e.contains("material[0].shinines: unknown key (did you mean `shininess`?)"), "{e}");
        // An out-of-range value names the override.
        let e = st.load(&sets(&["materials.0.shininess=-1"])).unwrap_err().to_string();
        assert!(e.contains("must be ≥ 0") && e.contains("materials.0.shininess=-1"), "{e}");
        assert!("noequals".parse::<Assignment>().is_err());
    }
}
