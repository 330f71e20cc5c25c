//! The paper's spherical projection: 64 rows (one per laser ring) × 256 columns of 0.4°
//! azimuth centred on the forward axis; in each cell the point with the LOWEST altitude
//! (z) and the one with the HIGHEST give 7 channels each (x, y, z, θ polar, φ azimuth,
//! r range, intensity) and the cell's own (i, j) gives 2: 16 channels, channel-major.

use crate::lidar::hdl64;
use crate::lidar::kitti::Point;
use ndarray::{Array2, Array3};
use serde::{Deserialize, Serialize};

/// Channels of the network input.
pub const CHANNELS: usize = 16;

/// Channel names in order: 7 of the lowest point, 7 of the highest, then i and j.
pub const CHANNEL_NAMES: [&str; CHANNELS] = [
    "low_x",
    "low_y",
    "low_z",
    "low_theta",
    "low_phi",
    "low_r",
    "low_intensity",
    "high_x",
    "high_y",
    "high_z",
    "high_theta",
    "high_phi",
    "high_r",
    "high_intensity",
    "i",
    "j",
];

/// Index of the `i` (row) channel; `j` follows it.
pub const CH_I: usize = 14;

/// Marks an empty cell in `Projection::low` / `high`.
pub const NO_POINT: u32 = u32::MAX;

/// How a point's row (laser ring) is found.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum RingMode {
    /// From the file order: KITTI stores the rings one after another, each starting at the
    /// `seam_deg` azimuth and turning counter-clockwise; a new ring starts where the azimuth
    /// crosses the seam forward again (after at least 10° of progress, to ignore jitter) or
    /// jumps back by 5°…150°. A ring with no return at all cannot be seen in the file.
    ScanOrder,
    /// From the elevation angle: the nearest of `elevations_deg` (HDL-64E S2 by default).
    Elevation,
}

/// Geometry of the projection. `Default` is the paper's: 64 × 256 cells of 0.4° centred
/// on the forward axis, rings from the scan order.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct ProjectionConfig {
    pub rows: usize,
    pub cols: usize,
    /// Azimuth width of one column (degrees).
    pub resolution_deg: f64,
    /// Azimuth of the window's centre (degrees, 0 = forward, positive = left). Shifting it
    /// is the paper's training augmentation.
    pub centre_deg: f64,
    pub ring_mode: RingMode,
    /// Laser elevations, top ring first (degrees), for `RingMode::Elevation`.
    pub elevations_deg: Vec<f64>,
    /// Azimuth where each ring of the file starts (degrees; KITTI: 0, the scan is
    /// triggered facing forward), for `RingMode::ScanOrder`.
    pub seam_deg: f64,
}

impl Default for ProjectionConfig {
    fn default() -> Self {
        ProjectionConfig {
            rows: 64,
            cols: 256,
            resolution_deg: 0.4,
            centre_deg: 0.0,
            ring_mode: RingMode::ScanOrder,
            elevations_deg: hdl64::hdl64e_s2_elevations_deg(),
            seam_deg: 0.0,
        }
    }
}

impl ProjectionConfig {
    /// The paper's window with rings from the elevation angle instead of the file order.
    pub fn by_elevation() -> Self {
        ProjectionConfig {
            ring_mode: RingMode::Elevation,
            ..Self::default()
        }
    }

    /// Checks the numbers make a window (rows and columns > 0, resolution > 0, FOV ≤ 360°).
    pub fn validate(&self) -> crate::Result<()> {
        let bad = |m: String| Err(crate::Error::Invalid(m));
        if self.rows == 0 || self.cols == 0 || self.rows > 4096 || self.cols > 65536 {
            return bad(format!(
                "projection window {} rows × {} columns: both must be 1…4096 / 1…65536",
                self.rows, self.cols
            ));
        }
        if !(self.resolution_deg > 0.0 && self.resolution_deg * self.cols as f64 <= 360.0 + 1e-9) {
            return bad(format!(
                "column resolution {}° × {} columns must be > 0 and cover at most 360°",
                self.resolution_deg, self.cols
            ));
        }
        if !self.centre_deg.is_finite() || !self.seam_deg.is_finite() {
            return bad("projection centre and seam must be finite (degrees)".into());
        }
        if self.ring_mode == RingMode::Elevation && self.elevations_deg.len() < 2 {
            return bad("elevation ring mode needs at least 2 laser elevations".into());
        }
        Ok(())
    }

