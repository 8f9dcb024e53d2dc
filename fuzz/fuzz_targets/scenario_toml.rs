//! Scenario TOML: any text gives a scenario or a typed error, never a panic. Map paths are
//! relative to the repository's `maps/` folder, so `file = "paper.txt"` loads the paper map.
#![no_main]
use libfuzzer_sys::fuzz_target;
use rescue_sim::scenario::Scenario;

fuzz_target!(|data: &[u8]| {
    if let Ok(text) = std::str::from_utf8(data) {
        let path = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("../maps/fuzz.toml");
        let _ = Scenario::from_toml_with(text, &path, Some(1 << 20));
    }
});
