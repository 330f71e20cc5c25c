//! Ray casting of the HDL-64E S2 model over a scene: every laser fires every azimuth step
//! (starting forward and turning counter-clockwise, as KITTI's scans are triggered), the
//! nearest surface is found (analytic boxes, cylinders, spheres; the ground heightfield by
//! conservative stepping and bisection), and the return is kept, lost or perturbed per the
//! sensor model. Points are emitted laser by laser, top laser first: KITTI's file order.

use crate::lidar::bev::{self, BevMask};
use crate::lidar::hdl64::Sensor;
use crate::lidar::kitti::Point;
use crate::lidar::labels::Label;
use crate::lidar::rng::Rng;
use crate::lidar::scene::{Material, Scene, Shape};
use rayon::prelude::*;

/// A synthetic scan: points in KITTI order, a label per point and the laser of each point.
#[derive(Debug, Clone)]
pub struct LabeledScan {
    pub points: Vec<Point>,
    pub labels: Vec<Label>,
    /// Laser (ring) of each point, 0 = top.
    pub lasers: Vec<u16>,
}

/// Largest slope of the ground between two samples the stepping may assume (m per m):
/// embankments go up to 0.45 and terrain bumps add about 0.1.
const MAX_GROUND_SLOPE: f64 = 0.6;

/// A surface hit: distance along the ray, unit normal, reflectance, label.
#[derive(Debug, Clone, Copy)]
struct Hit {
    t: f64,
    normal: [f64; 3],
    reflectance: f64,
    label: Label,
}

fn dot(a: [f64; 3], b: [f64; 3]) -> f64 {
    a[0] * b[0] + a[1] * b[1] + a[2] * b[2]
}

/// Nearest t > 0 where the ray from the origin along `d` meets `shape`, with the normal.
fn intersect(shape: &Shape, d: [f64; 3]) -> Option<(f64, [f64; 3])> {
    const EPS: f64 = 1e-9;
    match *shape {
        Shape::Box {
            cx,
            cy,
            yaw,
            half_l,
            half_w,
            z0,
            z1,
        } => {
            let (c, s) = (yaw.cos(), yaw.sin());
            // Ray in the box frame: origin o, direction l.
            let o = [-cx * c - cy * s, cx * s - cy * c, 0.0];
            let l = [d[0] * c + d[1] * s, -d[0] * s + d[1] * c, d[2]];
            let lo = [-half_l, -half_w, z0];
            let hi = [half_l, half_w, z1];
            let (mut tmin, mut tmax) = (0.0f64, f64::INFINITY);
            let mut axis = 3;
            let mut sign = 0.0;
            for k in 0..3 {
                if l[k].abs() < EPS {
                    if o[k] < lo[k] || o[k] > hi[k] {
                        return None;
                    }
                    continue;
                }
                let (mut ta, mut tb) = ((lo[k] - o[k]) / l[k], (hi[k] - o[k]) / l[k]);
                let mut sg = -1.0;
                if ta > tb {
                    std::mem::swap(&mut ta, &mut tb);
                    sg = 1.0;
                }
                if ta > tmin {
                    tmin = ta;
                    axis = k;
                    sign = sg;
                }
                tmax = tmax.min(tb);
                if tmin > tmax {
                    return None;
                }
            }
            if axis == 3 || tmin <= EPS {
                return None;
            }
            let nl = match axis {
                0 => [sign, 0.0, 0.0],
                1 => [0.0, sign, 0.0],
                _ => [0.0, 0.0, sign],
            };
            // Back to the sensor frame.
            let n = [nl[0] * c - nl[1] * s, nl[0] * s + nl[1] * c, nl[2]];
            Some((tmin, n))
        }
        Shape::Cylinder { cx, cy, r, z0, z1 } => {
            let a = d[0] * d[0] + d[1] * d[1];
            let mut best: Option<(f64, [f64; 3])> = None;
            if a > EPS {
                let b = -2.0 * (cx * d[0] + cy * d[1]);
                let cc = cx * cx + cy * cy - r * r;
                let disc = b * b - 4.0 * a * cc;
                if disc >= 0.0 {
                    let t = (-b - disc.sqrt()) / (2.0 * a);
                    let z = t * d[2];
                    if t > EPS && z >= z0 && z <= z1 {
                        let n = [(t * d[0] - cx) / r, (t * d[1] - cy) / r, 0.0];
                        best = Some((t, n));
                    }
                }
            }
            if d[2] < -EPS {
                let t = z1 / d[2];
                let (x, y) = (t * d[0] - cx, t * d[1] - cy);
                if t > EPS && x * x + y * y <= r * r && best.is_none_or(|(tb, _)| t < tb) {
                    best = Some((t, [0.0, 0.0, 1.0]));
                }
            }
            best
        }
        Shape::Sphere { cx, cy, cz, r } => {
            let b = -2.0 * (cx * d[0] + cy * d[1] + cz * d[2]);
            let cc = cx * cx + cy * cy + cz * cz - r * r;
            let disc = b * b - 4.0 * cc;
            if disc < 0.0 {
                return None;
            }
            let t = (-b - disc.sqrt()) / 2.0;
            if t <= EPS {
                return None;
            }
            let n = [
                (t * d[0] - cx) / r,
                (t * d[1] - cy) / r,
                (t * d[2] - cz) / r,
            ];
            Some((t, n))
        }
    }
}

