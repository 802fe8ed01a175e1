//! The world: terrain height, the pad's placement, wind.
//!
//! Coordinates are local NED in metres with the origin on the take-off ground under the
//! drone's start: `north`, `east`, and heights as metres UP (`-down`). The pad sits on a small
//! plateau at its own height so a pad on a hill or roof is one line of scenario.

use crate::scenario::{TerrainSpec, WindSpec};
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use std::time::Duration;

/// Seeded 2-D value noise on an integer lattice, smooth (quintic) interpolation, in [-1, 1].
#[derive(Debug, Clone)]
pub struct ValueNoise {
    seed: u64,
}

impl ValueNoise {
    pub fn new(seed: u64) -> Self {
        ValueNoise { seed }
    }

    /// Hash of a lattice point to [-1, 1].
    fn lattice(&self, i: i64, j: i64) -> f64 {
        // SplitMix64 over the packed coordinates: cheap, well mixed, deterministic.
        let mut z = self
            .seed
            .wrapping_add((i as u64).wrapping_mul(0x9E37_79B9_7F4A_7C15))
            .wrapping_add((j as u64).wrapping_mul(0xC2B2_AE3D_27D4_EB4F));
        z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
        z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
        z ^= z >> 31;
        (z >> 11) as f64 / (1u64 << 53) as f64 * 2.0 - 1.0
    }

    /// Noise at `(x, y)` in lattice units.
    pub fn at(&self, x: f64, y: f64) -> f64 {
        self.at_periodic(x, y, None)
    }

    /// Noise wrapping with `period` lattice cells on both axes when given (for tiling textures).
    pub fn at_periodic(&self, x: f64, y: f64, period: Option<i64>) -> f64 {
        let (x0, y0) = (x.floor(), y.floor());
        let (fx, fy) = (x - x0, y - y0);
        let (i, j) = (x0 as i64, y0 as i64);
        let wrap = |k: i64| match period {
            Some(p) => k.rem_euclid(p),
            None => k,
        };
        let s = |t: f64| t * t * t * (t * (t * 6.0 - 15.0) + 10.0);
        let (sx, sy) = (s(fx), s(fy));
        let v00 = self.lattice(wrap(i), wrap(j));
        let v10 = self.lattice(wrap(i + 1), wrap(j));
        let v01 = self.lattice(wrap(i), wrap(j + 1));
        let v11 = self.lattice(wrap(i + 1), wrap(j + 1));
        let a = v00 + (v10 - v00) * sx;
        let b = v01 + (v11 - v01) * sx;
        a + (b - a) * sy
    }
}

/// The pad's pose in the world.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct PadPose {
    pub north_m: f64,
    pub east_m: f64,
    /// Height of the pad's surface, m up.
    pub height_m: f64,
    /// Direction the top of the pad's drawing points, degrees clockwise from north.
    pub yaw_deg: f64,
    pub side_m: f64,
    /// Slope of its surface (a deck that rolls and pitches): metres up per metre north and per
    /// metre east from the centre. Level: zero.
    pub slope_ne: [f64; 2],
}

impl PadPose {
    /// Height of the pad's surface plane at `(north, east)`, m up.
    pub fn surface_height(&self, north_m: f64, east_m: f64) -> f64 {
        self.height_m
            + self.slope_ne[0] * (north_m - self.north_m)
            + self.slope_ne[1] * (east_m - self.east_m)
    }

    /// NED position of a point in pad units on the pad's surface.
    pub fn point_ned(&self, p: [f64; 2]) -> nalgebra::Vector3<f64> {
        let ne = self.pad_to_world(p);
        nalgebra::Vector3::new(ne[0], ne[1], -self.surface_height(ne[0], ne[1]))
    }

    /// World `(north, east)` of a point in pad units (`x` right, `y` down as drawn).
    pub fn pad_to_world(&self, p: [f64; 2]) -> [f64; 2] {
        let (s, c) = self.yaw_deg.to_radians().sin_cos();
        // Drawing "right" points to bearing yaw + 90, drawing "down" to bearing yaw + 180.
        let right = [-s, c];
        let down = [-c, -s];
        [
            self.north_m + self.side_m * (p[0] * right[0] + p[1] * down[0]),
            self.east_m + self.side_m * (p[0] * right[1] + p[1] * down[1]),
        ]
    }

