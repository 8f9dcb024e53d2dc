//! Map images (PGM `P5`/`P2`, PNG, recognised by content): any bytes give an image or a typed
//! error, never a panic, and never more than the cell budget of pixels.
#![no_main]
use libfuzzer_sys::fuzz_target;
use rescue_sim::map::formats::decode_image;

fuzz_target!(|data: &[u8]| {
    if let Ok((w, h)) = decode_image(std::path::Path::new("fuzz.img"), data, 1 << 20) {
        assert!(w * h <= 1 << 20);
    }
});
