//! Per-channel normalization of the 16-channel input, `(v − mean) / std`: statistics are
//! taken over the occupied cells of a set of projections (for `i` and `j`, over all
//! cells), applied to occupied cells (empty cells stay 0 in the point channels), and saved
//! beside the weights as JSON or as two arrays in an `.npz`.

use crate::error::{Error, Location, Result};
use crate::lidar::projection::{Projection, CHANNELS, CHANNEL_NAMES, CH_I};
use ndarray::{Array1, Array3};
use serde::{Deserialize, Serialize};
use std::path::Path;

/// Array names used in an `.npz`.
pub const NPZ_MEAN: &str = "norm_mean";
pub const NPZ_STD: &str = "norm_std";

/// Mean and standard deviation per channel (`CHANNEL_NAMES` order).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Normalization {
    pub channels: Vec<String>,
    pub mean: Vec<f32>,
    pub std: Vec<f32>,
}

impl Normalization {
    /// Mean 0, std 1: no change.
    pub fn identity() -> Self {
        Normalization {
            channels: CHANNEL_NAMES.iter().map(|s| s.to_string()).collect(),
            mean: vec![0.0; CHANNELS],
            std: vec![1.0; CHANNELS],
        }
    }

    /// Statistics over `projs` (f64 accumulation in a fixed order, so the result does not
    /// depend on threads). A channel with zero spread gets std 1.
    pub fn fit(projs: &[&Projection]) -> Result<Self> {
        let mut s = [0f64; CHANNELS];
        let mut s2 = [0f64; CHANNELS];
        let mut n = [0f64; CHANNELS];
        for p in projs {
            let (rows, cols) = (p.rows(), p.cols());
            for i in 0..rows {
                for j in 0..cols {
                    let occ = p.mask[[i, j]];
                    for c in 0..CHANNELS {
                        if occ || c >= CH_I {
                            let v = p.channels[[c, i, j]] as f64;
                            s[c] += v;
                            s2[c] += v * v;
                            n[c] += 1.0;
                        }
                    }
                }
            }
        }
        if n[0] == 0.0 {
            return Err(Error::Invalid(
                "normalization: no occupied cell in the given projections".into(),
            ));
        }
        let mut out = Self::identity();
        for c in 0..CHANNELS {
            let m = s[c] / n[c];
            let var = (s2[c] / n[c] - m * m).max(0.0);
            out.mean[c] = m as f32;
            out.std[c] = if var.sqrt() > 1e-6 {
                var.sqrt() as f32
            } else {
                1.0
            };
        }
        Ok(out)
    }

    /// Normalizes a projection's channels in place of a copy: occupied cells become
    /// `(v − mean) / std`, empty cells stay 0 in the 14 point channels.
    pub fn apply(&self, proj: &Projection) -> Array3<f32> {
        let mut x = proj.channels.clone();
        for c in 0..CHANNELS.min(x.shape()[0]) {
            let (m, sd) = (self.mean[c], self.std[c]);
            let mut plane = x.index_axis_mut(ndarray::Axis(0), c);
            for ((i, j), v) in plane.indexed_iter_mut() {
                if c >= CH_I || proj.mask[[i, j]] {
                    *v = (*v - m) / sd;
                }
            }
        }
        x
    }

    fn check(&self, file: &str) -> Result<()> {
        if self.mean.len() != CHANNELS || self.std.len() != CHANNELS {
            return Err(Error::input(
                file,
                format!(
                    "needs {CHANNELS} means and {CHANNELS} stds, found {} and {}",
                    self.mean.len(),
                    self.std.len()
                ),
            ));
        }
        for (k, (&m, &s)) in self.mean.iter().zip(&self.std).enumerate() {
            if !m.is_finite() || !s.is_finite() || s <= 0.0 {
                return Err(Error::input(
                    file,
                    format!(
                        "channel {k} ({}): mean {m}, std {s}; need finite values and std > 0",
                        CHANNEL_NAMES[k]
                    ),
                )
                .field("std"));
            }
        }
        Ok(())
    }

    /// Saves as JSON (atomic).
    pub fn save_json(&self, path: &Path) -> Result<()> {
        let s = serde_json::to_string_pretty(self).map_err(|e| Error::Invalid(e.to_string()))?;
        crate::util::fsio::write_atomic(path, s.as_bytes())
    }

