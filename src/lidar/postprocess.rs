//! The paper's post-processing: in each column of the network output, the furthest cell
//! classified as road; its (lowest) point projected to the target view; a polyline through
//! those points, closed by a straight base line, is the contour of the drivable area,
//! filled by scan line. In the BEV the base line runs through the sensor (the polygon is
//! the fan of rays to the furthest road points; clipped to the grid it becomes the near
//! edge); in the camera image it is the bottom image row.

use crate::error::{Error, Result};
use crate::lidar::bev::{self, BevMask};
use crate::lidar::kitti::Calib;
use crate::lidar::projection::Projection;
use ndarray::Array2;

/// Levels of the soft BEV probability map the road metrics are computed on (thresholds
/// l / levels of the cell scores, one polygon each).
pub const BEV_LEVELS: usize = 16;

/// Score at or above which a cell counts as road (scores are probabilities, or 0/1 classes).
pub const DEFAULT_THRESHOLD: f32 = 0.5;

/// The furthest road cell of one column and its lowest point (x, y, z in metres).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ContourPoint {
    pub col: usize,
    pub row: usize,
    pub xyz: [f32; 3],
}

fn check_shape(proj: &Projection, scores: &Array2<f32>) -> Result<()> {
    if scores.dim() != proj.mask.dim() {
        return Err(Error::Invalid(format!(
            "road scores are {:?} cells but the projection is {:?}",
            scores.dim(),
            proj.mask.dim()
        )));
    }
    Ok(())
}

/// Per column (left to right), the occupied cell with score ≥ `threshold` whose lowest
/// point is furthest from the sensor in the ground plane; columns without one are skipped.
pub fn furthest_road_points(
    proj: &Projection,
    scores: &Array2<f32>,
    threshold: f32,
) -> Result<Vec<ContourPoint>> {
    check_shape(proj, scores)?;
    let mut out = Vec::new();
    for j in 0..proj.cols() {
        let mut best: Option<(f32, ContourPoint)> = None;
        for i in 0..proj.rows() {
            // NaN scores never count as road.
            if scores[[i, j]].is_nan() || scores[[i, j]] < threshold {
                continue;
            }
            let Some(p) = proj.low_point(i, j) else {
                continue;
            };
            let d = (p[0] * p[0] + p[1] * p[1]).sqrt();
            if best.is_none_or(|(bd, _)| d > bd) {
                best = Some((
                    d,
                    ContourPoint {
                        col: j,
                        row: i,
                        xyz: p,
                    },
                ));
            }
        }
        if let Some((_, c)) = best {
            out.push(c);
        }
    }
    Ok(out)
}

/// The BEV contour polygon (metres): the sensor, then the furthest road points by column.
pub fn contour_polygon_bev(points: &[ContourPoint]) -> Vec<(f64, f64)> {
    let mut poly = Vec::with_capacity(points.len() + 1);
    poly.push((0.0, 0.0));
    poly.extend(points.iter().map(|c| (c.xyz[0] as f64, c.xyz[1] as f64)));
    poly
}

/// The road in the KITTI BEV grid from per-cell road scores at `DEFAULT_THRESHOLD`.
pub fn road_polygon_bev(proj: &Projection, scores: &Array2<f32>) -> Result<BevMask> {
    road_polygon_bev_at(proj, scores, DEFAULT_THRESHOLD)
}

/// `road_polygon_bev` at a given score threshold.
pub fn road_polygon_bev_at(
    proj: &Projection,
    scores: &Array2<f32>,
    threshold: f32,
) -> Result<BevMask> {
    let pts = furthest_road_points(proj, scores, threshold)?;
    let mut m = BevMask::empty();
    if pts.len() >= 2 {
        m.road = bev::fill_polygon_m(&contour_polygon_bev(&pts));
    }
    Ok(m)
}

/// A BEV road-probability map for the devkit metrics: the post-processing run at score
/// thresholds l/`levels` (l = 1…levels); each cell gets the highest threshold whose
/// polygon covers it (0 if none). With hard 0/1 scores it equals the hard mask.
pub fn road_probability_bev(
    proj: &Projection,
    scores: &Array2<f32>,
    levels: usize,
) -> Result<Array2<f32>> {
    check_shape(proj, scores)?;
    let levels = levels.max(1);
    let mut prob = Array2::<f32>::zeros((bev::ROWS, bev::COLS));
    for l in 1..=levels {
        let t = l as f32 / levels as f32;
        let m = road_polygon_bev_at(proj, scores, t)?;
        for (p, &r) in prob.iter_mut().zip(m.road.iter()) {
            if r {
                *p = t;
            }
        }
    }
    Ok(prob)
}