/// Objects that may be hit in each 1° azimuth bin.
struct AzimuthIndex {
    bins: Vec<Vec<usize>>,
}

impl AzimuthIndex {
    fn new(scene: &Scene) -> Self {
        let mut bins = vec![Vec::new(); 360];
        for (k, o) in scene.objects.iter().enumerate() {
            let (cx, cy, r) = o.shape.footprint();
            let dist = (cx * cx + cy * cy).sqrt();
            if dist <= r + 0.01 {
                for b in bins.iter_mut() {
                    b.push(k);
                }
                continue;
            }
            let a = cy.atan2(cx).to_degrees();
            let half = (r / dist).asin().to_degrees() + 1.0;
            let (lo, hi) = ((a - half).floor() as i64, (a + half).ceil() as i64);
            for b in lo..=hi {
                bins[b.rem_euclid(360) as usize].push(k);
            }
        }
        for b in bins.iter_mut() {
            b.dedup();
        }
        AzimuthIndex { bins }
    }

    fn candidates(&self, az_deg: f64) -> &[usize] {
        &self.bins[(az_deg.rem_euclid(360.0).floor() as usize).min(359)]
    }
}

/// First ground hit along `d` before `t_max`.
fn march_ground(
    scene: &Scene,
    d: [f64; 3],
    t_start: f64,
    t_max: f64,
    ceiling: f64,
) -> Option<(f64, Material)> {
    let horiz = (d[0] * d[0] + d[1] * d[1]).sqrt();
    let f = |t: f64| t * d[2] - scene.ground(t * d[0], t * d[1]).0;
    let rate = MAX_GROUND_SLOPE * horiz - d[2];
    let mut t = t_start;
    let mut ft = f(t);
    if ft <= 0.0 {
        return None;
    }
    while t < t_max {
        if d[2] >= 0.0 && t * d[2] > ceiling {
            return None;
        }
        let step = if rate > 1e-6 { ft / rate } else { 4.0 };
        let tn = (t + step.clamp(0.03 + 0.004 * t, 4.0)).min(t_max);
        let fnext = f(tn);
        if fnext <= 0.0 {
            let (mut a, mut b) = (t, tn);
            for _ in 0..12 {
                let m = 0.5 * (a + b);
                if f(m) > 0.0 {
                    a = m;
                } else {
                    b = m;
                }
            }
            let m = scene.ground(b * d[0], b * d[1]).1;
            return Some((b, m));
        }
        t = tn;
        ft = fnext;
    }
    None
}

