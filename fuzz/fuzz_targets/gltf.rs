//! Arbitrary bytes as a .glb and as a .gltf → illum's glTF scene loader: Ok or Err, never a
//! panic or a hang.
#![no_main]
use libfuzzer_sys::fuzz_target;

fuzz_target!(|data: &[u8]| {
    let dir = std::env::temp_dir().join(format!("illum-fuzz-gltf-{}", std::process::id()));
    let _ = std::fs::create_dir_all(&dir);
    for name in ["a.glb", "a.gltf"] {
        let path = dir.join(name);
        if std::fs::write(&path, data).is_ok() {
            let _ = illum_core::scene::gltf::load_scene(&path);
        }
    }
});
