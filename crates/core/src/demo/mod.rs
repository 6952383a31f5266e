//! Built-in scenes (`illum demo`): scene files embedded in the binary, so a user can write one
//! out, edit it and render it.

use crate::scene::{load_str, Format, Scene, SceneError};

/// (name, description, TOML source).
pub const DEMOS: [(&str, &str, &str); 4] = [
    (
        "spheres",
        "Lambert, Phong and Blinn-Phong side by side (n and 4n), a mirror; point, spot and directional light",
        include_str!("spheres.toml"),
    ),
    (
        "lecture",
        "the first slide's figure: one Lambertian sphere on a plane, one point light",
        include_str!("lecture.toml"),
    ),
    ("cornell", "a closed Cornell box of quads with a point light under the ceiling", include_str!("cornell.toml")),
    (
        "global",
        "the Cornell box under an area light: local, ambient, auto ambient + AO, or path traced",
        include_str!("global.toml"),
    ),
];

/// The TOML source of a built-in scene.
pub fn source(name: &str) -> Option<&'static str> {
    DEMOS.iter().find(|d| d.0 == name).map(|d| d.2)
}

pub fn names() -> impl Iterator<Item = &'static str> {
    DEMOS.iter().map(|d| d.0)
}

/// Loads a built-in scene; errors name it as `<demo:NAME>`.
pub fn load(name: &str) -> Result<Scene, SceneError> {
    let Some(text) = source(name) else {
        let list: Vec<_> = names().collect();
        return Err(SceneError {
            file: format!("<demo:{name}>"),
            line: None,
            key: String::new(),
            message: format!("no built-in scene named \"{name}\" (available: {})", list.join(", ")),
        });
    };
    load_str(text, &format!("<demo:{name}>"), Format::Toml, None)
}

#[cfg(test)]
mod tests {
    #[test]
    fn every_demo_loads() {
        for name in super::names() {
            let s = super::load(name).unwrap_or_else(|e| panic!("{e}"));
            let emits = s.materials.iter().any(|m| m.emission.max_element() > 0.0);
            assert!(!s.objects.is_empty() && (!s.lights.is_empty() || emits), "{name}");
        }
    }
}