    /// Horizontal field of view of the window (degrees).
    pub fn fov_deg(&self) -> f64 {
        self.resolution_deg * self.cols as f64
    }

    /// Column of an azimuth (degrees, as `azimuth_deg` gives it), `None` outside the
    /// window. Column 0 is the left edge.
    pub fn column_of(&self, azimuth_deg: f64) -> Option<usize> {
        let (c, half, inv) = self.column_terms();
        column_from(azimuth_deg, c, half, inv, self.cols)
    }

    /// (centre wrapped to [-180, 180), half FOV, 1 / resolution): what `column_from` needs.
    fn column_terms(&self) -> (f64, f64, f64) {
        (
            wrap180(self.centre_deg),
            0.5 * self.fov_deg(),
            1.0 / self.resolution_deg,
        )
    }

    /// Azimuth of the centre of column `j` (degrees).
    pub fn column_azimuth_deg(&self, j: usize) -> f64 {
        self.centre_deg + 0.5 * self.fov_deg() - (j as f64 + 0.5) * self.resolution_deg
    }
}

/// Wraps an angle to [-180, 180) degrees.
pub fn wrap180(a: f64) -> f64 {
    (a + 180.0).rem_euclid(360.0) - 180.0
}

/// `wrap180` for a in [-540, 540) without a division (the projection's hot loop).
#[inline]
fn wrap180_near(a: f64) -> f64 {
    if a >= 180.0 {
        a - 360.0
    } else if a < -180.0 {
        a + 360.0
    } else {
        a
    }
}

/// Column of azimuth `az` (degrees in [-180, 180]) for a window centred at `centre` (in
/// [-180, 180)) of half width `half`, 1/resolution `inv_res`, `cols` columns.
#[inline]
fn column_from(az: f64, centre: f64, half: f64, inv_res: f64, cols: usize) -> Option<usize> {
    let d = wrap180_near(centre - az) + half;
    if d < 0.0 {
        return None;
    }
    let j = (d * inv_res).floor();
    (j < cols as f64).then_some(j as usize)
}

/// Azimuth of a point, atan2(y, x) in degrees (computed in f32, the points' precision).
#[inline]
pub fn azimuth_deg(p: &Point) -> f64 {
    (p.y.atan2(p.x) as f64).to_degrees()
}

/// Rings of a scan: each point's ring (top ring 0), or -1 when it has none.
#[derive(Debug, Clone)]
pub struct Rings {
    pub ring: Vec<i32>,
    /// Distinct rings seen (ScanOrder: rings in the file; Elevation: laser rows with a point).
    pub found: usize,
}

/// Assigns every point to a ring by the config's mode.
pub fn assign_rings(points: &[Point], cfg: &ProjectionConfig) -> Rings {
    match cfg.ring_mode {
        RingMode::ScanOrder => rings_by_scan_order(points, cfg.seam_deg),
        RingMode::Elevation => rings_by_elevation(points, &cfg.elevations_deg),
    }
}

