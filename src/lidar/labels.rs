//! Per-point labels of synthetic scans (road, sidewalk, curb, terrain, obstacle), their
//! file format, and per-cell labels of a projection for training on cells.
//!
//! File format (`NNNNNN.label`, beside `NNNNNN.bin`): one byte per point in the scan's
//! order, 0 road, 1 sidewalk, 2 curb, 3 terrain, 4 obstacle.

use crate::error::{Error, Location, Result};
use crate::lidar::projection::{Projection, NO_POINT};
use ndarray::Array2;
use serde::Serialize;
use std::path::Path;

/// What a LiDAR point hit.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, PartialOrd, Ord, Serialize)]
#[repr(u8)]
pub enum Label {
    Road = 0,
    Sidewalk = 1,
    Curb = 2,
    Terrain = 3,
    Obstacle = 4,
}

/// Cell value for an empty cell in `cell_labels`.
pub const EMPTY_CELL: u8 = 255;

impl Label {
    pub const ALL: [Label; 5] = [
        Label::Road,
        Label::Sidewalk,
        Label::Curb,
        Label::Terrain,
        Label::Obstacle,
    ];

    pub fn from_u8(v: u8) -> Option<Label> {
        Label::ALL.get(v as usize).copied()
    }

    pub fn name(self) -> &'static str {
        match self {
            Label::Road => "road",
            Label::Sidewalk => "sidewalk",
            Label::Curb => "curb",
            Label::Terrain => "terrain",
            Label::Obstacle => "obstacle",
        }
    }
}

/// Writes a label file atomically.
pub fn write_labels(path: &Path, labels: &[Label]) -> Result<()> {
    let bytes: Vec<u8> = labels.iter().map(|&l| l as u8).collect();
    crate::util::fsio::write_atomic(path, &bytes)
}

/// Reads a label file; it must hold exactly `points` labels with valid codes.
pub fn read_labels(path: &Path, points: usize) -> Result<Vec<Label>> {
    let name = path.display().to_string();
    let bytes = std::fs::read(path).map_err(|e| Error::io(path, e))?;
    if bytes.len() != points {
        return Err(Error::input(
            name,
            format!(
                "{} labels for a scan of {points} points (one byte per point)",
                bytes.len()
            ),
        ));
    }
    bytes
        .iter()
        .enumerate()
        .map(|(i, &b)| {
            Label::from_u8(b).ok_or_else(|| {
                Error::input(
                    name.clone(),
                    format!(
                        "label {b} is not one of 0 road, 1 sidewalk, 2 curb, 3 terrain, 4 obstacle"
                    ),
                )
                .at(Location::Byte(i as u64))
            })
        })
        .collect()
}

/// Per-cell label of a projection: the label of the cell's LOWEST point (the point the
/// post-processing maps the cell back to, and the ground-most return, so a cell whose
/// lowest return is on the road is road even when a car's edge shares it), or
/// `EMPTY_CELL`. `labels` is indexed by `Point::index`.
pub fn cell_labels(proj: &Projection, labels: &[Label]) -> Array2<u8> {
    proj.low.mapv(|idx| {
        if idx == NO_POINT {
            EMPTY_CELL
        } else {
            labels.get(idx as usize).map_or(EMPTY_CELL, |&l| l as u8)
        }
    })
}

/// 1.0 where `cell_labels` is road, 0.0 elsewhere (empty cells included): the training
/// target of a road/not-road network, and an oracle "prediction" for post-processing.
pub fn road_target(proj: &Projection, labels: &[Label]) -> Array2<f32> {
    cell_labels(proj, labels).mapv(|c| if c == Label::Road as u8 { 1.0 } else { 0.0 })
}

/// Points per label.
pub fn histogram(labels: &[Label]) -> [usize; 5] {
    let mut h = [0; 5];
    for &l in labels {
        h[l as usize] += 1;
    }
    h
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn label_file_round_trip_and_errors() {
        let d = tempfile::tempdir().unwrap();
        let p = d.path().join("a.label");
        write_labels(&p, &[Label::Road, Label::Obstacle, Label::Curb]).unwrap();
        assert_eq!(
            read_labels(&p, 3).unwrap(),
            vec![Label::Road, Label::Obstacle, Label::Curb]
        );
        assert!(read_labels(&p, 4)
            .unwrap_err()
            .to_string()
            .contains("3 labels"));
        std::fs::write(&p, [0u8, 9]).unwrap();
        let e = read_labels(&p, 2).unwrap_err().to_string();
        assert!(e.contains("byte offset 1") && e.contains("label 9"), "{e}");
    }
}