    /// Pad units of a world `(north, east)` point.
    pub fn world_to_pad(&self, ne: [f64; 2]) -> [f64; 2] {
        let (s, c) = self.yaw_deg.to_radians().sin_cos();
        let (dn, de) = (ne[0] - self.north_m, ne[1] - self.east_m);
        [
            (-s * dn + c * de) / self.side_m,
            (-c * dn - s * de) / self.side_m,
        ]
    }

    /// The pad's corners in world `(north, east)`, drawing order.
    pub fn corners(&self) -> [[f64; 2]; 4] {
        alight_core::PadLayout::CORNERS.map(|p| self.pad_to_world(p))
    }
}

/// Terrain height field: flat, or value noise with a plateau under the pad.
#[derive(Debug, Clone)]
pub struct Terrain {
    spec: TerrainSpec,
    noise: ValueNoise,
    /// Noise height at the origin, subtracted so the take-off ground is at 0.
    origin_offset_m: f64,
}

impl Terrain {
    pub fn new(spec: TerrainSpec, seed: u64) -> Self {
        let mut t = Terrain {
            spec,
            noise: ValueNoise::new(seed ^ 0x7465_7272_6169_6e00),
            origin_offset_m: 0.0,
        };
        t.origin_offset_m = t.raw_height(0.0, 0.0);
        t
    }

    fn raw_height(&self, north: f64, east: f64) -> f64 {
        match self.spec {
            TerrainSpec::Flat => 0.0,
            TerrainSpec::Rough {
                amplitude_m,
                wavelength_m,
            } => {
                let (x, y) = (north / wavelength_m, east / wavelength_m);
                amplitude_m
                    * (0.6 * self.noise.at(x, y)
                        + 0.3 * self.noise.at(2.03 * x + 17.0, 2.03 * y - 5.0)
                        + 0.1 * self.noise.at(4.1 * x - 3.0, 4.1 * y + 11.0))
            }
        }
    }

    /// Natural ground height at `(north, east)`, m up from the take-off ground (no pad plateau).
    pub fn natural_height(&self, north: f64, east: f64) -> f64 {
        self.raw_height(north, east) - self.origin_offset_m
    }

    /// Ground height with the pad's plateau: the pad's surface plane (level unless a deck
    /// tilts it) within a radius of one pad side (plus 2 m) around its centre, blending to the
    /// natural ground over 10 m more.
    pub fn height(&self, north: f64, east: f64, pad: &PadPose) -> f64 {
        let natural = self.natural_height(north, east);
        let r = (north - pad.north_m).hypot(east - pad.east_m);
        let inner = pad.side_m + 2.0;
        let outer = inner + 10.0;
        let w = if r <= inner {
            1.0
        } else if r >= outer {
            0.0
        } else {
            let t = (outer - r) / (outer - inner);
            t * t * (3.0 - 2.0 * t)
        };
        natural + w * (pad.surface_height(north, east) - natural)
    }
}

/// Wind: a mean from a direction plus seeded gusts (one Ornstein-Uhlenbeck process per
/// horizontal axis, magnitude clamped to `gust_max`).
#[derive(Debug, Clone)]
pub struct Wind {
    spec: WindSpec,
    rng: ChaCha8Rng,
    gust_ne: [f64; 2],
}

/// Correlation time of the gusts.
const GUST_TIME_CONSTANT_S: f64 = 3.0;

impl Wind {
    pub fn new(spec: WindSpec, seed: u64) -> Self {
        Wind {
            spec,
            rng: ChaCha8Rng::seed_from_u64(seed ^ 0x0077_696e_6400),
            gust_ne: [0.0; 2],
        }
    }

    /// The mean wind as a velocity (where the air moves TO), NE m/s.
    pub fn mean_ne(&self) -> [f64; 2] {
        let (s, c) = self.spec.direction_deg.to_radians().sin_cos();
        [-c * self.spec.mean_mps, -s * self.spec.mean_mps]
    }

    /// Current air velocity, NE m/s.
    pub fn velocity_ne(&self) -> [f64; 2] {
        let m = self.mean_ne();
        [m[0] + self.gust_ne[0], m[1] + self.gust_ne[1]]
    }