/// The road in the camera image (`size` = (width, height) pixels): the furthest road
/// points projected with `calib`, a polyline through them, closed along the bottom row.
pub fn road_polygon_camera(
    proj: &Projection,
    scores: &Array2<f32>,
    threshold: f32,
    calib: &Calib,
    size: (u32, u32),
) -> Result<Array2<bool>> {
    let (w, h) = (size.0 as usize, size.1 as usize);
    let pts = furthest_road_points(proj, scores, threshold)?;
    let uv: Vec<(f64, f64)> = pts
        .iter()
        .filter_map(|c| calib.velo_to_image([c.xyz[0] as f64, c.xyz[1] as f64, c.xyz[2] as f64]))
        // Pixel centres are at integer coordinates; the fill tests centres at +½.
        .map(|(u, v)| (u + 0.5, v + 0.5))
        .collect();
    if uv.len() < 2 {
        return Ok(Array2::from_elem((h, w), false));
    }
    let mut poly = uv.clone();
    let bottom = h as f64 + 1.0;
    poly.push((uv[uv.len() - 1].0, bottom));
    poly.push((uv[0].0, bottom));
    Ok(bev::fill_polygon(&poly, h, w))
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::lidar::kitti::{reindex, Point};
    use crate::lidar::projection::{project, ProjectionConfig};

    /// A flat ground ring at 20 m ahead, ±50°, on row 40.
    fn ring(dist: f32) -> Vec<Point> {
        let mut pts: Vec<Point> = (0..500)
            .map(|k| {
                let a = (-50.0 + k as f32 * 0.2).to_radians();
                Point::new(dist * a.cos(), dist * a.sin(), -1.73, 0.2)
            })
            .collect();
        reindex(&mut pts);
        pts
    }

    #[test]
    fn furthest_points_make_a_fan() {
        let cfg = ProjectionConfig::by_elevation();
        let mut pts = ring(20.0);
        pts.extend(ring(10.0));
        reindex(&mut pts);
        let p = project(&pts, &cfg);
        let all = p.mask.mapv(|m| if m { 1.0f32 } else { 0.0 });
        let c = furthest_road_points(&p, &all, 0.5).unwrap();
        assert!(c.len() > 200);
        for cp in &c {
            let d = (cp.xyz[0].powi(2) + cp.xyz[1].powi(2)).sqrt();
            assert!((d - 20.0).abs() < 1e-3, "{d}");
        }
        let m = road_polygon_bev(&p, &all).unwrap();
        // Inside the fan at 15 m ahead; outside beyond 20 m.
        let (r, cc) = bev::cell_of(15.0, 0.0).unwrap();
        assert!(m.road[[r, cc]]);
        let (r, cc) = bev::cell_of(21.0, 0.0).unwrap();
        assert!(!m.road[[r, cc]]);
        // Area ≈ sector of radius 20 m, ±50°, within the grid: check a point near the edge.
        let (r, cc) = bev::cell_of(12.0, 9.0).unwrap();
        assert!(m.road[[r, cc]]);
        let prob = road_probability_bev(&p, &all, 4).unwrap();
        assert_eq!(prob.mapv(|v| v > 0.0), m.road);
        assert!(road_polygon_bev(&p, &Array2::zeros((3, 3))).is_err());
    }

    #[test]
    fn camera_polygon_reaches_the_bottom() {
        let text = "P2: 700 0 600 0 0 700 180 0 0 0 1 0\nR0_rect: 1 0 0 0 1 0 0 0 1\n\
                    Tr_velo_to_cam: 0 -1 0 0 0 0 -1 0 1 0 0 0\n";
        let calib = Calib::parse(text, "c").unwrap();
        let pts = ring(20.0);
        let p = project(&pts, &ProjectionConfig::by_elevation());
        let all = p.mask.mapv(|m| if m { 1.0f32 } else { 0.0 });
        let m = road_polygon_camera(&p, &all, 0.5, &calib, (1242, 375)).unwrap();
        // Ground 20 m ahead, 1.73 m down: v = 180 + 700 · 1.73 / 20 ≈ 240.6.
        assert!(m[[300, 600]] && m[[374, 600]] && !m[[230, 600]]);
    }
}