    /// Loads from JSON and checks 16 finite means and positive stds.
    pub fn load_json(path: &Path) -> Result<Self> {
        let name = path.display().to_string();
        let text = std::fs::read_to_string(path).map_err(|e| Error::io(path, e))?;
        let n: Normalization = serde_json::from_str(&text)
            .map_err(|e| Error::input(name.clone(), e.to_string()).at(Location::Line(e.line())))?;
        n.check(&name)?;
        Ok(n)
    }

    /// The two arrays to store in a weights `.npz` (`NPZ_MEAN`, `NPZ_STD`).
    pub fn to_arrays(&self) -> (Array1<f32>, Array1<f32>) {
        (
            Array1::from(self.mean.clone()),
            Array1::from(self.std.clone()),
        )
    }

    /// Adds the two arrays to an open `.npz` writer (the weights file).
    pub fn add_to_npz<W: std::io::Write + std::io::Seek>(
        &self,
        npz: &mut ndarray_npy::NpzWriter<W>,
    ) -> std::result::Result<(), ndarray_npy::WriteNpzError> {
        let (m, s) = self.to_arrays();
        npz.add_array(NPZ_MEAN, &m)?;
        npz.add_array(NPZ_STD, &s)
    }

    /// Reads the two arrays from an open `.npz` reader; `file` names it in errors.
    pub fn from_npz<R: std::io::Read + std::io::Seek>(
        npz: &mut ndarray_npy::NpzReader<R>,
        file: &str,
    ) -> Result<Self> {
        let mut get = |name: &str| -> Result<Vec<f32>> {
            let a: Array1<f32> = npz
                .by_name(name)
                .or_else(|_| npz.by_name(&format!("{name}.npy")))
                .map_err(|e| Error::input(file, e.to_string()).at(Location::Array(name.into())))?;
            Ok(a.to_vec())
        };
        let n = Normalization {
            channels: CHANNEL_NAMES.iter().map(|s| s.to_string()).collect(),
            mean: get(NPZ_MEAN)?,
            std: get(NPZ_STD)?,
        };
        n.check(file)?;
        Ok(n)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::lidar::kitti::Point;
    use crate::lidar::projection::{project, ProjectionConfig};

    #[test]
    fn fit_apply_and_save() {
        let mut pts: Vec<Point> = (0..400)
            .map(|k| {
                let a = (k as f32 * 0.25 - 50.0).to_radians();
                let z = -1.0 - (k % 7) as f32 * 0.3;
                Point::new(10.0 * a.cos(), 10.0 * a.sin(), z, (k % 10) as f32 / 10.0)
            })
            .collect();
        crate::lidar::kitti::reindex(&mut pts);
        let p = project(&pts, &ProjectionConfig::by_elevation());
        let n = Normalization::fit(&[&p]).unwrap();
        let x = n.apply(&p);
        // Normalized occupied cells have mean 0 per channel.
        let mut sum = 0.0f64;
        let mut cnt = 0.0;
        for ((i, j), &m) in p.mask.indexed_iter() {
            if m {
                sum += x[[2, i, j]] as f64;
                cnt += 1.0;
            }
        }
        assert!((sum / cnt).abs() < 1e-4);
        // i over all cells: mean 31.5.
        assert!((n.mean[14] - 31.5).abs() < 1e-4);
        let d = tempfile::tempdir().unwrap();
        let f = d.path().join("n.json");
        n.save_json(&f).unwrap();
        assert_eq!(Normalization::load_json(&f).unwrap(), n);
        let z = d.path().join("w.npz");
        {
            let mut w = ndarray_npy::NpzWriter::new(std::fs::File::create(&z).unwrap());
            n.add_to_npz(&mut w).unwrap();
            w.finish().unwrap();
        }
        let mut r = ndarray_npy::NpzReader::new(std::fs::File::open(&z).unwrap()).unwrap();
        assert_eq!(Normalization::from_npz(&mut r, "w.npz").unwrap(), n);
        std::fs::write(&f, "{\"channels\":[],\"mean\":[0],\"std\":[1]}").unwrap();
        assert!(Normalization::load_json(&f)
            .unwrap_err()
            .to_string()
            .contains("16 means"));
    }
}
