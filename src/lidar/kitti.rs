//! KITTI Velodyne I/O: `.bin` scans (float32 little-endian x, y, z, reflectance per
//! point, stored laser ring by laser ring) and the object benchmark's calibration files
//! (`P2`, `R0_rect`, `Tr_velo_to_cam`) used to project LiDAR points into the camera image.

use crate::error::{Error, Location, Result};
use crate::util::fsio::write_atomic_with;
use std::path::Path;

/// Bytes of one point record: four float32.
pub const RECORD_BYTES: usize = 16;

/// The largest scan accepted: 4 Mi points (64 MiB), about 30 HDL-64E revolutions. A bigger
/// file is not one scan (a KITTI scan holds about 120 k points, 1.9 MB).
pub const MAX_SCAN_BYTES: u64 = 64 << 20;

/// One LiDAR return in the sensor frame (x forward, y left, z up; metres) with its
/// reflectance in [0, 1].
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Point {
    pub x: f32,
    pub y: f32,
    pub z: f32,
    pub intensity: f32,
    /// Position of the point in its file (KITTI's ring-by-ring order): projection cells
    /// refer back to points by this index.
    pub index: u32,
}

impl Point {
    /// A point with `index` 0 (set by `read_bin`, `raycast::scan` and `reindex`).
    pub fn new(x: f32, y: f32, z: f32, intensity: f32) -> Self {
        Point {
            x,
            y,
            z,
            intensity,
            index: 0,
        }
    }

    /// Range from the sensor (m).
    pub fn range(&self) -> f32 {
        (self.x * self.x + self.y * self.y + self.z * self.z).sqrt()
    }
}

/// Sets every point's `index` to its position in the slice.
pub fn reindex(points: &mut [Point]) {
    for (i, p) in points.iter_mut().enumerate() {
        p.index = i as u32;
    }
}

/// The `.bin` scans of a folder, sorted by name; a file instead of a folder, or a folder
/// without scans, is an error naming it.
pub fn bin_files(dir: &Path) -> Result<Vec<std::path::PathBuf>> {
    if dir.is_file() {
        return Err(Error::input(
            dir.display().to_string(),
            "a file, not a folder of KITTI .bin scans (or synthetic:N[:SEED])",
        ));
    }
    let mut bins: Vec<std::path::PathBuf> = std::fs::read_dir(dir)
        .map_err(|e| Error::io(dir, e))?
        .filter_map(|e| e.ok().map(|e| e.path()))
        .filter(|p| p.extension().is_some_and(|x| x == "bin") && p.is_file())
        .collect();
    bins.sort();
    if bins.is_empty() {
        return Err(Error::input(
            dir.display().to_string(),
            "no .bin scans in this folder",
        ));
    }
    Ok(bins)
}

/// Reads a KITTI `.bin` scan. Errors (one line, with the byte offset): empty file, a size
/// that is not a multiple of 16 bytes, a non-finite value, a file over `MAX_SCAN_BYTES`.
pub fn read_bin(path: &Path) -> Result<Vec<Point>> {
    let name = path.display().to_string();
    let meta = std::fs::metadata(path).map_err(|e| Error::io(path, e))?;
    if meta.is_dir() {
        return Err(Error::input(name, "is a directory, not a KITTI .bin scan"));
    }
    if meta.len() > MAX_SCAN_BYTES {
        return Err(Error::input(
            name,
            format!(
                "file is {} bytes, over the {} byte limit for one scan ({} points); not a single KITTI scan",
                meta.len(),
                MAX_SCAN_BYTES,
                MAX_SCAN_BYTES / RECORD_BYTES as u64
            ),
        )
        .at(Location::Byte(MAX_SCAN_BYTES)));
    }
    let bytes = std::fs::read(path).map_err(|e| Error::io(path, e))?;
    parse_bin(&bytes, &name)
}

