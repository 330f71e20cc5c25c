//! The Velodyne HDL-64E S2 as KITTI mounted it: 64 lasers in two blocks (upper 32 from
//! +2.0° to −8.33° at 1/3°, lower 32 from −8.83° to −24.9° at about 0.52°; vertical
//! FOV 26.9° per the S2 datasheet), a 360° sweep at 10 Hz in azimuth steps of about 0.17°,
//! 1.73 m above the road (KITTI setup), range noise of a couple of centimetres (the
//! datasheet's "< 2 cm" accuracy), and returns lost to range, grazing incidence and dark
//! surfaces.

use serde::{Deserialize, Serialize};

/// The 64 nominal elevations of the HDL-64E S2 (degrees, top laser first).
pub fn hdl64e_s2_elevations_deg() -> Vec<f64> {
    let mut e = Vec::with_capacity(64);
    for k in 0..32 {
        e.push(2.0 - k as f64 * (2.0 + 8.33) / 31.0);
    }
    for k in 0..32 {
        e.push(-8.83 - k as f64 * (24.9 - 8.83) / 31.0);
    }
    e
}

/// Parameters of the simulated sensor.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Sensor {
    /// Laser elevations, top first (degrees).
    pub elevations_deg: Vec<f64>,
    /// Azimuth step between firings of one laser (degrees).
    pub azimuth_step_deg: f64,
    /// Height of the optical centre above the road at the sensor (m).
    pub height_m: f64,
    /// Standard deviation of the range noise (m).
    pub range_noise_m: f64,
    /// Per-laser calibration spread: elevation (degrees, 1 σ) and azimuth offset (degrees, 1 σ).
    pub elevation_jitter_deg: f64,
    pub azimuth_jitter_deg: f64,
    /// Returns are possible between these ranges (m).
    pub min_range_m: f64,
    pub max_range_m: f64,
    /// Probability that any return is lost regardless of the surface.
    pub dropout: f64,
    /// Intensity noise (1 σ, on the [0, 1] reflectance scale).
    pub intensity_noise: f64,
    /// The ego car under the sensor: rays that reach it give no point (KITTI scans have no
    /// returns off the car's own hood and roof).
    pub ego: Option<EgoBody>,
}

/// The ego car as an elliptical footprint at a height below the sensor: a ray is blocked
/// when it crosses the plane `top_m` inside (x / front_m)² + (y / half_width_m)² ≤ 1 (behind
/// the sensor `rear_m` replaces `front_m`). Defaults reproduce the blind arc of KITTI's
/// bottom rings ahead of the car: rings below ≈ −23° over about ±20° of azimuth.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct EgoBody {
    pub front_m: f64,
    pub rear_m: f64,
    pub half_width_m: f64,
    pub top_m: f64,
}

impl EgoBody {
    /// True when the ray along `d` (unit, from the sensor) is stopped by the car.
    pub fn blocks(&self, d: [f64; 3]) -> bool {
        if d[2] >= 0.0 {
            return false;
        }
        let t = self.top_m / d[2];
        let (x, y) = (t * d[0], t * d[1]);
        let l = if x >= 0.0 { self.front_m } else { self.rear_m };
        (x / l).powi(2) + (y / self.half_width_m).powi(2) <= 1.0
    }
}

impl Default for EgoBody {
    fn default() -> Self {
        // A Passat-sized car with the sensor on the roof: hood 0.85 m below it and 2 m
        // ahead, 2.8 m of car behind.
        EgoBody {
            front_m: 2.0,
            rear_m: 2.8,
            half_width_m: 1.3,
            top_m: -0.85,
        }
    }
}

impl Default for Sensor {
    fn default() -> Self {
        Sensor {
            elevations_deg: hdl64e_s2_elevations_deg(),
            azimuth_step_deg: 0.1728,
            height_m: 1.73,
            range_noise_m: 0.02,
            elevation_jitter_deg: 0.04,
            azimuth_jitter_deg: 0.1,
            min_range_m: 1.0,
            max_range_m: 120.0,
            dropout: 0.01,
            intensity_noise: 0.03,
            ego: Some(EgoBody::default()),
        }
    }
}

impl Sensor {
    /// Firings per laser per revolution.
    pub fn steps(&self) -> usize {
        (360.0 / self.azimuth_step_deg).round().max(1.0) as usize
    }

    /// Checks the numbers describe a sensor.
    pub fn validate(&self) -> crate::Result<()> {
        let bad = |m: &str| Err(crate::Error::Invalid(format!("sensor: {m}")));
        if self.elevations_deg.is_empty() || self.elevations_deg.len() > 256 {
            return bad("needs 1…256 lasers");
        }
        if !(self.azimuth_step_deg >= 0.01 && self.azimuth_step_deg <= 10.0) {
            return bad("azimuth step must be 0.01…10 degrees");
        }
        if !(self.min_range_m >= 0.0 && self.max_range_m > self.min_range_m) {
            return bad("need 0 <= min range < max range (m)");
        }
        if !(0.0..1.0).contains(&self.dropout) {
            return bad("dropout must be in [0, 1)");
        }
        Ok(())
    }

    /// Probability that a return at `range` (m) with incidence cosine `cos_inc` on a
    /// surface of reflectance `rho` comes back: the received power falls as ρ·cos/r², so the
    /// return is lost when it drops under the detector's floor, softened by a logistic.
    pub fn return_probability(&self, range: f64, cos_inc: f64, rho: f64) -> f64 {
        if range < self.min_range_m || range > self.max_range_m {
            return 0.0;
        }
        // Signal relative to a white (ρ = 1) target at normal incidence at max range.
        let s = rho.max(0.02) * cos_inc.max(0.0) * (self.max_range_m / range.max(0.1)).powi(2);
        // Half the returns are lost at s = 0.02: asphalt (ρ ≈ 0.25) seen at 1.5° grazing
        // from 66 m, where KITTI scans lose the road.
        let p = 1.0 / (1.0 + (-(s.ln() - 0.02f64.ln()) * 2.0).exp());
        p * (1.0 - self.dropout)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn datasheet_geometry() {
        let e = hdl64e_s2_elevations_deg();
        assert_eq!(e.len(), 64);
        assert!((e[0] - 2.0).abs() < 1e-12);
        assert!((e[31] + 8.33).abs() < 1e-12);
        assert!((e[63] + 24.9).abs() < 1e-12);
        assert!(e.windows(2).all(|w| w[0] > w[1]));
        assert_eq!(Sensor::default().steps(), 2083);
        let ego = EgoBody::default();
        let ray = |el: f64, az: f64| {
            let (e, a) = (el.to_radians(), az.to_radians());
            [e.cos() * a.cos(), e.cos() * a.sin(), e.sin()]
        };
        assert!(ego.blocks(ray(-24.9, 0.0)) && ego.blocks(ray(-23.5, 0.0)));
        assert!(
            !ego.blocks(ray(-22.0, 0.0))
                && !ego.blocks(ray(-24.9, 40.0))
                && !ego.blocks(ray(2.0, 0.0))
        );
    }

    #[test]
    fn returns_fade_with_range_and_grazing() {
        let s = Sensor::default();
        let near = s.return_probability(10.0, 1.0, 0.3);
        let far = s.return_probability(100.0, 0.02, 0.1);
        assert!(near > 0.95 && far < 0.3, "{near} {far}");
        assert_eq!(s.return_probability(0.5, 1.0, 1.0), 0.0);
        assert_eq!(s.return_probability(130.0, 1.0, 1.0), 0.0);
    }
}
