//! ASCII `.txt` maps: any bytes give a grid or a typed error, never a panic.
#![no_main]
use libfuzzer_sys::fuzz_target;
use rescue_sim::map::formats::{parse_map_bytes, LoadOptions};

fuzz_target!(|data: &[u8]| {
    let opts = LoadOptions {
        max_cells: 1 << 20,
        ..Default::default()
    };
    let _ = parse_map_bytes(std::path::Path::new("fuzz.txt"), data, &opts);
});