/// Parses the bytes of a `.bin` scan; `name` is used in error messages.
pub fn parse_bin(bytes: &[u8], name: &str) -> Result<Vec<Point>> {
    if bytes.is_empty() {
        return Err(Error::input(name, "empty file: a KITTI scan needs at least one 16-byte point (x, y, z, reflectance as float32)").at(Location::Byte(0)));
    }
    if bytes.len() as u64 > MAX_SCAN_BYTES {
        return Err(Error::input(
            name,
            format!(
                "{} bytes is over the {} byte limit for one scan",
                bytes.len(),
                MAX_SCAN_BYTES
            ),
        )
        .at(Location::Byte(MAX_SCAN_BYTES)));
    }
    let rem = bytes.len() % RECORD_BYTES;
    if rem != 0 {
        let start = bytes.len() - rem;
        return Err(Error::input(
            name,
            format!(
                "truncated: {} bytes is not a multiple of 16 (float32 x, y, z, reflectance); the last point has only {rem} of its 16 bytes",
                bytes.len()
            ),
        )
        .at(Location::Byte(start as u64)));
    }
    const FIELDS: [&str; 4] = ["x", "y", "z", "reflectance"];
    let mut pts = Vec::with_capacity(bytes.len() / RECORD_BYTES);
    for (i, rec) in bytes.chunks_exact(RECORD_BYTES).enumerate() {
        let mut v = [0f32; 4];
        for (k, val) in v.iter_mut().enumerate() {
            let b = [rec[4 * k], rec[4 * k + 1], rec[4 * k + 2], rec[4 * k + 3]];
            *val = f32::from_le_bytes(b);
        }
        if !(v[0].is_finite() && v[1].is_finite() && v[2].is_finite() && v[3].is_finite()) {
            let k = v.iter().position(|x| !x.is_finite()).unwrap_or(0);
            return Err(Error::input(
                name,
                format!(
                    "point {i}: {} is {} (values must be finite)",
                    FIELDS[k], v[k]
                ),
            )
            .at(Location::Byte((i * RECORD_BYTES + 4 * k) as u64))
            .field(FIELDS[k]));
        }
        pts.push(Point {
            x: v[0],
            y: v[1],
            z: v[2],
            intensity: v[3],
            index: i as u32,
        });
    }
    Ok(pts)
}

/// The bytes of a `.bin` scan for `points` (in their slice order).
pub fn encode_bin(points: &[Point]) -> Vec<u8> {
    let mut out = Vec::with_capacity(points.len() * RECORD_BYTES);
    for p in points {
        for v in [p.x, p.y, p.z, p.intensity] {
            out.extend_from_slice(&v.to_le_bytes());
        }
    }
    out
}

/// Writes a KITTI `.bin` scan atomically.
pub fn write_bin(path: &Path, points: &[Point]) -> Result<()> {
    let bytes = encode_bin(points);
    write_atomic_with(path, |w| w.write_all(&bytes))
}

/// A KITTI object-benchmark calibration: velodyne → rectified camera 2 image.
#[derive(Debug, Clone, PartialEq)]
pub struct Calib {
    /// Projection matrix of the left colour camera (3 × 4, row-major).
    pub p2: [[f64; 4]; 3],
    /// Rectifying rotation (3 × 3).
    pub r0_rect: [[f64; 3]; 3],
    /// Velodyne → camera 0 rigid transform (3 × 4).
    pub tr_velo_to_cam: [[f64; 4]; 3],
}

impl Calib {
    /// Reads a calibration file (`KEY: v v v ...` lines, as in KITTI's `calib/*.txt`).
    pub fn load(path: &Path) -> Result<Self> {
        let text = std::fs::read_to_string(path).map_err(|e| Error::io(path, e))?;
        Self::parse(&text, &path.display().to_string())
    }

    /// Parses calibration text; `name` is used in error messages.
    pub fn parse(text: &str, name: &str) -> Result<Self> {
        let mut p2 = None;
        let mut r0 = None;
        let mut tr = None;
        for (ln, line) in text.lines().enumerate() {
            let line = line.trim();
            if line.is_empty() {
                continue;
            }
            let Some((key, rest)) = line.split_once(':') else {
                return Err(
                    Error::input(name, "expected `KEY: numbers`").at(Location::Line(ln + 1))
                );
            };
            let key = key.trim();
            let want = match key {
                "P2" | "Tr_velo_to_cam" | "Tr_velo_cam" => 12,
                "R0_rect" | "R_rect" => 9,
                _ => continue,
            };
            let mut vals = Vec::with_capacity(want);
            for tok in rest.split_whitespace() {
                let v: f64 = tok.parse().map_err(|_| {
                    Error::input(name, format!("`{tok}` is not a number"))
                        .at(Location::Line(ln + 1))
                        .field(key)
                })?;
                if !v.is_finite() {
                    return Err(Error::input(name, format!("`{tok}` is not finite"))
                        .at(Location::Line(ln + 1))
                        .field(key));
                }
                vals.push(v);
            }
            if vals.len() != want {
                return Err(Error::input(
                    name,
                    format!("needs {want} numbers, found {}", vals.len()),
                )
                .at(Location::Line(ln + 1))
                .field(key));
            }
            match want {
                9 => r0 = Some(vals),
                _ if key == "P2" => p2 = Some(vals),
                _ => tr = Some(vals),
            }
        }
        let missing = |k: &str| Error::input(name, format!("missing `{k}:` line")).field(k);
        let p2 = p2.ok_or_else(|| missing("P2"))?;
        let r0 = r0.ok_or_else(|| missing("R0_rect"))?;
        let tr = tr.ok_or_else(|| missing("Tr_velo_to_cam"))?;
        let m34 = |v: &[f64]| {
            let mut m = [[0.0; 4]; 3];
            for r in 0..3 {
                for c in 0..4 {
                    m[r][c] = v[r * 4 + c];
                }
            }
            m
        };
        let mut r = [[0.0; 3]; 3];
        for i in 0..3 {
            for j in 0..3 {
                r[i][j] = r0[i * 3 + j];
            }
        }
        Ok(Calib {
            p2: m34(&p2),
            r0_rect: r,
            tr_velo_to_cam: m34(&tr),
        })
    }

