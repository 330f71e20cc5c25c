//! Summary numbers of a scan, to compare real and synthetic scans: rings found, window
//! coverage, ranges, elevations, intensities, points per ring.

use crate::lidar::kitti::Point;
use crate::lidar::projection::{self, ProjectionConfig, RingMode};
use serde::Serialize;

/// Min, median and max of a quantity.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct Spread {
    pub min: f64,
    pub median: f64,
    pub max: f64,
}

impl Spread {
    /// Of `v` (sorted in place); zeros when empty.
    pub fn of(v: &mut [f64]) -> Spread {
        if v.is_empty() {
            return Spread {
                min: 0.0,
                median: 0.0,
                max: 0.0,
            };
        }
        v.sort_by(|a, b| a.total_cmp(b));
        Spread {
            min: v[0],
            median: v[v.len() / 2],
            max: v[v.len() - 1],
        }
    }
}

/// What `scans inspect` reports.
#[derive(Debug, Clone, Serialize)]
pub struct ScanStats {
    pub points: usize,
    /// Rings from the file order (azimuth wraps) and laser rows hit by elevation.
    pub rings_scan_order: usize,
    pub rings_elevation: usize,
    /// Fraction of the window's cells holding a point, rings by scan order / by elevation.
    pub coverage_scan_order: f64,
    pub coverage_elevation: f64,
    pub points_in_window: usize,
    pub range_m: Spread,
    /// Fraction of points with range under 10 m, 10–20 m, 20–40 m, over 40 m.
    pub range_fractions: [f64; 4],
    pub elevation_deg: Spread,
    pub z_m: Spread,
    pub intensity: Spread,
    pub intensity_mean: f64,
    /// Points per ring (scan order).
    pub points_per_ring: Spread,
}

/// Computes the stats of a scan for the window geometry of `cfg` (its ring mode is ignored:
/// both are reported).
pub fn scan_stats(points: &[Point], cfg: &ProjectionConfig) -> ScanStats {
    let so = ProjectionConfig {
        ring_mode: RingMode::ScanOrder,
        ..cfg.clone()
    };
    let el = ProjectionConfig {
        ring_mode: RingMode::Elevation,
        ..cfg.clone()
    };
    let rings = projection::assign_rings(points, &so);
    let p_so = projection::project_with_rings(points, &rings, &so);
    let p_el = projection::project(points, &el);
    let mut r: Vec<f64> = points.iter().map(|p| p.range() as f64).collect();
    let mut bins = [0usize; 4];
    for &v in &r {
        let b = if v < 10.0 {
            0
        } else if v < 20.0 {
            1
        } else if v < 40.0 {
            2
        } else {
            3
        };
        bins[b] += 1;
    }
    let n = points.len().max(1) as f64;
    let mut e: Vec<f64> = points
        .iter()
        .map(|p| {
            (p.z as f64)
                .atan2(((p.x as f64).powi(2) + (p.y as f64).powi(2)).sqrt())
                .to_degrees()
        })
        .collect();
    let mut z: Vec<f64> = points.iter().map(|p| p.z as f64).collect();
    let mut it: Vec<f64> = points.iter().map(|p| p.intensity as f64).collect();
    let imean = it.iter().sum::<f64>() / n;
    let mut per = vec![0f64; rings.found];
    for &k in &rings.ring {
        if k >= 0 {
            if let Some(c) = per.get_mut(k as usize) {
                *c += 1.0;
            }
        }
    }
    ScanStats {
        points: points.len(),
        rings_scan_order: rings.found,
        rings_elevation: p_el.rings_found,
        coverage_scan_order: p_so.coverage(),
        coverage_elevation: p_el.coverage(),
        points_in_window: p_so.points_in_window,
        range_m: Spread::of(&mut r),
        range_fractions: bins.map(|b| b as f64 / n),
        elevation_deg: Spread::of(&mut e),
        z_m: Spread::of(&mut z),
        intensity: Spread::of(&mut it),
        intensity_mean: imean,
        points_per_ring: Spread::of(&mut per),
    }
}
