//! Training checkpoints: one `.npz` holding the weights and normalization under the names
//! of a weights file (so a checkpoint also loads as weights), Adam's moments
//! (`adam.m.conv{i}.weight`, …), and the training state: counters and network geometry
//! (`train.state`), the options and the epoch log (`train.options`, `train.log`, JSON as
//! bytes) and the class weights (`train.class_weights`).

use super::adam::Moments;
use super::step::Params;
use super::{EpochLog, TrainOptions};
use crate::error::{Error, Location, Result};
use crate::nn::{Network, Weights};
use ndarray::{Array1, ArrayD, IxDyn};
use ndarray_npy::{NpzReader, NpzWriter};
use std::io::Cursor;
use std::path::Path;

const STATE: &str = "train.state";
const OPTIONS: &str = "train.options";
const LOG: &str = "train.log";
const CLASS_W: &str = "train.class_weights";
/// Layout version of `train.state`.
const VERSION: u64 = 1;

/// Everything needed to continue a training run exactly where it stopped.
#[derive(Debug, Clone)]
pub struct Checkpoint {
    pub weights: Weights,
    pub moments: Vec<(Moments, Moments)>,
    pub epochs_done: usize,
    pub step: u64,
    pub options: TrainOptions,
    pub class_weights: Vec<f32>,
    pub log: Vec<EpochLog>,
}

/// The geometry a checkpoint records: rows, cols, kernel, layers, input channels,
/// filters, classes.
fn geometry(net: &Network) -> [u64; 7] {
    let filters = if net.layers.len() > 1 {
        net.layers[0].out_channels
    } else {
        0
    };
    [
        net.rows as u64,
        net.cols as u64,
        net.kernel as u64,
        net.layers.len() as u64,
        net.input_channels as u64,
        filters as u64,
        net.classes as u64,
    ]
}

fn describe(g: &[u64]) -> String {
    format!(
        "{} × {} window, {} layers of {}×{} kernels, {} input channels, {} filters, {} classes",
        g[0], g[1], g[3], g[2], g[2], g[4], g[5], g[6]
    )
}

impl Checkpoint {
    /// Writes the checkpoint atomically.
    pub fn save(&self, path: &Path, net: &Network) -> Result<()> {
        let io =
            |e: ndarray_npy::WriteNpzError| Error::io(path, std::io::Error::other(e.to_string()));
        let mut w = NpzWriter::new(Cursor::new(Vec::new()));
        for (i, (l, (mw, mb))) in self.weights.layers.iter().zip(&self.moments).enumerate() {
            let n = i + 1;
            w.add_array(format!("conv{n}.weight"), &l.weight)
                .map_err(io)?;
            w.add_array(format!("conv{n}.bias"), &l.bias).map_err(io)?;
            for (name, vals) in [
                (format!("adam.m.conv{n}.weight"), &mw.m),
                (format!("adam.v.conv{n}.weight"), &mw.v),
                (format!("adam.m.conv{n}.bias"), &mb.m),
                (format!("adam.v.conv{n}.bias"), &mb.v),
            ] {
                w.add_array(name, &Array1::from(vals.clone())).map_err(io)?;
            }
        }
        if let Some(n) = &self.weights.normalization {
            n.add_to_npz(&mut w).map_err(io)?;
        }
        let mut state = vec![VERSION, self.epochs_done as u64, self.step];
        state.extend(geometry(net));
        w.add_array(STATE, &Array1::from(state)).map_err(io)?;
        w.add_array(OPTIONS, &json_bytes(&self.options)?)
            .map_err(io)?;
        w.add_array(LOG, &json_bytes(&self.log)?).map_err(io)?;
        w.add_array(CLASS_W, &Array1::from(self.class_weights.clone()))
            .map_err(io)?;
        let bytes = w.finish().map_err(io)?.into_inner();
        crate::util::fsio::write_atomic(path, &bytes)
    }

