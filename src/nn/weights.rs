//! Layer weights: NumPy `.npz` files in the PyTorch convention (`conv{i}.weight`
//! [out, in, k, k], `conv{i}.bias` [out], i from 1) or deterministic He initialization.

use super::Network;
use crate::error::{Error, Location, Result};
use crate::lidar::normalize::{self, Normalization};
use ndarray::{Array1, Array4, ArrayD, IxDyn};
use ndarray_npy::{NpzReader, NpzWriter, ReadNpyError, ReadNpzError};
use std::io::Cursor;
use std::path::{Path, PathBuf};

/// Name of the marker array `save` adds to files holding untrained weights, so that
/// loading them again keeps the "untrained" label.
const UNTRAINED_MARKER: &str = "roadseg.untrained_seed";

/// Where weights came from; results built on untrained weights say so.
#[derive(Debug, Clone, PartialEq, Eq)]
pub enum Provenance {
    /// He-initialized from a seed: the network has never seen data.
    Untrained { seed: u64 },
    /// Loaded from a file.
    File(PathBuf),
    /// The weights shipped with the tool for a design's network (built into the binary),
    /// named by their file in the repository.
    Shipped(String),
}

/// One layer's parameters in the PyTorch layout.
#[derive(Debug, Clone, PartialEq)]
pub struct LayerWeights {
    /// [out, in, k, k].
    pub weight: Array4<f32>,
    /// [out].
    pub bias: Array1<f32>,
}

/// The parameters of every layer of a network.
#[derive(Debug, Clone, PartialEq)]
pub struct Weights {
    pub layers: Vec<LayerWeights>,
    pub provenance: Provenance,
    /// The input normalization the network was trained with (`norm_mean` / `norm_std` in
    /// the `.npz`, see `lidar::normalize`), when the file has one.
    pub normalization: Option<Normalization>,
}

/// SplitMix64 (Steele, Lea, Flood 2014): a tiny seeded generator, enough for weight
/// initialization and stable across platforms and crate versions.
struct SplitMix64(u64);

impl SplitMix64 {
    fn next_u64(&mut self) -> u64 {
        self.0 = self.0.wrapping_add(0x9E37_79B9_7F4A_7C15);
        let mut z = self.0;
        z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
        z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
        z ^ (z >> 31)
    }
    /// Uniform in (0, 1].
    fn unit(&mut self) -> f64 {
        ((self.next_u64() >> 11) as f64 + 1.0) / (1u64 << 53) as f64
    }
    /// Standard normal (Box–Muller).
    fn normal(&mut self) -> f64 {
        let (u, v) = (self.unit(), self.unit());
        (-2.0 * u.ln()).sqrt() * (2.0 * std::f64::consts::PI * v).cos()
    }
}

impl Weights {
    /// He (Kaiming) normal initialization for ReLU networks: w ~ N(0, 2 / fan_in),
    /// fan_in = in·K² (He et al. 2015); biases uniform in ±1/√fan_in as PyTorch's
    /// `Conv2d` initializes them. Deterministic for a seed.
    pub fn he(net: &Network, seed: u64) -> Weights {
        let mut rng = SplitMix64(seed ^ 0x005E_ED0F_11E7);
        let k = net.kernel;
        let layers = net
            .layers
            .iter()
            .map(|l| {
                let fan_in = (l.in_channels * k * k) as f64;
                let sd = (2.0 / fan_in).sqrt();
                let weight =
                    Array4::from_shape_simple_fn((l.out_channels, l.in_channels, k, k), || {
                        (rng.normal() * sd) as f32
                    });
                let bound = 1.0 / fan_in.sqrt();
                let bias = Array1::from_shape_simple_fn(l.out_channels, || {
                    ((2.0 * rng.unit() - 1.0) * bound) as f32
                });
                LayerWeights { weight, bias }
            })
            .collect();
        Weights {
            layers,
            provenance: Provenance::Untrained { seed },
            normalization: None,
        }
    }

    /// Whether the weights were trained (loaded from a file that is not a saved initialization).
    pub fn is_trained(&self) -> bool {
        matches!(
            self.provenance,
            Provenance::File(_) | Provenance::Shipped(_)
        )
    }

    /// A short label for reports, "untrained" when the weights never saw data.
    pub fn label(&self) -> String {
        match &self.provenance {
            Provenance::Untrained { seed } => format!("untrained (He-initialized, seed {seed})"),
            Provenance::File(p) => format!("weights from {}", p.display()),
            Provenance::Shipped(name) => {
                format!("shipped trained weights {name} (built in; --weights to use others)")
            }
        }
    }

