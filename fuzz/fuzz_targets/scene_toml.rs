//! Arbitrary bytes → the TOML scene loader: must return Ok or Err, never panic or hang.
#![no_main]
use illum_core::scene::{load_str, Format};
use libfuzzer_sys::fuzz_target;

fuzz_target!(|data: &[u8]| {
    let text = String::from_utf8_lossy(data);
    let _ = load_str(&text, "fuzz.toml", Format::Toml, Some(std::path::Path::new("/nonexistent")));
});
