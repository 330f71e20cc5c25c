//! The KITTI road benchmark's bird's-eye-view grid: lateral −10…10 m, forward 6…46 m,
//! 0.05 m cells, 400 columns × 800 rows, row 0 the far edge (46 m), column 0 the left
//! edge (+10 m). Masks are read and written in the devkit's ground-truth colours: red
//! channel > 0 = valid area, blue channel > 0 = road.

use crate::error::{Error, Result};
use ndarray::Array2;
use std::path::Path;

/// Forward extent (m, LiDAR x).
pub const X_MIN: f64 = 6.0;
pub const X_MAX: f64 = 46.0;
/// Lateral extent (m, LiDAR y, positive left).
pub const Y_MIN: f64 = -10.0;
pub const Y_MAX: f64 = 10.0;
/// Cell size (m).
pub const CELL: f64 = 0.05;
/// Grid size: 800 rows (forward), 400 columns (lateral).
pub const ROWS: usize = 800;
pub const COLS: usize = 400;

/// Cell (row, col) holding the ground point (x, y), `None` outside the grid.
pub fn cell_of(x: f64, y: f64) -> Option<(usize, usize)> {
    let r = ((X_MAX - x) / CELL).floor();
    let c = ((Y_MAX - y) / CELL).floor();
    (r >= 0.0 && c >= 0.0 && r < ROWS as f64 && c < COLS as f64).then_some((r as usize, c as usize))
}

/// Centre (x, y) of cell (row, col) in metres.
pub fn centre(r: usize, c: usize) -> (f64, f64) {
    (
        X_MAX - (r as f64 + 0.5) * CELL,
        Y_MAX - (c as f64 + 0.5) * CELL,
    )
}

/// Continuous grid coordinates (col, row) of a ground point: cell (r, c) spans
/// [c, c+1) × [r, r+1).
pub fn to_grid(x: f64, y: f64) -> (f64, f64) {
    ((Y_MAX - y) / CELL, (X_MAX - x) / CELL)
}

/// A BEV road mask with the area where it is defined (KITTI's "valid" area).
#[derive(Debug, Clone, PartialEq)]
pub struct BevMask {
    /// [ROWS, COLS], true = road.
    pub road: Array2<bool>,
    /// [ROWS, COLS], true = evaluated.
    pub valid: Array2<bool>,
}

impl BevMask {
    /// No road, everything valid.
    pub fn empty() -> Self {
        BevMask {
            road: Array2::from_elem((ROWS, COLS), false),
            valid: Array2::from_elem((ROWS, COLS), true),
        }
    }

    /// From a road test at each cell centre (x, y in metres), everything valid.
    pub fn from_fn(mut is_road: impl FnMut(f64, f64) -> bool) -> Self {
        let mut m = Self::empty();
        for ((r, c), v) in m.road.indexed_iter_mut() {
            let (x, y) = centre(r, c);
            *v = is_road(x, y);
        }
        m
    }

    /// 1.0 for road, 0.0 elsewhere: a hard mask as a probability map for the metrics.
    pub fn to_probability(&self) -> Array2<f32> {
        self.road.mapv(|r| if r { 1.0 } else { 0.0 })
    }

    /// Fraction of valid cells that are road.
    pub fn road_fraction(&self) -> f64 {
        let v = self.valid.iter().filter(|&&v| v).count();
        let r = self
            .road
            .iter()
            .zip(self.valid.iter())
            .filter(|(&r, &v)| r && v)
            .count();
        if v == 0 {
            0.0
        } else {
            r as f64 / v as f64
        }
    }

    /// The devkit's ground-truth colours: road (255, 0, 255), valid non-road (255, 0, 0),
    /// invalid (0, 0, 0). Row 0 is the top of the picture (the far edge).
    pub fn to_rgb(&self) -> Vec<u8> {
        let mut px = Vec::with_capacity(ROWS * COLS * 3);
        for (r, v) in self.road.iter().zip(self.valid.iter()) {
            let red = if *v { 255 } else { 0 };
            let blue = if *r && *v { 255 } else { 0 };
            px.extend_from_slice(&[red, 0, blue]);
        }
        px
    }

    /// Writes the mask as a KITTI ground-truth PNG (atomic).
    pub fn write_png(&self, path: &Path) -> Result<()> {
        crate::util::png::write_rgb_png(path, COLS as u32, ROWS as u32, &self.to_rgb())
    }

