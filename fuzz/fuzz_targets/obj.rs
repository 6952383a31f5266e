//! Arbitrary bytes as an .obj file → illum's OBJ/MTL loader (on top of tobj): NaN/Inf
//! coordinates, indices out of range, short faces and absurd counts must give Ok or Err.
#![no_main]
use illum_core::scene::obj::{load, MeshOptions};
use libfuzzer_sys::fuzz_target;

fuzz_target!(|data: &[u8]| {
    let dir = std::env::temp_dir().join(format!("illum-fuzz-obj-{}", std::process::id()));
    let _ = std::fs::create_dir_all(&dir);
    let path = dir.join("m.obj");
    if std::fs::write(&path, data).is_err() {
        return;
    }
    let opts = MeshOptions { smooth: true, world_from_object: illum_core::glam::Mat4::IDENTITY, material_override: None };
    let (mut mats, mut warn) = (Vec::new(), Vec::new());
    let _ = load(&path, &opts, &mut mats, &mut warn);
});
