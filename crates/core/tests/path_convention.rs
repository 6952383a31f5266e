//! `engine = "path"` runs in the physical convention only; the lecture convention is refused at
//! load time with the reason, naming file, line and key.

use illum_core::scene::{load_str, Engine, Format};

const SCENE: &str = "[render]\nengine = \"path\"\nconvention = \"lecture\"\n[camera]\nposition = [0, 0, 5]\nlook_at = [0, 0, 0]\nfov = 40\n";

#[test]
fn path_engine_with_lecture_convention_is_refused_with_the_reason() {
    let e = load_str(SCENE, "s.toml", Format::Toml, None).unwrap_err();
    let msg = e.to_string();
    assert!(msg.contains("s.toml:3: render.convention:") && msg.contains("energy-conserving"), "{msg}");
    let ok = SCENE.replace("convention = \"lecture\"\n", "");
    assert_eq!(load_str(&ok, "s.toml", Format::Toml, None).map(|s| s.render.engine).ok(), Some(Engine::Path));
}
