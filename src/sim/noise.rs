//! Actuation noise on the velocity commands, from one seeded ChaCha stream.

use rand::{RngExt, SeedableRng};
use rand_chacha::ChaCha8Rng;
use rand_distr::{Distribution, Normal};

use crate::scenario::NoiseConfig;

/// The mission's only source of randomness.
pub struct Noise {
    cfg: NoiseConfig,
    rng: ChaCha8Rng,
}

impl Noise {
    /// A stream seeded with `seed`.
    pub fn new(cfg: NoiseConfig, seed: u64) -> Self {
        Self {
            cfg,
            rng: ChaCha8Rng::seed_from_u64(seed),
        }
    }

    /// The model.
    pub fn config(&self) -> NoiseConfig {
        self.cfg
    }

    /// Perturbs a velocity command once per control tick (the Gaussian model); other models
    /// return it unchanged.
    pub fn perturb(&mut self, v: [f64; 2]) -> [f64; 2] {
        match self.cfg {
            NoiseConfig::Gaussian {
                speed_sigma,
                heading_sigma_deg,
            } => {
                let speed = (v[0] * v[0] + v[1] * v[1]).sqrt();
                if speed == 0.0 {
                    return v;
                }
                let ks = sample_normal(&mut self.rng, speed_sigma);
                let dh = sample_normal(&mut self.rng, heading_sigma_deg).to_radians();
                let s = (speed * (1.0 + ks)).max(0.0);
                let h = v[1].atan2(v[0]) + dh;
                [s * h.cos(), s * h.sin()]
            }
            _ => v,
        }
    }

    /// At each decision (the robot entered a new cell): -1 or +1 to turn the command 90 degrees
    /// to the right or left (probability `p` each, the slip model), else 0.
    pub fn decide_slip(&mut self) -> i8 {
        match self.cfg {
            NoiseConfig::Slip { p } => {
                let u: f64 = self.rng.random();
                if u < p {
                    1
                } else if u < 2.0 * p {
                    -1
                } else {
                    0
                }
            }
            _ => 0,
        }
    }
}

fn sample_normal(rng: &mut ChaCha8Rng, sigma: f64) -> f64 {
    if sigma <= 0.0 {
        return 0.0;
    }
    Normal::new(0.0, sigma)
        .map(|n| n.sample(rng))
        .unwrap_or(0.0)
}