    /// Reads a checkpoint for `net`; a checkpoint of another network (another design
    /// point) is an error naming what differs.
    pub fn load(path: &Path, net: &Network) -> Result<Checkpoint> {
        let file = path.display().to_string();
        // The weights part, with its shape checks (array, its shape and the needed one).
        let mut weights = Weights::load(path, net)?;
        let bytes = std::fs::read(path).map_err(|e| Error::io(path, e))?;
        let mut npz = NpzReader::new(Cursor::new(bytes))
            .map_err(|e| Error::input(&file, format!("not a NumPy .npz archive ({e})")))?;
        let names = npz
            .names()
            .map_err(|e| Error::input(&file, format!("unreadable .npz archive ({e})")))?;
        if !names.iter().any(|n| n == STATE) {
            return Err(Error::input(
                &file,
                "not a training checkpoint (it has weights but no training state); \
                 checkpoints are written by `train` every epoch",
            )
            .at(Location::Array(STATE.into())));
        }
        let state: Vec<u64> = read(&mut npz, &file, STATE)?;
        if state.len() != 10 || state[0] != VERSION {
            return Err(Error::input(
                &file,
                format!("training state of {} values, layout version {:?}; this build reads version {VERSION} (10 values)", state.len(), state.first()),
            )
            .at(Location::Array(STATE.into())));
        }
        let want = geometry(net);
        if state[3..] != want {
            return Err(Error::input(
                &file,
                format!(
                    "checkpoint of a {}, but the design point's network is a {}",
                    describe(&state[3..]),
                    describe(&want)
                ),
            )
            .at(Location::Array(STATE.into())));
        }
        let mut moments = Vec::with_capacity(net.layers.len());
        for (i, l) in weights.layers.iter().enumerate() {
            let n = i + 1;
            let mut get = |name: String, len: usize| -> Result<Vec<f32>> {
                let v: Vec<f32> = read(&mut npz, &file, &name)?;
                if v.len() != len {
                    return Err(Error::input(
                        &file,
                        format!("{} Adam moments for {len} parameters", v.len()),
                    )
                    .at(Location::Array(name)));
                }
                Ok(v)
            };
            let (nw, nb) = (l.weight.len(), l.bias.len());
            let mw = Moments {
                m: get(format!("adam.m.conv{n}.weight"), nw)?,
                v: get(format!("adam.v.conv{n}.weight"), nw)?,
            };
            let mb = Moments {
                m: get(format!("adam.m.conv{n}.bias"), nb)?,
                v: get(format!("adam.v.conv{n}.bias"), nb)?,
            };
            moments.push((mw, mb));
        }
        let options: TrainOptions = from_json(&mut npz, &file, OPTIONS)?;
        let log: Vec<EpochLog> = from_json(&mut npz, &file, LOG)?;
        let class_weights: Vec<f32> = read(&mut npz, &file, CLASS_W)?;
        if class_weights.len() != net.classes {
            return Err(Error::input(
                &file,
                format!(
                    "{} class weights for a network of {} classes",
                    class_weights.len(),
                    net.classes
                ),
            )
            .at(Location::Array(CLASS_W.into())));
        }
        if weights.normalization.is_none() {
            return Err(
                Error::input(&file, "no input normalization (norm_mean / norm_std)")
                    .at(Location::Array(crate::lidar::normalize::NPZ_MEAN.into())),
            );
        }
        weights.provenance = crate::nn::Provenance::File(path.to_path_buf());
        Ok(Checkpoint {
            weights,
            moments,
            epochs_done: state[1] as usize,
            step: state[2],
            options,
            class_weights,
            log,
        })
    }
}

fn read<T: ndarray_npy::ReadableElement + Copy>(
    npz: &mut NpzReader<Cursor<Vec<u8>>>,
    file: &str,
    name: &str,
) -> Result<Vec<T>> {
    let a: ArrayD<T> = npz
        .by_name::<ndarray::OwnedRepr<T>, IxDyn>(name)
        .map_err(|e| Error::input(file, e.to_string()).at(Location::Array(name.into())))?;
    Ok(a.iter().copied().collect())
}

fn from_json<T: serde::de::DeserializeOwned>(
    npz: &mut NpzReader<Cursor<Vec<u8>>>,
    file: &str,
    name: &str,
) -> Result<T> {
    let b: Vec<u8> = read(npz, file, name)?;
    serde_json::from_slice(&b).map_err(|e| {
        Error::input(file, format!("unreadable JSON ({e})")).at(Location::Array(name.into()))
    })
}

/// A value as JSON text in a byte array.
fn json_bytes<T: serde::Serialize>(v: &T) -> Result<Array1<u8>> {
    let s = serde_json::to_string(v).map_err(|e| Error::Invalid(e.to_string()))?;
    Ok(Array1::from(s.into_bytes()))
}

/// Zero moments for every parameter vector of `p`: (weights, bias) per layer.
pub fn zero_moments(p: &Params) -> Vec<(Moments, Moments)> {
    p.layers
        .iter()
        .map(|(w, b)| (Moments::zeros(w.len()), Moments::zeros(b.len())))
        .collect()
}