    /// Reads `conv{i}.weight` / `conv{i}.bias` for every layer of `net` and checks
    /// their shapes; float64 arrays are accepted and converted. `norm_mean` / `norm_std`,
    /// when present, give the input normalization.
    pub fn load(path: &Path, net: &Network) -> Result<Weights> {
        let bytes = std::fs::read(path).map_err(|e| Error::io(path, e))?;
        Self::from_npz_bytes(bytes, &path.display().to_string(), net, || {
            Provenance::File(path.to_path_buf())
        })
    }

    /// `load` from the bytes of an `.npz` (`file` names it in errors); `provenance` is
    /// used unless the file carries the untrained marker.
    pub fn from_npz_bytes(
        bytes: Vec<u8>,
        file: &str,
        net: &Network,
        provenance: impl FnOnce() -> Provenance,
    ) -> Result<Weights> {
        let file = file.to_string();
        let mut npz = NpzReader::new(Cursor::new(bytes))
            .map_err(|e| Error::input(&file, format!("not a NumPy .npz archive ({e})")))?;
        let names = npz
            .names()
            .map_err(|e| Error::input(&file, format!("unreadable .npz archive ({e})")))?;
        let extra = format!("conv{}.weight", net.layers.len() + 1);
        if names.contains(&extra) {
            return Err(Error::input(
                &file,
                format!(
                    "holds {extra}, but the design point has {} layers",
                    net.layers.len()
                ),
            )
            .at(Location::Array(extra)));
        }
        let k = net.kernel;
        let mut layers = Vec::with_capacity(net.layers.len());
        for l in &net.layers {
            let wname = format!("conv{}.weight", l.index);
            let bname = format!("conv{}.bias", l.index);
            let w = read_f32(&mut npz, &file, &names, &wname)?;
            check_shape(
                &file,
                &wname,
                w.shape(),
                &[l.out_channels, l.in_channels, k, k],
                "[out, in, k, k]",
            )?;
            let b = read_f32(&mut npz, &file, &names, &bname)?;
            check_shape(&file, &bname, b.shape(), &[l.out_channels], "[out]")?;
            let weight = w
                .into_dimensionality::<ndarray::Ix4>()
                .map_err(|e| Error::input(&file, e.to_string()).at(Location::Array(wname)))?;
            let bias = b
                .into_dimensionality::<ndarray::Ix1>()
                .map_err(|e| Error::input(&file, e.to_string()).at(Location::Array(bname)))?;
            layers.push(LayerWeights { weight, bias });
        }
        let provenance = if names.iter().any(|n| n == UNTRAINED_MARKER) {
            let seed = npz
                .by_name::<ndarray::OwnedRepr<u64>, IxDyn>(UNTRAINED_MARKER)
                .ok()
                .and_then(|a| a.iter().next().copied())
                .unwrap_or(0);
            Provenance::Untrained { seed }
        } else {
            provenance()
        };
        let normalization = if names.iter().any(|n| n == normalize::NPZ_MEAN)
            || names.iter().any(|n| n == normalize::NPZ_STD)
        {
            Some(Normalization::from_npz(&mut npz, &file)?)
        } else {
            None
        };
        Ok(Weights {
            layers,
            provenance,
            normalization,
        })
    }

    /// Writes every layer as `conv{i}.weight` / `conv{i}.bias` (float32) to an `.npz`,
    /// atomically. Untrained weights carry a marker so they stay labelled untrained.
    pub fn save(&self, path: &Path) -> Result<()> {
        let io =
            |e: ndarray_npy::WriteNpzError| Error::io(path, std::io::Error::other(e.to_string()));
        let mut w = NpzWriter::new(Cursor::new(Vec::new()));
        for (i, l) in self.layers.iter().enumerate() {
            w.add_array(format!("conv{}.weight", i + 1), &l.weight)
                .map_err(io)?;
            w.add_array(format!("conv{}.bias", i + 1), &l.bias)
                .map_err(io)?;
        }
        if let Some(n) = &self.normalization {
            n.add_to_npz(&mut w).map_err(io)?;
        }
        if let Provenance::Untrained { seed } = self.provenance {
            w.add_array(UNTRAINED_MARKER, &ndarray::arr1(&[seed]))
                .map_err(io)?;
        }
        let bytes = w.finish().map_err(io)?.into_inner();
        crate::util::fsio::write_atomic(path, &bytes)
    }
}

fn check_shape(file: &str, name: &str, got: &[usize], want: &[usize], what: &str) -> Result<()> {
    if got != want {
        return Err(Error::input(
            file,
            format!("shape {got:?}, but the design point needs {want:?} {what}"),
        )
        .at(Location::Array(name.to_string())));
    }
    Ok(())
}

