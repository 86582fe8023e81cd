//! libFuzzer target: any scene text must load or fail with an error, never panic.
#![no_main]

use libfuzzer_sys::fuzz_target;
use std::path::Path;

fuzz_target!(|data: &[u8]| {
    if let Ok(text) = std::str::from_utf8(data) {
        let _ = prism::scene::parse_str(text, Path::new("fuzz.toml"), Path::new("fuzz/corpus"));
    }
});