    /// Reads a KITTI-style ground-truth PNG of 400 × 800 pixels (blue > 0 road, red > 0 valid).
    pub fn read_png(path: &Path) -> Result<Self> {
        let name = path.display().to_string();
        let bytes = std::fs::read(path).map_err(|e| Error::io(path, e))?;
        let img = image::load_from_memory_with_format(&bytes, image::ImageFormat::Png)
            .map_err(|e| Error::input(name.clone(), format!("not a readable PNG: {e}")))?
            .to_rgb8();
        if img.width() as usize != COLS || img.height() as usize != ROWS {
            return Err(Error::input(
                name,
                format!(
                    "BEV ground truth is {} × {} pixels; the KITTI grid is {COLS} × {ROWS}",
                    img.width(),
                    img.height()
                ),
            ));
        }
        let mut m = Self::empty();
        for (x, y, p) in img.enumerate_pixels() {
            m.road[[y as usize, x as usize]] = p[2] > 0;
            m.valid[[y as usize, x as usize]] = p[0] > 0;
        }
        Ok(m)
    }
}

/// Fills a polygon (vertices in continuous grid coordinates (col, row)) by scan line
/// with the even-odd rule: cell (r, c) is inside when its centre (c + ½, r + ½) is.
pub fn fill_polygon(poly: &[(f64, f64)], rows: usize, cols: usize) -> Array2<bool> {
    let mut out = Array2::from_elem((rows, cols), false);
    let n = poly.len();
    if n < 3 {
        return out;
    }
    let mut xs: Vec<f64> = Vec::new();
    for r in 0..rows {
        let yc = r as f64 + 0.5;
        xs.clear();
        for k in 0..n {
            let (x0, y0) = poly[k];
            let (x1, y1) = poly[(k + 1) % n];
            // Half-open rule so a vertex on the line is counted once.
            if (y0 <= yc && yc < y1) || (y1 <= yc && yc < y0) {
                xs.push(x0 + (yc - y0) * (x1 - x0) / (y1 - y0));
            }
        }
        xs.sort_by(|a, b| a.total_cmp(b));
        for pair in xs.chunks_exact(2) {
            // Cells whose centre c + 0.5 lies in [a, b).
            let a = (pair[0] - 0.5).ceil().max(0.0);
            let b = (pair[1] - 0.5).ceil().min(cols as f64);
            let (a, b) = (a as usize, b.max(0.0) as usize);
            for c in a..b.min(cols) {
                out[[r, c]] = true;
            }
        }
    }
    out
}

/// Fills a polygon given in metres (x forward, y left) on the KITTI BEV grid.
pub fn fill_polygon_m(poly_m: &[(f64, f64)]) -> Array2<bool> {
    let g: Vec<(f64, f64)> = poly_m.iter().map(|&(x, y)| to_grid(x, y)).collect();
    fill_polygon(&g, ROWS, COLS)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn grid_corners() {
        assert_eq!(cell_of(45.99, 9.99), Some((0, 0)));
        assert_eq!(cell_of(6.01, -9.99), Some((799, 399)));
        assert_eq!(cell_of(5.99, 0.0), None);
        assert_eq!(cell_of(20.0, 10.01), None);
        let (x, y) = centre(0, 0);
        assert!((x - 45.975).abs() < 1e-12 && (y - 9.975).abs() < 1e-12);
    }

    #[test]
    fn square_fill_counts_cells_by_centre() {
        // Square from (1,1) to (4,3) in grid coords: centres 1.5, 2.5, 3.5 in x; 1.5, 2.5 in y.
        let m = fill_polygon(&[(1.0, 1.0), (4.0, 1.0), (4.0, 3.0), (1.0, 3.0)], 5, 6);
        assert_eq!(m.iter().filter(|&&v| v).count(), 6);
        assert!(m[[1, 1]] && m[[2, 3]] && !m[[3, 1]] && !m[[1, 4]]);
        // A triangle: half of a 4×4 square → cells whose centre is under the diagonal.
        let t = fill_polygon(&[(0.0, 0.0), (4.0, 4.0), (0.0, 4.0)], 4, 4);
        assert_eq!(t.iter().filter(|&&v| v).count(), 6);
    }

    #[test]
    fn rectangle_in_metres_covers_expected_area() {
        // 2 m wide, 10 m long road strip straight ahead: 40 × 200 cells.
        let m = fill_polygon_m(&[(10.0, 1.0), (20.0, 1.0), (20.0, -1.0), (10.0, -1.0)]);
        assert_eq!(m.iter().filter(|&&v| v).count(), 40 * 200);
    }

    #[test]
    fn png_round_trip() {
        let d = tempfile::tempdir().unwrap();
        let mut m = BevMask::from_fn(|x, y| x < 20.0 && y.abs() < 3.0);
        m.valid[[0, 0]] = false;
        let p = d.path().join("gt.png");
        m.write_png(&p).unwrap();
        assert_eq!(BevMask::read_png(&p).unwrap(), m);
    }
}
