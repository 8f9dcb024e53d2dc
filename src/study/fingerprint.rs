//! The fingerprint of what a study's runs depend on (every point's scenario and the plans
//! file), written in the records header so that `--resume` never continues a file with runs
//! of another scenario.

use crate::map::Cell;
use crate::scenario::Scenario;

/// FNV-1a, 64 bits: stable across builds and platforms, unlike `std`'s hashers.
#[derive(Debug, Clone)]
pub struct Fingerprint(u64);

impl Default for Fingerprint {
    fn default() -> Self {
        Fingerprint(0xcbf2_9ce4_8422_2325)
    }
}

impl Fingerprint {
    fn bytes(&mut self, b: &[u8]) {
        for &x in b {
            self.0 ^= u64::from(x);
            self.0 = self.0.wrapping_mul(0x0000_0100_0000_01b3);
        }
    }

    fn chunk(&mut self, b: &[u8]) {
        self.bytes(&(b.len() as u64).to_le_bytes());
        self.bytes(b);
    }

    /// Adds a point's scenario: its TOML text with the overrides applied, and its map's size,
    /// resolution, origin and cells (the map file is named in the text, its content is not).
    pub fn scenario(&mut self, text: &str, scn: &Scenario) {
        self.chunk(text.as_bytes());
        let g = &scn.grid;
        self.bytes(&(g.width() as u64).to_le_bytes());
        self.bytes(&(g.height() as u64).to_le_bytes());
        // A ROS map's resolution and origin are in its YAML file, not in the scenario's text.
        for x in [g.resolution(), g.origin()[0], g.origin()[1]] {
            self.bytes(&x.to_bits().to_le_bytes());
        }
        for c in g.cells() {
            self.bytes(&[match c {
                Cell::Free => 0,
                Cell::Occupied => 1,
                Cell::Unknown => 2,
            }]);
        }
    }

    /// Adds the plans: the bytes of the plans file, or none when the plans are solved.
    pub fn plans_file(&mut self, bytes: Option<&[u8]>) {
        match bytes {
            Some(b) => self.chunk(b),
            None => self.chunk(b"solved"),
        }
    }

    /// The fingerprint as 16 hex digits.
    pub fn hex(&self) -> String {
        format!("{:016x}", self.0)
    }
}
