//! The LiDAR side of the paper: KITTI Velodyne scans in and out, the 64 × 256 × 16
//! spherical projection the CNN reads, synthetic HDL-64E S2 scans of procedural road
//! scenes with per-point labels and an exact BEV road ground truth, the paper's
//! post-processing (furthest road cell per column → polygon → filled BEV mask) and the
//! KITTI road devkit metrics (MaxF, AP).
//!
//! Typical use (the inference and training code build on exactly this):
//! ```no_run
//! use roadseg_dse::lidar::{kitti, projection, postprocess, metrics, bev};
//! let pts = kitti::read_bin(std::path::Path::new("000000.bin")).unwrap();
//! let proj = projection::project(&pts, &projection::ProjectionConfig::default());
//! // proj.channels: Array3<f32> [16, 64, 256], the network input (before normalization).
//! let road = proj.mask.mapv(|m| if m { 1.0f32 } else { 0.0 }); // a network's road scores
//! let mask = postprocess::road_polygon_bev(&proj, &road, 0.5);
//! let gt = bev::BevMask::empty();
//! let m = metrics::evaluate(&[metrics::Sample::new(mask.to_probability(), gt.clone())]).unwrap();
//! println!("MaxF {:.2} %", 100.0 * m.max_f);
//! ```

pub mod bev;
pub mod hdl64;
pub mod images;
pub mod kitti;
pub mod labels;
pub mod metrics;
pub mod normalize;
pub mod postprocess;
pub mod projection;
pub mod raycast;
pub mod rng;
pub mod scene;
pub mod stats;

pub use kitti::{read_bin, Point};
pub use labels::Label;
pub use projection::{project, Projection, ProjectionConfig, RingMode};
pub use raycast::{scan, LabeledScan};
pub use scene::{generate_scene, Scene, SceneParams};