    /// A velodyne point in rectified camera coordinates (x right, y down, z forward; m).
    pub fn velo_to_rect(&self, p: [f64; 3]) -> [f64; 3] {
        let t = &self.tr_velo_to_cam;
        let mut c = [0.0; 3];
        for (i, ci) in c.iter_mut().enumerate() {
            *ci = t[i][0] * p[0] + t[i][1] * p[1] + t[i][2] * p[2] + t[i][3];
        }
        let r = &self.r0_rect;
        let mut out = [0.0; 3];
        for (i, oi) in out.iter_mut().enumerate() {
            *oi = r[i][0] * c[0] + r[i][1] * c[1] + r[i][2] * c[2];
        }
        out
    }

    /// Image pixel (u, v) of a velodyne point, `None` when it lies behind the camera
    /// (depth under 0.1 m): P2 · R0_rect · Tr_velo_to_cam · [x y z 1]ᵀ.
    pub fn velo_to_image(&self, p: [f64; 3]) -> Option<(f64, f64)> {
        let c = self.velo_to_rect(p);
        if c[2] < 0.1 {
            return None;
        }
        let m = &self.p2;
        let u = m[0][0] * c[0] + m[0][1] * c[1] + m[0][2] * c[2] + m[0][3];
        let v = m[1][0] * c[0] + m[1][1] * c[1] + m[1][2] * c[2] + m[1][3];
        let w = m[2][0] * c[0] + m[2][1] * c[1] + m[2][2] * c[2] + m[2][3];
        if w <= 1e-9 {
            return None;
        }
        Some((u / w, v / w))
    }
}

/// KITTI's colour camera image size (pixels), used when no image accompanies a calibration.
pub const KITTI_IMAGE_SIZE: (u32, u32) = (1242, 375);

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn round_trip_and_errors() {
        let pts: Vec<Point> = (0..5)
            .map(|i| Point::new(i as f32, -1.5, 0.25, 0.5))
            .collect();
        let b = encode_bin(&pts);
        let back = parse_bin(&b, "s.bin").unwrap();
        assert_eq!(back.len(), 5);
        assert_eq!(back[3].x, 3.0);
        assert_eq!(back[3].index, 3);
        let e = parse_bin(&b[..b.len() - 3], "s.bin")
            .unwrap_err()
            .to_string();
        assert!(
            e.contains("byte offset 64") && e.contains("truncated"),
            "{e}"
        );
        let e = parse_bin(&[], "s.bin").unwrap_err().to_string();
        assert!(e.contains("empty"), "{e}");
        let mut bad = b.clone();
        bad[2 * 16 + 8..2 * 16 + 12].copy_from_slice(&f32::NAN.to_le_bytes());
        let e = parse_bin(&bad, "s.bin").unwrap_err().to_string();
        assert_eq!(
            e,
            "s.bin: byte offset 40: `z`: point 2: z is NaN (values must be finite)"
        );
    }

    #[test]
    fn calibration_projects_forward_point_into_image() {
        let text = "P2: 700 0 600 0 0 700 180 0 0 0 1 0\nR0_rect: 1 0 0 0 1 0 0 0 1\n\
                    Tr_velo_to_cam: 0 -1 0 0 0 0 -1 0 1 0 0 0\n";
        let c = Calib::parse(text, "c.txt").unwrap();
        // A point 10 m ahead on the axis lands at the principal point.
        let (u, v) = c.velo_to_image([10.0, 0.0, 0.0]).unwrap();
        assert!((u - 600.0).abs() < 1e-9 && (v - 180.0).abs() < 1e-9);
        // 1 m to the left, 1 m up: u = 600 - 70, v = 180 - 70.
        let (u, v) = c.velo_to_image([10.0, 1.0, 1.0]).unwrap();
        assert!((u - 530.0).abs() < 1e-9 && (v - 110.0).abs() < 1e-9);
        assert!(c.velo_to_image([-5.0, 0.0, 0.0]).is_none());
        let e = Calib::parse("P2: 1 2 3\n", "c.txt")
            .unwrap_err()
            .to_string();
        assert_eq!(e, "c.txt: line 1: `P2`: needs 12 numbers, found 3");
    }
}
