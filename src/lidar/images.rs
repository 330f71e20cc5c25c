//! PNG pictures for people: the projection's range, height, intensity and label
//! channels, BEV masks and BEV point plots. Every file is written atomically.

use crate::error::Result;
use crate::lidar::bev;
use crate::lidar::kitti::Point;
use crate::lidar::labels::{Label, EMPTY_CELL};
use crate::lidar::projection::Projection;
use ndarray::Array2;
use std::path::Path;

pub use crate::util::png::write_rgb_png;

/// A perceptual blue → green → yellow → red ramp for t in [0, 1] (piecewise-linear
/// approximation of the "turbo" colormap).
pub fn ramp(t: f64) -> [u8; 3] {
    const STOPS: [[f64; 3]; 6] = [
        [48.0, 18.0, 59.0],
        [70.0, 130.0, 250.0],
        [27.0, 229.0, 181.0],
        [190.0, 238.0, 50.0],
        [250.0, 140.0, 30.0],
        [122.0, 4.0, 3.0],
    ];
    let t = if t.is_finite() {
        t.clamp(0.0, 1.0)
    } else {
        0.0
    };
    let s = t * (STOPS.len() - 1) as f64;
    let k = (s.floor() as usize).min(STOPS.len() - 2);
    let f = s - k as f64;
    let mut out = [0u8; 3];
    for (c, o) in out.iter_mut().enumerate() {
        *o = (STOPS[k][c] * (1.0 - f) + STOPS[k + 1][c] * f).round() as u8;
    }
    out
}

/// Colour of a label: road purple, sidewalk pink, curb yellow, terrain green, obstacle blue.
pub fn label_colour(l: Label) -> [u8; 3] {
    match l {
        Label::Road => [128, 64, 128],
        Label::Sidewalk => [244, 35, 232],
        Label::Curb => [250, 220, 0],
        Label::Terrain => [107, 142, 35],
        Label::Obstacle => [70, 130, 220],
    }
}

/// A [rows, cols] grid of colours, each cell drawn as `sx` × `sy` pixels.
fn grid_png(
    path: &Path,
    rows: usize,
    cols: usize,
    sx: usize,
    sy: usize,
    colour: impl Fn(usize, usize) -> [u8; 3],
) -> Result<()> {
    let (w, h) = (cols * sx, rows * sy);
    let mut px = vec![0u8; w * h * 3];
    for i in 0..rows {
        for j in 0..cols {
            let c = colour(i, j);
            for dy in 0..sy {
                let row = (i * sy + dy) * w;
                for dx in 0..sx {
                    let o = (row + j * sx + dx) * 3;
                    px[o..o + 3].copy_from_slice(&c);
                }
            }
        }
    }
    write_rgb_png(path, w as u32, h as u32, &px)
}

/// One channel of a projection as a colour picture: values mapped linearly from `lo`
/// to `hi` onto `ramp`, empty cells black. Each cell is `sx` × `sy` pixels.
pub fn channel_png(
    path: &Path,
    proj: &Projection,
    channel: usize,
    lo: f32,
    hi: f32,
    sx: usize,
    sy: usize,
) -> Result<()> {
    let span = (hi - lo).max(1e-6) as f64;
    grid_png(path, proj.rows(), proj.cols(), sx, sy, |i, j| {
        if proj.mask[[i, j]] {
            ramp((proj.channels[[channel, i, j]] - lo) as f64 / span)
        } else {
            [0, 0, 0]
        }
    })
}

/// Per-cell labels (from `labels::cell_labels`) as a picture; empty cells black.
pub fn cell_labels_png(path: &Path, cells: &Array2<u8>, sx: usize, sy: usize) -> Result<()> {
    grid_png(path, cells.nrows(), cells.ncols(), sx, sy, |i, j| {
        let v = cells[[i, j]];
        if v == EMPTY_CELL {
            [0, 0, 0]
        } else {
            Label::from_u8(v).map_or([255, 255, 255], label_colour)
        }
    })
}

/// A road-score map ([rows, cols] in [0, 1]) as a picture.
pub fn scores_png(path: &Path, scores: &Array2<f32>, sx: usize, sy: usize) -> Result<()> {
    grid_png(path, scores.nrows(), scores.ncols(), sx, sy, |i, j| {
        ramp(scores[[i, j]] as f64)
    })
}