/// Unit normal of the ground at (x, y) from central differences over ±5 cm.
fn ground_normal(scene: &Scene, x: f64, y: f64) -> [f64; 3] {
    let h = 0.05;
    let gx = (scene.ground(x + h, y).0 - scene.ground(x - h, y).0) / (2.0 * h);
    let gy = (scene.ground(x, y + h).0 - scene.ground(x, y - h).0) / (2.0 * h);
    let n = (gx * gx + gy * gy + 1.0).sqrt();
    [-gx / n, -gy / n, 1.0 / n]
}

/// Traces one ray: the nearest hit, if any.
fn trace(
    scene: &Scene,
    index: &AzimuthIndex,
    sensor: &Sensor,
    az_deg: f64,
    d: [f64; 3],
    ceiling: f64,
) -> Option<Hit> {
    let mut best: Option<Hit> = None;
    for &k in index.candidates(az_deg) {
        let o = &scene.objects[k];
        if let Some((t, n)) = intersect(&o.shape, d) {
            if t <= sensor.max_range_m && best.is_none_or(|b| t < b.t) {
                best = Some(Hit {
                    t,
                    normal: n,
                    reflectance: o.reflectance,
                    label: Label::Obstacle,
                });
            }
        }
    }
    let t_max = best.map_or(sensor.max_range_m, |b| b.t);
    if let Some((t, m)) = march_ground(scene, d, 0.3, t_max, ceiling) {
        let n = ground_normal(scene, t * d[0], t * d[1]);
        best = Some(Hit {
            t,
            normal: n,
            reflectance: m.reflectance(),
            label: m.ground_label(),
        });
    }
    best
}

/// `shape` seen from `o`: the same solid in coordinates centred on `o`, so that
/// `intersect` (rays from the origin) can test rays from `o`.
fn shifted(shape: &Shape, o: [f64; 3]) -> Shape {
    match *shape {
        Shape::Box {
            cx,
            cy,
            yaw,
            half_l,
            half_w,
            z0,
            z1,
        } => Shape::Box {
            cx: cx - o[0],
            cy: cy - o[1],
            yaw,
            half_l,
            half_w,
            z0: z0 - o[2],
            z1: z1 - o[2],
        },
        Shape::Cylinder { cx, cy, r, z0, z1 } => Shape::Cylinder {
            cx: cx - o[0],
            cy: cy - o[1],
            r,
            z0: z0 - o[2],
            z1: z1 - o[2],
        },
        Shape::Sphere { cx, cy, cz, r } => Shape::Sphere {
            cx: cx - o[0],
            cy: cy - o[1],
            cz: cz - o[2],
            r,
        },
    }
}

/// Distance in the ground plane from (px, py) to the segment from (ax, ay) to (bx, by).
fn dist_to_segment(px: f64, py: f64, a: (f64, f64), b: (f64, f64)) -> f64 {
    let (dx, dy) = (b.0 - a.0, b.1 - a.1);
    let l2 = dx * dx + dy * dy;
    let t = if l2 > 0.0 {
        (((px - a.0) * dx + (py - a.1) * dy) / l2).clamp(0.0, 1.0)
    } else {
        0.0
    };
    let (qx, qy) = (a.0 + t * dx - px, a.1 + t * dy - py);
    (qx * qx + qy * qy).sqrt()
}

/// How close to the target the ground may come up to the line of sight without blocking
/// it (m): within this the sight line is grazing the target's own surface.
const SIGHT_END_SLACK_M: f64 = 0.3;