/// Rings from the file order (see `RingMode::ScanOrder`).
pub fn rings_by_scan_order(points: &[Point], seam_deg: f64) -> Rings {
    let mut ring = Vec::with_capacity(points.len());
    if points.is_empty() {
        return Rings { ring, found: 0 };
    }
    let seam = wrap180(seam_deg);
    let rel = |p: &Point| wrap180_near(azimuth_deg(p) - seam);
    let mut r = 0i32;
    let mut rotated = 0.0f64;
    let mut prev = rel(&points[0]);
    ring.push(0);
    for p in &points[1..] {
        let a = rel(p);
        let delta = wrap180_near(a - prev);
        // Crossing the seam forward ends a ring; right after a ring starts, jitter around
        // the seam (KITTI has a few backward steps) must not count, hence 10° of progress.
        let crossed = prev < 0.0 && a >= 0.0 && delta > 0.0 && rotated > 10.0;
        let jumped_back = delta < -5.0 && delta > -150.0;
        if crossed || jumped_back {
            r += 1;
            rotated = 0.0;
        } else {
            rotated += delta;
        }
        ring.push(r);
        prev = a;
    }
    Rings {
        ring,
        found: r as usize + 1,
    }
}

/// Rings from the elevation angle: the nearest laser of `elev_deg` (top first); points
/// more than half a spacing beyond the first or last laser get none.
pub fn rings_by_elevation(points: &[Point], elev_deg: &[f64]) -> Rings {
    let n = elev_deg.len();
    let mut seen = vec![false; n];
    let mut ring = Vec::with_capacity(points.len());
    // Sorted descending copy with the original row of each.
    let mut order: Vec<usize> = (0..n).collect();
    order.sort_by(|&a, &b| elev_deg[b].total_cmp(&elev_deg[a]));
    let e: Vec<f64> = order.iter().map(|&k| elev_deg[k]).collect();
    let top = if n > 1 {
        e[0] + 0.5 * (e[0] - e[1])
    } else {
        e[0] + 0.5
    };
    let bot = if n > 1 {
        e[n - 1] - 0.5 * (e[n - 2] - e[n - 1])
    } else {
        e[0] - 0.5
    };
    for p in points {
        // f32 like the points themselves (and twice as fast as f64 here).
        let el = (p.z.atan2((p.x * p.x + p.y * p.y).sqrt()) as f64).to_degrees();
        if n == 0 || el > top || el < bot {
            ring.push(-1);
            continue;
        }
        // First index with e[k] <= el (descending), then the nearer of k-1 and k.
        let k = e.partition_point(|&v| v > el);
        let row = if k == 0 {
            0
        } else if k >= n {
            n - 1
        } else if (e[k - 1] - el) < (el - e[k]) {
            k - 1
        } else {
            k
        };
        let r = order[row];
        seen[r] = true;
        ring.push(r as i32);
    }
    Rings {
        ring,
        found: seen.iter().filter(|&&s| s).count(),
    }
}

/// The network input of one scan plus what is needed to go back from cells to points.
#[derive(Debug, Clone)]
pub struct Projection {
    /// [16, rows, cols], channel-major (see `CHANNEL_NAMES`). Empty cells hold 0 in the 14
    /// point channels; `i` and `j` are set in every cell.
    pub channels: Array3<f32>,
    /// True where a cell holds at least one point.
    pub mask: Array2<bool>,
    /// `Point::index` of the lowest-altitude point of each cell (`NO_POINT` when empty).
    pub low: Array2<u32>,
    /// `Point::index` of the highest-altitude point of each cell (`NO_POINT` when empty).
    pub high: Array2<u32>,
    /// Points that fell in each cell.
    pub count: Array2<u32>,
    /// Rings found in the whole scan (by the config's ring mode).
    pub rings_found: usize,
    /// Points given, and points that landed in the window.
    pub points_total: usize,
    pub points_in_window: usize,
    pub config: ProjectionConfig,
}

impl Projection {
    /// Fraction of the window's cells holding a point (the paper: up to 91 %).
    pub fn coverage(&self) -> f64 {
        let n = self.mask.len();
        if n == 0 {
            return 0.0;
        }
        self.mask.iter().filter(|&&m| m).count() as f64 / n as f64
    }

    /// (x, y, z) of the lowest point of cell (i, j), `None` for an empty cell.
    pub fn low_point(&self, i: usize, j: usize) -> Option<[f32; 3]> {
        (*self.mask.get((i, j))?).then(|| {
            [
                self.channels[[0, i, j]],
                self.channels[[1, i, j]],
                self.channels[[2, i, j]],
            ]
        })
    }