/// Points seen from above on the KITTI BEV grid, coloured by label when given, else by
/// height (z from −2.5 m to +1 m). Background dark grey; the ground-truth road, when given,
/// tinted.
pub fn bev_points_png(
    path: &Path,
    points: &[Point],
    labels: Option<&[Label]>,
    gt: Option<&bev::BevMask>,
) -> Result<()> {
    let mut px = vec![24u8; bev::ROWS * bev::COLS * 3];
    if let Some(g) = gt {
        for ((r, c), &road) in g.road.indexed_iter() {
            if road {
                let o = (r * bev::COLS + c) * 3;
                px[o..o + 3].copy_from_slice(&[60, 40, 70]);
            }
        }
    }
    for (k, p) in points.iter().enumerate() {
        let Some((r, c)) = bev::cell_of(p.x as f64, p.y as f64) else {
            continue;
        };
        let col = match labels.and_then(|l| l.get(k)) {
            Some(&l) => label_colour(l),
            None => ramp((p.z as f64 + 2.5) / 3.5),
        };
        // 2 × 2 pixels so single returns stay visible.
        for (dr, dc) in [(0, 0), (0, 1), (1, 0), (1, 1)] {
            let (rr, cc) = (r + dr, c + dc);
            if rr < bev::ROWS && cc < bev::COLS {
                let o = (rr * bev::COLS + cc) * 3;
                px[o..o + 3].copy_from_slice(&col);
            }
        }
    }
    write_rgb_png(path, bev::COLS as u32, bev::ROWS as u32, &px)
}

/// A prediction against the ground truth on the BEV grid: true positives green, false
/// positives red, false negatives blue, invalid cells black, rest grey.
pub fn bev_compare_png(path: &Path, pred: &Array2<bool>, gt: &bev::BevMask) -> Result<()> {
    let mut px = Vec::with_capacity(bev::ROWS * bev::COLS * 3);
    for ((&p, &g), &v) in pred.iter().zip(gt.road.iter()).zip(gt.valid.iter()) {
        let c = match (v, p, g) {
            (false, _, _) => [0, 0, 0],
            (true, true, true) => [40, 200, 60],
            (true, true, false) => [220, 40, 40],
            (true, false, true) => [40, 80, 230],
            _ => [90, 90, 90],
        };
        px.extend_from_slice(&c);
    }
    write_rgb_png(path, pred.ncols() as u32, pred.nrows() as u32, &px)
}

/// Points projected into the camera image with `calib` (`size` = width, height in
/// pixels), coloured by range from 0 to 50 m, on black.
pub fn camera_points_png(
    path: &Path,
    points: &[Point],
    calib: &crate::lidar::kitti::Calib,
    size: (u32, u32),
) -> Result<()> {
    let (w, h) = (size.0 as usize, size.1 as usize);
    let mut px = vec![0u8; w * h * 3];
    // Far points first so near ones are drawn on top.
    let mut order: Vec<usize> = (0..points.len()).collect();
    order.sort_by(|&a, &b| points[b].range().total_cmp(&points[a].range()));
    for k in order {
        let p = &points[k];
        let Some((u, v)) = calib.velo_to_image([p.x as f64, p.y as f64, p.z as f64]) else {
            continue;
        };
        let (u, v) = (u.round(), v.round());
        if u < 0.0 || v < 0.0 || u >= w as f64 || v >= h as f64 {
            continue;
        }
        let c = ramp(p.range() as f64 / 50.0);
        for (du, dv) in [(0usize, 0usize), (1, 0), (0, 1), (1, 1)] {
            let (uu, vv) = (u as usize + du, v as usize + dv);
            if uu < w && vv < h {
                let o = (vv * w + uu) * 3;
                px[o..o + 3].copy_from_slice(&c);
            }
        }
    }
    write_rgb_png(path, w as u32, h as u32, &px)
}

/// A boolean mask (e.g. road in the camera image) in white on black.
pub fn mask_png(path: &Path, mask: &Array2<bool>) -> Result<()> {
    let mut px = Vec::with_capacity(mask.len() * 3);
    for &m in mask.iter() {
        let v = if m { 255 } else { 0 };
        px.extend_from_slice(&[v, v, v]);
    }
    write_rgb_png(path, mask.ncols() as u32, mask.nrows() as u32, &px)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn png_written_and_readable() {
        let d = tempfile::tempdir().unwrap();
        let p = d.path().join("a.png");
        write_rgb_png(&p, 2, 1, &[255, 0, 0, 0, 255, 0]).unwrap();
        let img = image::open(&p).unwrap().to_rgb8();
        assert_eq!(img.get_pixel(1, 0).0, [0, 255, 0]);
        assert!(write_rgb_png(&p, 3, 1, &[0; 6]).is_err());
        assert_eq!(ramp(0.0), [48, 18, 59]);
        assert_eq!(ramp(1.0), [122, 4, 3]);
    }
}