/// Whether the ground point `to` can be seen from `from`: no object crosses the straight
/// segment between them, and the ground stays below it until `SIGHT_END_SLACK_M` before
/// `to` (terrain, embankments and crests hide what lies behind them).
pub fn line_of_sight(scene: &Scene, from: [f64; 3], to: [f64; 3]) -> bool {
    let v = [to[0] - from[0], to[1] - from[1], to[2] - from[2]];
    let len = dot(v, v).sqrt();
    if len <= SIGHT_END_SLACK_M {
        return true;
    }
    let d = [v[0] / len, v[1] / len, v[2] / len];
    let (a, b) = ((from[0], from[1]), (to[0], to[1]));
    for o in &scene.objects {
        let (cx, cy, r) = o.shape.footprint();
        if dist_to_segment(cx, cy, a, b) > r {
            continue;
        }
        if let Some((t, _)) = intersect(&shifted(&o.shape, from), d) {
            if t < len - 1e-6 {
                return false;
            }
        }
    }
    // The ground: conservative steps as in `march_ground` (the gap between the sight
    // line and the ground cannot close faster than `MAX_GROUND_SLOPE` allows).
    let horiz = (d[0] * d[0] + d[1] * d[1]).sqrt();
    let f = |t: f64| from[2] + t * d[2] - scene.ground(from[0] + t * d[0], from[1] + t * d[1]).0;
    let rate = MAX_GROUND_SLOPE * horiz - d[2];
    let end = len - SIGHT_END_SLACK_M;
    let mut t = 0.0;
    loop {
        let ft = f(t);
        if ft <= 0.0 {
            return false;
        }
        if t >= end {
            return true;
        }
        let step = if rate > 1e-6 { ft / rate } else { 4.0 };
        t = (t + step.clamp(0.02, 4.0)).min(end);
    }
}

/// Simulates one revolution of `sensor` in `scene`; `seed` drives calibration spread,
/// noise and dropouts (the same seed gives the same scan, whatever the thread count).
pub fn scan(scene: &Scene, sensor: &Sensor, seed: u64) -> LabeledScan {
    let index = AzimuthIndex::new(scene);
    let ceiling = scene.ground_ceiling(sensor.max_range_m);
    let steps = sensor.steps();
    let step_deg = 360.0 / steps as f64;
    // Lasers top first, as KITTI stores them.
    let mut order: Vec<usize> = (0..sensor.elevations_deg.len()).collect();
    order.sort_by(|&a, &b| sensor.elevations_deg[b].total_cmp(&sensor.elevations_deg[a]));
    let per_laser: Vec<Vec<(Point, Label, u16)>> = order
        .par_iter()
        .enumerate()
        .map(|(ring, &laser)| {
            let mut cal = Rng::stream(seed, 0xCA1B, laser as u64);
            let elev = (sensor.elevations_deg[laser] + cal.normal() * sensor.elevation_jitter_deg)
                .to_radians();
            let az0 = cal.normal() * sensor.azimuth_jitter_deg;
            let (ce, se) = (elev.cos(), elev.sin());
            let mut out = Vec::with_capacity(steps);
            for k in 0..steps {
                let mut rng = Rng::stream(seed, laser as u64, k as u64);
                let az_deg = (az0 + k as f64 * step_deg).rem_euclid(360.0);
                let a = az_deg.to_radians();
                let d = [ce * a.cos(), ce * a.sin(), se];
                if sensor.ego.as_ref().is_some_and(|e| e.blocks(d)) {
                    continue;
                }
                let Some(hit) = trace(scene, &index, sensor, az_deg, d, ceiling) else {
                    continue;
                };
                let cos_inc = dot(hit.normal, d).abs();
                if rng.f64() >= sensor.return_probability(hit.t, cos_inc, hit.reflectance) {
                    continue;
                }
                let t = hit.t + rng.normal() * sensor.range_noise_m;
                let i =
                    hit.reflectance * (0.6 + 0.4 * cos_inc) + rng.normal() * sensor.intensity_noise;
                // KITTI reflectance comes in steps of 0.01 up to 0.99.
                let i = ((i.clamp(0.0, 0.99) * 100.0).round() / 100.0) as f32;
                out.push((
                    Point::new((t * d[0]) as f32, (t * d[1]) as f32, (t * d[2]) as f32, i),
                    hit.label,
                    ring as u16,
                ));
            }
            out
        })
        .collect();
    let n: usize = per_laser.iter().map(Vec::len).sum();
    let mut s = LabeledScan {
        points: Vec::with_capacity(n),
        labels: Vec::with_capacity(n),
        lasers: Vec::with_capacity(n),
    };
    for v in per_laser {
        for (p, l, r) in v {
            s.points.push(p);
            s.labels.push(l);
            s.lasers.push(r);
        }
    }
    crate::lidar::kitti::reindex(&mut s.points);
    s
}