    pub fn rows(&self) -> usize {
        self.mask.nrows()
    }

    pub fn cols(&self) -> usize {
        self.mask.ncols()
    }
}

/// Projects a scan. Rings come from `cfg.ring_mode`; points on rings ≥ `cfg.rows`, with no
/// ring, or outside the azimuth window are left out. Ties in altitude keep the earlier point.
/// `cfg` must pass `validate` (an invalid one gives an all-empty projection).
pub fn project(points: &[Point], cfg: &ProjectionConfig) -> Projection {
    let rings = assign_rings(points, cfg);
    project_with_rings(points, &rings, cfg)
}

/// `project` with rings already assigned (e.g. to project one scan at several centres).
pub fn project_with_rings(points: &[Point], rings: &Rings, cfg: &ProjectionConfig) -> Projection {
    let ok = cfg.validate().is_ok();
    let (rows, cols) = if ok { (cfg.rows, cfg.cols) } else { (0, 0) };
    let mut low = Array2::from_elem((rows, cols), NO_POINT);
    let mut high = Array2::from_elem((rows, cols), NO_POINT);
    let mut low_slot = vec![u32::MAX; rows * cols];
    let mut high_slot = vec![u32::MAX; rows * cols];
    let mut count = Array2::<u32>::zeros((rows, cols));
    let mut in_window = 0usize;
    if ok {
        let (centre, half, inv_res) = cfg.column_terms();
        let counts = count.as_slice_mut().expect("standard layout");
        for (k, p) in points.iter().enumerate() {
            let r = rings.ring.get(k).copied().unwrap_or(-1);
            if r < 0 || r as usize >= rows {
                continue;
            }
            let Some(j) = column_from(azimuth_deg(p), centre, half, inv_res, cols) else {
                continue;
            };
            let cell = r as usize * cols + j;
            in_window += 1;
            counts[cell] += 1;
            let lo = low_slot[cell];
            if lo == u32::MAX || p.z < points[lo as usize].z {
                low_slot[cell] = k as u32;
            }
            let hi = high_slot[cell];
            if hi == u32::MAX || p.z > points[hi as usize].z {
                high_slot[cell] = k as u32;
            }
        }
    }
    let mut ch = Array3::<f32>::zeros((CHANNELS, rows, cols));
    let mut mask = Array2::from_elem((rows, cols), false);
    for i in 0..rows {
        for j in 0..cols {
            let cell = i * cols + j;
            ch[[CH_I, i, j]] = i as f32;
            ch[[CH_I + 1, i, j]] = j as f32;
            let (lo, hi) = (low_slot[cell], high_slot[cell]);
            if lo == u32::MAX {
                continue;
            }
            mask[[i, j]] = true;
            for (base, slot) in [(0usize, lo), (7usize, hi)] {
                let p = &points[slot as usize];
                let f = point_features(p);
                for (c, v) in f.iter().enumerate() {
                    ch[[base + c, i, j]] = *v;
                }
            }
            low[[i, j]] = points[lo as usize].index;
            high[[i, j]] = points[hi as usize].index;
        }
    }
    Projection {
        channels: ch,
        mask,
        low,
        high,
        count,
        rings_found: rings.found,
        points_total: points.len(),
        points_in_window: in_window,
        config: cfg.clone(),
    }
}

/// The 7 channels of one point: x, y, z, θ = polar angle from +z (rad), φ = azimuth
/// atan2(y, x) (rad), r = range (m), intensity.
pub fn point_features(p: &Point) -> [f32; 7] {
    let h = (p.x * p.x + p.y * p.y).sqrt();
    let r = (h * h + p.z * p.z).sqrt();
    [p.x, p.y, p.z, h.atan2(p.z), p.y.atan2(p.x), r, p.intensity]
}

#[cfg(test)]
mod tests {
    use super::*;

