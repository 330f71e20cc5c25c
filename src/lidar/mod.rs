//! The LiDAR side of the paper: KITTI Velodyne scans in and out, the 64 × 256 × 16
//! spherical projection the CNN reads, synthetic HDL-64E S2 scans of procedural road
//! scenes with per-point labels and an exact BEV road ground truth, the paper's
//! post-processing (furthest road cell per column → polygon → filled BEV mask) and the
//! KITTI road devkit metrics (MaxF, AP).
//!
//! Typical use (the inference and training code build on exactly this):
//! ```no_run
//! use roadseg_dse::lidar::{self, bev, kitti, labels, metrics, postprocess, projection};
//! # fn main() -> roadseg_dse::Result<()> {
//! // A real scan: the network input and what maps cells back to points.
//! let pts = kitti::read_bin(std::path::Path::new("000000.bin"))?;
//! let proj = projection::project(&pts, &projection::ProjectionConfig::default());
//! assert_eq!(proj.channels.shape(), &[16, 64, 256]);
//!
//! // A synthetic scan with labels and its exact BEV ground truth.
//! let scene = lidar::generate_scene(7, &lidar::SceneParams::default());
//! let scan = lidar::scan(&scene, &lidar::hdl64::Sensor::default(), 7);
//! let proj = projection::project(&scan.points, &Default::default());
//! let target = labels::road_target(&proj, &scan.labels); // [64, 256], 1.0 = road cell
//!
//! // A network's per-cell road scores → BEV road mask → KITTI metrics.
//! let scores = target.clone();
//! let soft = postprocess::road_probability_bev(&proj, &scores, 16)?;
//! let m = metrics::evaluate(&[metrics::Sample::new(soft, scene.bev_ground_truth())])?;
//! println!("MaxF {:.2} %, AP {:.2} %", 100.0 * m.max_f, 100.0 * m.ap);
//! let _hard: bev::BevMask = postprocess::road_polygon_bev(&proj, &scores)?;
//! # Ok(())
//! # }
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
