//! ROS map_server `.yaml` files: any bytes give a grid or a typed error, never a panic. The
//! image they may name is looked up beside a path that does not exist, so only the yaml parser
//! and the error paths of image loading are exercised.
#![no_main]
use libfuzzer_sys::fuzz_target;
use rescue_sim::map::formats::{parse_map_bytes, LoadOptions};

fuzz_target!(|data: &[u8]| {
    let opts = LoadOptions {
        max_cells: 1 << 20,
        ..Default::default()
    };
    let _ = parse_map_bytes(
        std::path::Path::new("/nonexistent-rescue-sim-fuzz/fuzz.yaml"),
        data,
        &opts,
    );
});