fn read_f32(
    npz: &mut NpzReader<Cursor<Vec<u8>>>,
    file: &str,
    names: &[String],
    name: &str,
) -> Result<ArrayD<f32>> {
    if !names.iter().any(|n| n == name) {
        let mut have: Vec<&str> = names.iter().map(String::as_str).collect();
        have.sort_unstable();
        let shown = if have.is_empty() {
            "none".to_string()
        } else {
            have.iter().take(6).copied().collect::<Vec<_>>().join(", ")
                + if have.len() > 6 { ", …" } else { "" }
        };
        return Err(
            Error::input(file, format!("missing array (the file has: {shown})"))
                .at(Location::Array(name.to_string())),
        );
    }
    let bad =
        |e: ReadNpzError| Error::input(file, e.to_string()).at(Location::Array(name.to_string()));
    let a = match npz.by_name::<ndarray::OwnedRepr<f32>, IxDyn>(name) {
        Ok(a) => a,
        Err(ReadNpzError::Npy(ReadNpyError::WrongDescriptor(_))) => npz
            .by_name::<ndarray::OwnedRepr<f64>, IxDyn>(name)
            .map_err(|e| match e {
                ReadNpzError::Npy(ReadNpyError::WrongDescriptor(d)) => {
                    Error::input(file, format!("element type {d} is not float32 or float64"))
                        .at(Location::Array(name.to_string()))
                }
                e => bad(e),
            })?
            .mapv(|v| v as f32),
        Err(e) => return Err(bad(e)),
    };
    if let Some(i) = a.iter().position(|v| !v.is_finite()) {
        return Err(
            Error::input(file, format!("element {i} is not a finite number"))
                .at(Location::Array(name.to_string())),
        );
    }
    Ok(a)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::arch::Plan;
    use crate::config::DesignPoint;

    fn small() -> Network {
        let mut dp = DesignPoint::paper();
        dp.network.rows = 4;
        dp.network.cols = 8;
        dp.network.layers = 3;
        dp.network.filters = 4;
        dp.network.input_channels = 3;
        Network::from_plan(&Plan::new(&dp))
    }

    #[test]
    fn he_is_deterministic_and_scaled() {
        let n = small();
        let a = Weights::he(&n, 7);
        assert_eq!(a, Weights::he(&n, 7));
        assert_ne!(a, Weights::he(&n, 8));
        assert_eq!(a.layers[0].weight.shape(), &[4, 3, 5, 5]);
        assert_eq!(a.layers[2].bias.len(), 2);
        let big = Network {
            layers: vec![super::super::Layer {
                index: 1,
                in_channels: 64,
                out_channels: 64,
                relu: true,
            }],
            ..n
        };
        let w = Weights::he(&big, 1);
        let v = &w.layers[0].weight;
        let var = v.iter().map(|x| (*x as f64).powi(2)).sum::<f64>() / v.len() as f64;
        let want = 2.0 / (64.0 * 25.0);
        assert!((var / want - 1.0).abs() < 0.05, "variance {var} vs {want}");
    }

    #[test]
    fn save_load_round_trip_keeps_untrained_label() {
        let n = small();
        let w = Weights::he(&n, 3);
        let dir = tempfile::tempdir().unwrap();
        let p = dir.path().join("w.npz");
        w.save(&p).unwrap();
        let r = Weights::load(&p, &n).unwrap();
        assert_eq!(r.layers, w.layers);
        assert_eq!(r.provenance, Provenance::Untrained { seed: 3 });
        assert_eq!(r.normalization, None);
        let mut w2 = w.clone();
        w2.normalization = Some(Normalization::identity());
        w2.save(&p).unwrap();
        assert_eq!(
            Weights::load(&p, &n).unwrap().normalization,
            Some(Normalization::identity())
        );
        assert!(!r.is_trained());
    }

    #[test]
    fn wrong_shape_names_array_and_both_shapes() {
        let n = small();
        let mut w = Weights::he(&n, 3);
        w.provenance = Provenance::File("x".into());
        w.layers[1].weight = Array4::zeros((4, 5, 5, 5));
        let dir = tempfile::tempdir().unwrap();
        let p = dir.path().join("w.npz");
        w.save(&p).unwrap();
        let e = Weights::load(&p, &n).unwrap_err().to_string();
        assert!(
            e.contains("conv2.weight") && e.contains("[4, 5, 5, 5]") && e.contains("[4, 4, 5, 5]"),
            "{e}"
        );
    }

    #[test]
    fn not_npz_is_one_line() {
        let dir = tempfile::tempdir().unwrap();
        let p = dir.path().join("w.npz");
        std::fs::write(&p, b"hello").unwrap();
        let e = Weights::load(&p, &small()).unwrap_err().to_string();
        assert!(e.contains("not a NumPy .npz") && !e.contains('\n'), "{e}");
    }
}
