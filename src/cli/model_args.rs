//! The options `validate` and `segment` share: where the weights and the fixed-point
//! formats of a model come from.

use crate::datapath::validate::{self as v, ScanSource};
use crate::datapath::{Method, Quantization};
use crate::error::{Error, Result};
use crate::nn::{Network, Weights};
use std::path::PathBuf;

#[derive(Debug, clap::Args)]
pub struct ModelArgs {
    /// Weights (.npz, PyTorch names conv{i}.weight / conv{i}.bias); default: the shipped
    /// trained weights for the paper's network (configs/weights/paper_xcku115.npz, built
    /// in) when the design's network has their shapes, else untrained He-initialized weights.
    #[arg(long)]
    pub weights: Option<PathBuf>,
    /// Seed of the He initialization when no --weights is given and the shipped weights do
    /// not fit the design's network.
    #[arg(long, default_value_t = 1)]
    pub seed: u64,
    /// Fixed-point formats to use (a JSON file from `validate --save-quant`) instead of
    /// calibrating.
    #[arg(long)]
    pub quant: Option<PathBuf>,
    /// Calibration scans, synthetic:N[:SEED] or a folder (the formats, and the input
    /// normalization when the weights have none).
    #[arg(long, default_value = "synthetic:4:1000")]
    pub calib: String,
    /// How activation ranges are measured: max-abs or percentile:P.
    #[arg(long, default_value = "max-abs")]
    pub calib_method: String,
}

/// What `validate::Model::new` takes besides the plan.
pub struct ModelInputs {
    pub weights: Weights,
    pub calib: Vec<v::Scan>,
    pub quant: Option<Quantization>,
    pub method: Method,
}

impl ModelArgs {
    /// Loads `--weights` (without it, the shipped weights where they fit the network, else
    /// He-initialized ones: `validate::default_weights`), and parses --calib-method, --calib
    /// and --quant; calibration scans are loaded only when something needs them.
    pub fn load(&self, plan: &crate::arch::Plan, net: &Network) -> Result<ModelInputs> {
        let weights = match &self.weights {
            Some(p) => Weights::load(p, net)?,
            None => v::default_weights(net, self.seed),
        };
        let method = Method::parse(&self.calib_method)
            .map_err(|m| Error::Invalid(format!("--calib-method {m}")))?;
        let quant = self
            .quant
            .as_ref()
            .map(|p| Quantization::load(p, plan))
            .transpose()?;
        let src = ScanSource::parse(&self.calib, 1000)
            .map_err(|m| Error::Invalid(format!("--calib {m}")))?;
        let calib = if quant.is_none() || weights.normalization.is_none() {
            v::load_scans(&src)?
        } else {
            Vec::new()
        };
        Ok(ModelInputs {
            weights,
            calib,
            quant,
            method,
        })
    }
}