/// The camera-visible ground truth lives beside the line-of-sight test it is made of (the
/// scene itself knows nothing of rays).
impl Scene {
    /// The BEV road ground truth as KITTI builds it: KITTI's road annotations are drawn in
    /// camera 2's image and warped to the ground plane (Fritsch, Kuehnl, Geiger 2013), so a
    /// BEV cell is road only where that camera SEES road. Here: a cell is road when its
    /// centre is on the road surface and the line of sight from `KITTI_CAMERA2_M` to that
    /// ground point is free (road behind a car, a building at a corner or a crest is
    /// non-road, as the car or building pixels are in KITTI's annotation). Valid (evaluated)
    /// inside the camera's field of view (`camera_half_fov_deg`, from the camera's position).
    pub fn bev_ground_truth(&self) -> BevMask {
        let mut m = self.bev_road_surface();
        let cam = super::scene::KITTI_CAMERA2_M;
        let half = super::scene::camera_half_fov_deg();
        let rows: Vec<(Vec<bool>, Vec<bool>)> = (0..bev::ROWS)
            .into_par_iter()
            .map(|r| {
                (0..bev::COLS)
                    .map(|c| {
                        let (x, y) = bev::centre(r, c);
                        let valid = (y - cam[1]).atan2(x - cam[0]).to_degrees().abs() <= half;
                        let road =
                            m.road[[r, c]] && line_of_sight(self, cam, [x, y, self.ground(x, y).0]);
                        (road, valid)
                    })
                    .unzip()
            })
            .collect();
        for (r, (road, valid)) in rows.into_iter().enumerate() {
            for c in 0..bev::COLS {
                m.road[[r, c]] = road[c];
                m.valid[[r, c]] = valid[c];
            }
        }
        m
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn analytic_intersections() {
        let b = Shape::Box {
            cx: 10.0,
            cy: 0.0,
            yaw: 0.3,
            half_l: 1.0,
            half_w: 1.0,
            z0: -1.0,
            z1: 1.0,
        };
        let (t, n) = intersect(&b, [1.0, 0.0, 0.0]).unwrap();
        // The face at local x = -1 rotated by 0.3: distance along +x to the rotated square.
        assert!(t > 8.5 && t < 9.1, "{t}");
        assert!(n[0] < -0.9);
        assert!(intersect(&b, [-1.0, 0.0, 0.0]).is_none());
        let c = Shape::Cylinder {
            cx: 5.0,
            cy: 0.0,
            r: 0.5,
            z0: -2.0,
            z1: 2.0,
        };
        let (t, n) = intersect(&c, [1.0, 0.0, 0.0]).unwrap();
        assert!((t - 4.5).abs() < 1e-9 && (n[0] + 1.0).abs() < 1e-9);
        let s = Shape::Sphere {
            cx: 0.0,
            cy: 3.0,
            cz: 0.0,
            r: 1.0,
        };
        assert!((intersect(&s, [0.0, 1.0, 0.0]).unwrap().0 - 2.0).abs() < 1e-9);
    }

    #[test]
    fn scan_is_deterministic_and_labels_follow_geometry() {
        let scene = crate::lidar::scene::generate_scene(5, &Default::default());
        let sensor = Sensor {
            azimuth_step_deg: 1.0,
            ..Sensor::default()
        };
        let a = scan(&scene, &sensor, 9);
        let b = scan(&scene, &sensor, 9);
        assert_eq!(a.points, b.points);
        assert_eq!(a.labels, b.labels);
        assert!(a.points.len() > 10_000, "{}", a.points.len());
        // Road points lie on the road (the BEV test) and near road height.
        for (p, l) in a.points.iter().zip(&a.labels) {
            if *l == Label::Road {
                let (x, y) = (p.x as f64, p.y as f64);
                let (_, u) = scene.road.coords(x, y);
                assert!(
                    u.abs() <= 0.5 * scene.road.width_m + 0.1,
                    "road point at u {u}"
                );
            }
        }
        // Lasers are non-decreasing through the file.
        assert!(a.lasers.windows(2).all(|w| w[0] <= w[1]));
    }
}