    pub fn advance(&mut self, dt: Duration) {
        let max = self.spec.gust_max_mps;
        if max <= 0.0 {
            return;
        }
        let dt = dt.as_secs_f64();
        let a = (-dt / GUST_TIME_CONSTANT_S).exp();
        // Stationary standard deviation max / 2 per axis; the clamp keeps |gust| <= max.
        let sigma = max / 2.0 * (1.0 - a * a).sqrt();
        for g in &mut self.gust_ne {
            let n: f64 = standard_normal(&mut self.rng);
            *g = a * *g + sigma * n;
        }
        let norm = self.gust_ne[0].hypot(self.gust_ne[1]);
        if norm > max {
            self.gust_ne = [self.gust_ne[0] * max / norm, self.gust_ne[1] * max / norm];
        }
    }
}

/// A standard normal sample (Box-Muller; rand's default features carry no distributions).
pub fn standard_normal(rng: &mut impl Rng) -> f64 {
    let u1: f64 = rng.random::<f64>().max(1e-300);
    let u2: f64 = rng.random::<f64>();
    (-2.0 * u1.ln()).sqrt() * (std::f64::consts::TAU * u2).cos()
}

#[cfg(test)]
mod tests {
    use super::*;

    fn pad() -> PadPose {
        PadPose {
            north_m: 50.0,
            east_m: -20.0,
            height_m: 10.0,
            yaw_deg: 30.0,
            side_m: 2.0,
            slope_ne: [0.0, 0.0],
        }
    }

    #[test]
    fn pad_units_round_trip_and_top_points_along_yaw() {
        let p = pad();
        let w = p.pad_to_world([0.3, -0.2]);
        let back = p.world_to_pad(w);
        assert!((back[0] - 0.3).abs() < 1e-12 && (back[1] + 0.2).abs() < 1e-12);
        // The top edge's midpoint is one half side along the yaw bearing.
        let top = p.pad_to_world([0.0, -0.5]);
        let bearing = (top[1] - p.east_m).atan2(top[0] - p.north_m).to_degrees();
        assert!((bearing - 30.0).abs() < 1e-9, "{bearing}");
    }

    #[test]
    fn rough_terrain_starts_at_zero_and_the_pad_sits_on_its_plateau() {
        let t = Terrain::new(
            TerrainSpec::Rough {
                amplitude_m: 8.0,
                wavelength_m: 40.0,
            },
            7,
        );
        let p = pad();
        assert!(t.height(0.0, 0.0, &p).abs() < 1e-9);
        assert!((t.height(50.5, -19.5, &p) - 10.0).abs() < 1e-12);
        // It is rough somewhere.
        let spread = (0..50)
            .map(|i| t.natural_height(i as f64 * 7.0, i as f64 * -3.0))
            .fold((f64::MAX, f64::MIN), |(lo, hi), h| (lo.min(h), hi.max(h)));
        assert!(spread.1 - spread.0 > 2.0, "{spread:?}");
        let flat = Terrain::new(TerrainSpec::Flat, 7);
        let p0 = PadPose { height_m: 0.0, ..p };
        assert_eq!(flat.height(123.0, 4.0, &p0), 0.0);
    }

    #[test]
    fn gusts_stay_within_their_maximum_and_are_seeded() {
        let spec = WindSpec {
            mean_mps: 3.0,
            direction_deg: 270.0,
            gust_max_mps: 2.0,
        };
        let mut a = Wind::new(spec, 3);
        let mut b = Wind::new(spec, 3);
        let mut max_gust: f64 = 0.0;
        for _ in 0..2000 {
            a.advance(Duration::from_millis(50));
            b.advance(Duration::from_millis(50));
            assert_eq!(a.velocity_ne(), b.velocity_ne());
            max_gust = max_gust.max(a.gust_ne[0].hypot(a.gust_ne[1]));
        }
        assert!(max_gust <= 2.0 + 1e-12 && max_gust > 0.5, "{max_gust}");
        // Wind from the west blows to the east.
        let m = a.mean_ne();
        assert!(m[0].abs() < 1e-9 && (m[1] - 3.0).abs() < 1e-9, "{m:?}");
    }
}
