//! Arbitrary bytes as a .png and as an .exr → the image readers `illum compare` uses.
#![no_main]
use libfuzzer_sys::fuzz_target;

fuzz_target!(|data: &[u8]| {
    let dir = std::env::temp_dir().join(format!("illum-fuzz-img-{}", std::process::id()));
    let _ = std::fs::create_dir_all(&dir);
    for name in ["a.png", "a.exr"] {
        let path = dir.join(name);
        if std::fs::write(&path, data).is_ok() {
            let _ = illum_core::image::load(&path);
        }
    }
});