    fn pt(x: f32, y: f32, z: f32) -> Point {
        Point::new(x, y, z, 0.5)
    }

    #[test]
    fn columns_run_left_to_right_around_the_centre() {
        let c = ProjectionConfig::default();
        assert_eq!(c.column_of(51.19), Some(0));
        assert_eq!(c.column_of(0.1), Some(127));
        assert_eq!(c.column_of(-0.1), Some(128));
        assert_eq!(c.column_of(-51.19), Some(255));
        assert_eq!(c.column_of(52.0), None);
        assert_eq!(c.column_of(180.0), None);
        assert!((c.column_azimuth_deg(0) - 51.0).abs() < 1e-9);
        let shifted = ProjectionConfig {
            centre_deg: 170.0,
            ..c
        };
        // The window wraps through ±180°.
        assert!(shifted.column_of(-170.0).is_some());
    }

    #[test]
    fn scan_order_counts_wraps_like_kitti() {
        // Three rings, each starting just left of forward and turning counter-clockwise.
        let mut pts = Vec::new();
        for r in 0..3 {
            for s in 0..360 {
                let a = (s as f32 + 0.5).to_radians();
                let z = -(r as f32);
                pts.push(pt(10.0 * a.cos(), 10.0 * a.sin(), z));
            }
        }
        let rings = rings_by_scan_order(&pts, 0.0);
        assert_eq!(rings.found, 3);
        assert_eq!(rings.ring[359], 0);
        assert_eq!(rings.ring[360], 1);
        assert_eq!(rings.ring[3 * 360 - 1], 2);
    }

    #[test]
    fn elevation_mode_picks_nearest_laser() {
        let e = vec![2.0, 1.0, 0.0, -1.0];
        let mk = |deg: f64| {
            let t = deg.to_radians().tan() as f32;
            pt(10.0, 0.0, 10.0 * t)
        };
        let pts = vec![mk(2.2), mk(1.4), mk(0.6), mk(-1.4), mk(-1.6), mk(2.6)];
        let r = rings_by_elevation(&pts, &e);
        assert_eq!(r.ring, vec![0, 1, 1, 3, -1, -1]);
        assert_eq!(r.found, 3);
    }

    #[test]
    fn cell_keeps_lowest_and_highest_and_channels() {
        let cfg = ProjectionConfig {
            ring_mode: RingMode::Elevation,
            elevations_deg: vec![10.0, -10.0],
            ..ProjectionConfig::default()
        };
        // Three points in the same cell (row 1, forward column 127), different heights.
        let mut pts = vec![
            pt(10.0, 0.01, -1.5),
            pt(10.0, 0.02, -2.5),
            pt(10.0, 0.03, -2.0),
        ];
        pts[0].intensity = 0.1;
        pts[1].intensity = 0.2;
        crate::lidar::kitti::reindex(&mut pts);
        let p = project(&pts, &cfg);
        assert!(p.mask[[1, 127]]);
        assert_eq!(p.count[[1, 127]], 3);
        assert_eq!(p.low[[1, 127]], 1);
        assert_eq!(p.high[[1, 127]], 0);
        assert_eq!(p.channels[[2, 1, 127]], -2.5);
        assert_eq!(p.channels[[6, 1, 127]], 0.2);
        assert_eq!(p.channels[[9, 1, 127]], -1.5);
        let r = (100.0f32 + 0.0001 + 2.25).sqrt();
        assert!((p.channels[[12, 1, 127]] - r).abs() < 1e-5);
        assert_eq!(p.channels[[14, 1, 127]], 1.0);
        assert_eq!(p.channels[[15, 1, 127]], 127.0);
        // i, j are set in empty cells too; point channels are zero there.
        assert_eq!(p.channels[[15, 0, 3]], 3.0);
        assert_eq!(p.channels[[0, 0, 3]], 0.0);
        assert!((p.coverage() - 1.0 / (64.0 * 256.0)).abs() < 1e-12);
    }
}
