//! Procedural road scenes in the sensor frame (x forward, y left, z up; the sensor sits
//! `sensor_height_m` above the road under it): a straight or curved road of 1–4 lanes with
//! a crowned surface, a longitudinal grade and lane markings; on each side a curb (raised,
//! or flush so the sidewalk is at road height — the paper's main false positive), a
//! sidewalk, then terrain (grass or soil, rough, on an embankment or a ditch); buildings,
//! parked and moving cars, poles, trees, hedges and pedestrians. Everything follows from
//! the seed.

use crate::lidar::bev::BevMask;
use crate::lidar::labels::Label;
use crate::lidar::rng::{mix64, Rng};
use serde::{Deserialize, Serialize};
use std::f64::consts::PI;

/// KITTI's camera 2 half field of view: atan(1242 / 2 / 707.05 px) = 41.3°. The BEV
/// ground truth is valid (evaluated) inside it, as in the road benchmark.
pub fn camera_half_fov_deg() -> f64 {
    (1242.0f64 / 2.0 / 707.0493).atan().to_degrees()
}

/// Ranges the generator draws from (min, max), and per-side probabilities.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct SceneParams {
    pub sensor_height_m: f64,
    pub lanes: (u32, u32),
    pub lane_width_m: (f64, f64),
    /// Fraction of curved roads, and the largest curvature (1/m).
    pub curved_fraction: f64,
    pub max_curvature_per_m: f64,
    /// Largest longitudinal grade (rise per metre).
    pub max_grade: f64,
    /// Raised curb height (m).
    pub curb_height_m: (f64, f64),
    /// Per side: probability of a sidewalk, and of a flush one (at road height, no step).
    pub sidewalk_fraction: f64,
    pub flush_fraction: f64,
    /// Per side: probability of a row of buildings.
    pub building_fraction: f64,
    pub parked_cars: (u32, u32),
    pub moving_cars: (u32, u32),
    pub poles: (u32, u32),
    pub trees: (u32, u32),
    pub pedestrians: (u32, u32),
}

impl Default for SceneParams {
    fn default() -> Self {
        SceneParams {
            sensor_height_m: 1.73,
            lanes: (1, 4),
            lane_width_m: (2.9, 3.7),
            curved_fraction: 0.5,
            max_curvature_per_m: 1.0 / 80.0,
            max_grade: 0.05,
            curb_height_m: (0.08, 0.18),
            sidewalk_fraction: 0.7,
            flush_fraction: 0.25,
            building_fraction: 0.55,
            parked_cars: (0, 8),
            moving_cars: (0, 4),
            poles: (2, 10),
            trees: (0, 12),
            pedestrians: (0, 4),
        }
    }
}

/// What a surface is made of: its label and its reflectance at 905 nm.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Material {
    Asphalt,
    Marking,
    Concrete,
    Paving,
    Grass,
    Soil,
    Wall,
    CarBody,
    Glass,
    Metal,
    Bark,
    Foliage,
    Cloth,
}

impl Material {
    /// Label of a ground material (objects are always obstacles).
    pub fn ground_label(self) -> Label {
        match self {
            Material::Asphalt | Material::Marking => Label::Road,
            Material::Concrete => Label::Curb,
            Material::Paving => Label::Sidewalk,
            Material::Grass | Material::Soil => Label::Terrain,
            _ => Label::Obstacle,
        }
    }

    /// Typical diffuse reflectance on KITTI's 0…1 scale.
    pub fn reflectance(self) -> f64 {
        match self {
            Material::Asphalt => 0.22,
            Material::Marking => 0.75,
            Material::Concrete => 0.36,
            Material::Paving => 0.30,
            Material::Grass => 0.38,
            Material::Soil => 0.25,
            Material::Wall => 0.32,
            Material::CarBody => 0.30,
            Material::Glass => 0.06,
            Material::Metal => 0.45,
            Material::Bark => 0.28,
            Material::Foliage => 0.35,
            Material::Cloth => 0.25,
        }
    }
}

/// The road's centreline: through `p0` (the point nearest the sensor) with heading
/// `heading_rad`, curvature `curvature_per_m` (positive turns left).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Road {
    pub p0: (f64, f64),
    pub heading_rad: f64,
    pub curvature_per_m: f64,
    pub lanes: u32,
    pub lane_width_m: f64,
    /// Total paved width (m), lanes plus shoulders.
    pub width_m: f64,
    /// Cross slope from the centre to the edges (m per m).
    pub crown: f64,
    /// Longitudinal grade (m per m) and vertical curvature (1/m).
    pub grade: f64,
    pub vertical_curvature: f64,
    pub edge_lines: bool,
}

/// One side of the road (left: u > 0, right: u < 0).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Side {
    /// Curb width (m, 0 = none) and its height above the road edge (m, ~0 = flush).
    pub curb_width_m: f64,
    pub curb_height_m: f64,
    /// Sidewalk width (m, 0 = none).
    pub sidewalk_width_m: f64,
    /// Step from the sidewalk (or road edge) to the terrain (m), then a slope (m per m)
    /// over `slope_length_m` (embankment when positive, ditch when negative).
    pub terrain_step_m: f64,
    pub terrain_slope: f64,
    pub slope_length_m: f64,
    /// Bump amplitude (m) and whether the terrain is grass (else soil).
    pub roughness_m: f64,
    pub grass: bool,
}

impl Side {
    /// Lateral distance from the road edge to where the terrain starts (m).
    pub fn terrain_start(&self) -> f64 {
        self.curb_width_m + self.sidewalk_width_m
    }
}

/// A solid shape in the scene.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(tag = "shape", rename_all = "snake_case")]
pub enum Shape {
    /// A box with vertical sides: centre (cx, cy), yaw, half length / width, z from z0 to z1.
    Box {
        cx: f64,
        cy: f64,
        yaw: f64,
        half_l: f64,
        half_w: f64,
        z0: f64,
        z1: f64,
    },
    /// A vertical cylinder.
    Cylinder {
        cx: f64,
        cy: f64,
        r: f64,
        z0: f64,
        z1: f64,
    },
    Sphere {
        cx: f64,
        cy: f64,
        cz: f64,
        r: f64,
    },
}

impl Shape {
    /// Centre in the ground plane and a radius enclosing the footprint.
    pub fn footprint(&self) -> (f64, f64, f64) {
        match *self {
            Shape::Box {
                cx,
                cy,
                half_l,
                half_w,
                ..
            } => (cx, cy, (half_l * half_l + half_w * half_w).sqrt()),
            Shape::Cylinder { cx, cy, r, .. } => (cx, cy, r),
            Shape::Sphere { cx, cy, r, .. } => (cx, cy, r),
        }
    }
}

/// An obstacle: a shape, its material and its reflectance (cars vary in paint).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Object {
    pub kind: String,
    pub shape: Shape,
    pub material: Material,
    pub reflectance: f64,
}

/// A generated scene.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Scene {
    pub seed: u64,
    pub sensor_height_m: f64,
    pub road: Road,
    /// [left, right].
    pub sides: [Side; 2],
    /// Sensor roll relative to the road (rad): the ground rises by `roll·y`.
    pub roll_rad: f64,
    pub objects: Vec<Object>,
}

/// Smooth value noise in about [-1, 1] with lattice spacing 1, keyed by `key`.
fn value_noise(x: f64, y: f64, key: u64) -> f64 {
    let (xf, yf) = (x.floor(), y.floor());
    let (tx, ty) = (x - xf, y - yf);
    let (sx, sy) = (tx * tx * (3.0 - 2.0 * tx), ty * ty * (3.0 - 2.0 * ty));
    let (ix, iy) = (xf as i64, yf as i64);
    let h = |a: i64, b: i64| {
        let v = mix64(
            key ^ mix64(
                (a as u64).wrapping_mul(0x9e37_79b9) ^ (b as u64).wrapping_mul(0x85eb_ca6b) << 1,
            ),
        );
        (v >> 11) as f64 / (1u64 << 52) as f64 - 1.0
    };
    let a = h(ix, iy) + (h(ix + 1, iy) - h(ix, iy)) * sx;
    let b = h(ix, iy + 1) + (h(ix + 1, iy + 1) - h(ix, iy + 1)) * sx;
    a + (b - a) * sy
}

impl Road {
    fn straight(&self) -> bool {
        self.curvature_per_m.abs() < 1e-9
    }

    /// Unit normal pointing left of the heading at p0.
    fn normal(&self) -> (f64, f64) {
        (-self.heading_rad.sin(), self.heading_rad.cos())
    }

    /// Road coordinates of a ground point: s along the centreline from p0 (m), u the
    /// signed lateral offset (m, positive left).
    pub fn coords(&self, x: f64, y: f64) -> (f64, f64) {
        let (dx, dy) = (x - self.p0.0, y - self.p0.1);
        let (c, s) = (self.heading_rad.cos(), self.heading_rad.sin());
        if self.straight() {
            return (dx * c + dy * s, -dx * s + dy * c);
        }
        let r = 1.0 / self.curvature_per_m;
        let n = self.normal();
        let (cx, cy) = (self.p0.0 + r * n.0, self.p0.1 + r * n.1);
        let (vx, vy) = (x - cx, y - cy);
        let d = (vx * vx + vy * vy).sqrt();
        let a0 = (self.p0.1 - cy).atan2(self.p0.0 - cx);
        let a = vy.atan2(vx);
        let da = (a - a0 + PI).rem_euclid(2.0 * PI) - PI;
        (r * da, self.curvature_per_m.signum() * (r.abs() - d))
    }

    /// The ground point at road coordinates (s, u) and the road heading there.
    pub fn point(&self, s: f64, u: f64) -> (f64, f64, f64) {
        let (c, sn) = (self.heading_rad.cos(), self.heading_rad.sin());
        if self.straight() {
            let n = self.normal();
            return (
                self.p0.0 + s * c + u * n.0,
                self.p0.1 + s * sn + u * n.1,
                self.heading_rad,
            );
        }
        let r = 1.0 / self.curvature_per_m;
        let n = self.normal();
        let (cx, cy) = (self.p0.0 + r * n.0, self.p0.1 + r * n.1);
        let a0 = (self.p0.1 - cy).atan2(self.p0.0 - cx);
        let a = a0 + s / r;
        let d = r.abs() - self.curvature_per_m.signum() * u;
        (
            cx + d * a.cos(),
            cy + d * a.sin(),
            self.heading_rad + s * self.curvature_per_m,
        )
    }

    /// Height of the road centre at arc length s (m), before the sensor's roll.
    fn centre_z(&self, s: f64, sensor_h: f64) -> f64 {
        -sensor_h + self.grade * s + 0.5 * self.vertical_curvature * s * s
    }

    /// Lane markings: 0.15 m lines between lanes (dashed 3 m on, 6 m off) and solid edge lines.
    fn marking(&self, s: f64, u: f64) -> bool {
        let half = 0.5 * self.width_m;
        let lanes_w = self.lanes as f64 * self.lane_width_m;
        let left_edge = 0.5 * lanes_w;
        if self.edge_lines && ((u - left_edge).abs() < 0.075 || (u + left_edge).abs() < 0.075) {
            return u.abs() < half;
        }
        for k in 1..self.lanes {
            let ul = -left_edge + k as f64 * self.lane_width_m;
            if (u - ul).abs() < 0.075 && s.rem_euclid(9.0) < 3.0 {
                return true;
            }
        }
        false
    }
}

impl Scene {
    /// True where the ground point (x, y) is road surface (the BEV ground truth).
    pub fn is_road(&self, x: f64, y: f64) -> bool {
        let (_, u) = self.road.coords(x, y);
        u.abs() <= 0.5 * self.road.width_m
    }

    /// Ground height (m, sensor frame) and material at (x, y).
    pub fn ground(&self, x: f64, y: f64) -> (f64, Material) {
        let (s, u) = self.road.coords(x, y);
        let base = self.road.centre_z(s, self.sensor_height_m) + self.roll_rad * y;
        let half = 0.5 * self.road.width_m;
        let au = u.abs();
        if au <= half {
            let z = base - self.road.crown * au;
            let m = if self.road.marking(s, u) {
                Material::Marking
            } else {
                Material::Asphalt
            };
            return (z, m);
        }
        let side = &self.sides[if u >= 0.0 { 0 } else { 1 }];
        let e = au - half;
        let edge = base - self.road.crown * half;
        if e <= side.curb_width_m {
            return (edge + side.curb_height_m, Material::Concrete);
        }
        if e <= side.terrain_start() {
            // Sidewalks drain towards the road: 1.5 % cross slope.
            let z = edge + side.curb_height_m + 0.015 * (e - side.curb_width_m);
            return (z, Material::Paving);
        }
        let e2 = e - side.terrain_start();
        let walk_top = if side.sidewalk_width_m > 0.0 {
            0.015 * side.sidewalk_width_m
        } else {
            0.0
        };
        let key = self.seed ^ if u >= 0.0 { 0x1111 } else { 0x2222 };
        let bumps = side.roughness_m
            * (0.7 * value_noise(x / 4.0, y / 4.0, key)
                + 0.3 * value_noise(x / 0.6, y / 0.6, key ^ 0x77));
        // Bumps fade in over the first metre so the terrain meets the edge cleanly.
        let fade = e2.min(1.0);
        let z = edge
            + side.curb_height_m
            + walk_top
            + side.terrain_step_m
            + side.terrain_slope * e2.min(side.slope_length_m)
            + fade * bumps;
        let m = if side.grass {
            Material::Grass
        } else {
            Material::Soil
        };
        (z, m)
    }

    /// A bound on the ground height anywhere within `range` m of the sensor: rays above it
    /// going up cannot hit the ground.
    pub fn ground_ceiling(&self, range: f64) -> f64 {
        let r = &self.road;
        let mut z = -self.sensor_height_m
            + r.grade.abs() * range
            + 0.5 * r.vertical_curvature.abs() * range * range;
        let side_max = self
            .sides
            .iter()
            .map(|s| {
                s.curb_height_m.max(0.0)
                    + 0.015 * s.sidewalk_width_m
                    + s.terrain_step_m.max(0.0)
                    + (s.terrain_slope * s.slope_length_m).max(0.0)
                    + s.roughness_m
            })
            .fold(0.0, f64::max);
        z += side_max + self.roll_rad.abs() * range + 0.05;
        z
    }

    /// Every BEV cell whose centre is on the road surface, seen or not (everything valid):
    /// the full road polygon, for comparison with the camera's view.
    pub fn bev_road_surface(&self) -> BevMask {
        BevMask::from_fn(|x, y| self.is_road(x, y))
    }
}

/// Where KITTI's camera 2 (the left colour camera, whose image the road benchmark
/// annotates) sits in the Velodyne frame (m): the cameras are 0.27 m ahead of the
/// Velodyne and 1.65 m above the ground against its 1.73 m (Geiger et al., "Vision meets
/// Robotics", 2013, Fig. 3), camera 2 is 0.06 m left of camera 0 (P2's baseline,
/// 45.76 px / 707.05 px); the two calibrations in ../shared/data/kitti put camera 0 at
/// x 0.27–0.33 m, y −0.00…−0.02 m, z −0.06…−0.08 m.
pub const KITTI_CAMERA2_M: [f64; 3] = [0.27, 0.06, -0.08];

/// Generates the scene of `seed`.
pub fn generate_scene(seed: u64, p: &SceneParams) -> Scene {
    let mut rng = Rng::new(seed);
    let lanes = rng.int(p.lanes.0 as i64, p.lanes.1 as i64).max(1) as u32;
    let lane_w = rng.range(p.lane_width_m.0, p.lane_width_m.1);
    let shoulder = if rng.chance(0.5) {
        rng.range(0.0, 1.2)
    } else {
        0.0
    };
    let width = lanes as f64 * lane_w + 2.0 * shoulder;
    // The ego car drives in the rightmost lane, or any lane on multi-lane roads.
    let ego_lane = if rng.chance(0.6) {
        0
    } else {
        rng.int(0, lanes as i64 - 1) as u32
    };
    let u_ego =
        -0.5 * lanes as f64 * lane_w + (ego_lane as f64 + 0.5) * lane_w + rng.range(-0.3, 0.3);
    let heading = rng.normal() * 2f64.to_radians();
    let curvature = if rng.chance(p.curved_fraction) {
        let k = rng.range(1.0 / 400.0, p.max_curvature_per_m.max(1.0 / 400.0));
        if rng.chance(0.5) {
            k
        } else {
            -k
        }
    } else {
        0.0
    };
    let n = (-heading.sin(), heading.cos());
    let road = Road {
        p0: (-u_ego * n.0, -u_ego * n.1),
        heading_rad: heading,
        curvature_per_m: curvature,
        lanes,
        lane_width_m: lane_w,
        width_m: width,
        crown: rng.range(0.003, 0.015),
        grade: rng.range(-p.max_grade, p.max_grade),
        vertical_curvature: rng.range(-1.0, 1.0) * 2e-4,
        edge_lines: rng.chance(0.6),
    };
    let side = |rng: &mut Rng| {
        let walk = rng.chance(p.sidewalk_fraction);
        let flush = walk && rng.chance(p.flush_fraction);
        let (cw, ch) = if flush {
            (rng.range(0.1, 0.3), rng.range(0.0, 0.02))
        } else if walk || rng.chance(0.3) {
            (
                rng.range(0.12, 0.25),
                rng.range(p.curb_height_m.0, p.curb_height_m.1),
            )
        } else {
            (0.0, 0.0)
        };
        let slope_kind = rng.f64();
        let (slope, len) = if slope_kind < 0.5 {
            (rng.range(-0.03, 0.03), 30.0)
        } else if slope_kind < 0.8 {
            (rng.range(0.15, 0.45), rng.range(2.0, 8.0))
        } else {
            (rng.range(-0.35, -0.15), rng.range(1.0, 3.0))
        };
        Side {
            curb_width_m: cw,
            curb_height_m: ch,
            sidewalk_width_m: if walk { rng.range(1.5, 4.0) } else { 0.0 },
            terrain_step_m: rng.range(-0.08, 0.1),
            terrain_slope: slope,
            slope_length_m: len,
            roughness_m: rng.range(0.03, 0.12),
            grass: rng.chance(0.7),
        }
    };
    let sides = [side(&mut rng), side(&mut rng)];
    let mut scene = Scene {
        seed,
        sensor_height_m: p.sensor_height_m,
        road,
        sides,
        roll_rad: rng.normal() * 0.005,
        objects: Vec::new(),
    };
    place_objects(&mut scene, p, &mut rng, u_ego);
    scene
}

/// Adds buildings, cars, poles, trees, hedges and pedestrians along the road.
fn place_objects(scene: &mut Scene, p: &SceneParams, rng: &mut Rng, u_ego: f64) {
    let road = scene.road.clone();
    let half = 0.5 * road.width_m;
    let mut objs: Vec<Object> = Vec::new();
    let gz = |scene: &Scene, x: f64, y: f64| scene.ground(x, y).0;
    // Footprints already taken, as (s, u, half length, half width) in road coordinates.
    let mut taken: Vec<(f64, f64, f64, f64)> = vec![(0.0, u_ego, 3.0, 1.2)];
    let free = |taken: &[(f64, f64, f64, f64)], s: f64, u: f64, hl: f64, hw: f64| {
        taken.iter().all(|&(ts, tu, thl, thw)| {
            (s - ts).abs() > hl + thl + 0.3 || (u - tu).abs() > hw + thw + 0.3
        })
    };
    let side_sign = [1.0, -1.0];
    // Buildings.
    for (k, sd) in scene.sides.clone().iter().enumerate() {
        if !rng.chance(p.building_fraction) {
            // Hedges or fences instead, now and then.
            if rng.chance(0.4) {
                let setback = half + sd.terrain_start() + rng.range(1.0, 5.0);
                let mut s = rng.range(-50.0, -20.0);
                while s < 70.0 {
                    let len = rng.range(5.0, 25.0);
                    let u = side_sign[k] * (setback + 0.5);
                    let (x, y, hd) = road.point(s + 0.5 * len, u);
                    let z0 = gz(scene, x, y) - 0.3;
                    objs.push(Object {
                        kind: "hedge".into(),
                        shape: Shape::Box {
                            cx: x,
                            cy: y,
                            yaw: hd,
                            half_l: 0.5 * len,
                            half_w: 0.5,
                            z0,
                            z1: z0 + 0.3 + rng.range(0.8, 1.8),
                        },
                        material: Material::Foliage,
                        reflectance: rng.range(0.25, 0.45),
                    });
                    s += len + rng.range(2.0, 15.0);
                }
            }
            continue;
        }
        let setback = half + sd.terrain_start() + rng.range(0.5, 6.0);
        let mut s = rng.range(-70.0, -40.0);
        while s < 90.0 {
            let len = rng.range(10.0, 30.0);
            let depth = rng.range(8.0, 15.0);
            let u = side_sign[k] * (setback + 0.5 * depth);
            let (x, y, hd) = road.point(s + 0.5 * len, u);
            let (ex, ey, _) = road.point(s + 0.5 * len, side_sign[k] * setback);
            let z0 = gz(scene, ex, ey) - 0.5;
            objs.push(Object {
                kind: "building".into(),
                shape: Shape::Box {
                    cx: x,
                    cy: y,
                    yaw: hd,
                    half_l: 0.5 * len,
                    half_w: 0.5 * depth,
                    z0,
                    z1: z0 + 0.5 + rng.range(4.0, 15.0),
                },
                material: Material::Wall,
                reflectance: rng.range(0.2, 0.5),
            });
            s += len
                + if rng.chance(0.4) {
                    rng.range(2.0, 10.0)
                } else {
                    0.0
                };
        }
    }
    // Cars: parked ones along the edges, moving ones in lanes.
    let car = |rng: &mut Rng,
               objs: &mut Vec<Object>,
               taken: &mut Vec<(f64, f64, f64, f64)>,
               s: f64,
               u: f64,
               scene: &Scene| {
        let hl = rng.range(1.9, 2.5);
        let hw = rng.range(0.8, 0.95);
        if !free(taken, s, u, hl, hw) {
            return;
        }
        taken.push((s, u, hl, hw));
        let (x, y, hd) = road.point(s, u);
        let hd = hd + if rng.chance(0.5) { 0.0 } else { PI } + rng.normal() * 0.03;
        let g = gz(scene, x, y);
        let van = rng.chance(0.15);
        let body_top = g + rng.range(0.85, 1.05);
        let roof = g + if van {
            rng.range(1.8, 2.3)
        } else {
            rng.range(1.4, 1.6)
        };
        let paint = rng.range(0.05, 0.8);
        objs.push(Object {
            kind: "car".into(),
            shape: Shape::Box {
                cx: x,
                cy: y,
                yaw: hd,
                half_l: hl,
                half_w: hw,
                z0: g + 0.15,
                z1: body_top,
            },
            material: Material::CarBody,
            reflectance: paint,
        });
        let (cl, shift) = if van {
            (hl * 0.8, -0.1 * hl)
        } else {
            (hl * rng.range(0.45, 0.6), -0.15 * hl)
        };
        objs.push(Object {
            kind: "car".into(),
            shape: Shape::Box {
                cx: x + shift * hd.cos(),
                cy: y + shift * hd.sin(),
                yaw: hd,
                half_l: cl,
                half_w: hw - 0.08,
                z0: body_top - 0.01,
                z1: roof,
            },
            material: Material::Glass,
            reflectance: if van { paint } else { 0.06 },
        });
    };
    let n_parked = rng.int(p.parked_cars.0 as i64, p.parked_cars.1 as i64);
    for _ in 0..n_parked {
        let k = rng.int(0, 1) as usize;
        let u = side_sign[k] * (half - 1.0);
        if road.width_m < 7.0 {
            continue;
        }
        let s = rng.range(-40.0, 60.0);
        car(rng, &mut objs, &mut taken, s, u, scene);
    }
    let n_moving = rng.int(p.moving_cars.0 as i64, p.moving_cars.1 as i64);
    for _ in 0..n_moving {
        let lane = rng.int(0, road.lanes as i64 - 1) as f64;
        let u = -0.5 * road.lanes as f64 * road.lane_width_m + (lane + 0.5) * road.lane_width_m;
        let s = if rng.chance(0.7) {
            rng.range(7.0, 60.0)
        } else {
            rng.range(-40.0, -7.0)
        };
        car(rng, &mut objs, &mut taken, s, u, scene);
    }
    // Poles along the outer edge of the sidewalk (or 0.5–2 m into the terrain).
    let n_poles = rng.int(p.poles.0 as i64, p.poles.1 as i64);
    for _ in 0..n_poles {
        let k = rng.int(0, 1) as usize;
        let sd = &scene.sides[k];
        let u = side_sign[k]
            * (half
                + sd.terrain_start()
                + if sd.sidewalk_width_m > 0.0 {
                    -0.3
                } else {
                    rng.range(0.5, 2.0)
                });
        let s = rng.range(-50.0, 70.0);
        if !free(&taken, s, u, 0.2, 0.2) {
            continue;
        }
        taken.push((s, u, 0.2, 0.2));
        let (x, y, _) = road.point(s, u);
        let g = gz(scene, x, y);
        objs.push(Object {
            kind: "pole".into(),
            shape: Shape::Cylinder {
                cx: x,
                cy: y,
                r: rng.range(0.06, 0.15),
                z0: g - 0.2,
                z1: g + rng.range(3.0, 9.0),
            },
            material: Material::Metal,
            reflectance: rng.range(0.3, 0.6),
        });
    }
    // Trees on the terrain.
    let n_trees = rng.int(p.trees.0 as i64, p.trees.1 as i64);
    for _ in 0..n_trees {
        let k = rng.int(0, 1) as usize;
        let sd = &scene.sides[k];
        let u = side_sign[k] * (half + sd.terrain_start() + rng.range(1.0, 8.0));
        let s = rng.range(-50.0, 70.0);
        let canopy = rng.range(1.2, 3.0);
        if !free(&taken, s, u, canopy, canopy) {
            continue;
        }
        taken.push((s, u, canopy, canopy));
        let (x, y, _) = road.point(s, u);
        let g = gz(scene, x, y);
        let trunk = g + rng.range(1.5, 3.0);
        objs.push(Object {
            kind: "tree".into(),
            shape: Shape::Cylinder {
                cx: x,
                cy: y,
                r: rng.range(0.1, 0.25),
                z0: g - 0.2,
                z1: trunk + 0.3,
            },
            material: Material::Bark,
            reflectance: rng.range(0.2, 0.35),
        });
        objs.push(Object {
            kind: "tree".into(),
            shape: Shape::Sphere {
                cx: x,
                cy: y,
                cz: trunk + 0.8 * canopy,
                r: canopy,
            },
            material: Material::Foliage,
            reflectance: rng.range(0.25, 0.45),
        });
    }
    // Pedestrians on sidewalks.
    let n_ped = rng.int(p.pedestrians.0 as i64, p.pedestrians.1 as i64);
    for _ in 0..n_ped {
        let k = rng.int(0, 1) as usize;
        let sd = &scene.sides[k];
        if sd.sidewalk_width_m <= 0.0 {
            continue;
        }
        let u = side_sign[k]
            * (half + sd.curb_width_m + rng.range(0.4, sd.sidewalk_width_m - 0.3).max(0.4));
        let s = rng.range(-30.0, 50.0);
        if !free(&taken, s, u, 0.3, 0.3) {
            continue;
        }
        taken.push((s, u, 0.3, 0.3));
        let (x, y, _) = road.point(s, u);
        let g = gz(scene, x, y);
        objs.push(Object {
            kind: "pedestrian".into(),
            shape: Shape::Cylinder {
                cx: x,
                cy: y,
                r: 0.25,
                z0: g - 0.05,
                z1: g + rng.range(1.5, 1.9),
            },
            material: Material::Cloth,
            reflectance: rng.range(0.1, 0.5),
        });
    }
    // Far background (tree lines, distant buildings) 45–85 m out, with gaps and none across
    // the road: every laser, even the top one at +2°, gets returns over most of the turn,
    // as in KITTI's scans.
    let mut a = rng.range(0.0, 10.0);
    while a < 360.0 {
        let width = rng.range(5.0, 20.0);
        if rng.chance(0.6) {
            let dist = rng.range(45.0, 85.0);
            let mid = (a + 0.5 * width).to_radians();
            let (x, y) = (dist * mid.cos(), dist * mid.sin());
            let (_, u) = road.coords(x, y);
            if u.abs() > half + 8.0 {
                let half_l = dist * (0.5 * width).to_radians().tan();
                let g = gz(scene, x, y);
                let tree = rng.chance(0.6);
                objs.push(Object {
                    kind: "background".into(),
                    shape: Shape::Box {
                        cx: x,
                        cy: y,
                        yaw: mid + 0.5 * PI,
                        half_l,
                        half_w: 2.0,
                        z0: g - 1.0,
                        z1: g + rng.range(6.0, 18.0),
                    },
                    material: if tree {
                        Material::Foliage
                    } else {
                        Material::Wall
                    },
                    reflectance: rng.range(0.2, 0.45),
                });
            }
        }
        a += width;
    }
    // Nothing may stand on the sensor itself.
    objs.retain(|o| {
        let (cx, cy, r) = o.shape.footprint();
        (cx * cx + cy * cy).sqrt() > r + 1.5
    });
    scene.objects = objs;
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::lidar::bev;

    #[test]
    fn same_seed_same_scene_and_sensor_on_the_road() {
        let p = SceneParams::default();
        for seed in 0..20 {
            let a = generate_scene(seed, &p);
            assert_eq!(a, generate_scene(seed, &p));
            assert!(
                a.is_road(0.0, 0.0),
                "seed {seed}: the sensor is on the road"
            );
            let (z, m) = a.ground(0.0, 0.0);
            assert!((z + 1.73).abs() < 0.1, "seed {seed}: ground {z}");
            assert_eq!(m.ground_label(), Label::Road);
            assert!(a.ground_ceiling(120.0) >= z);
        }
        assert_ne!(generate_scene(1, &p), generate_scene(2, &p));
    }

    #[test]
    fn road_coords_invert_point() {
        for k in [0.0, 1.0 / 80.0, -1.0 / 150.0] {
            let r = Road {
                p0: (0.3, 1.5),
                heading_rad: 0.05,
                curvature_per_m: k,
                lanes: 2,
                lane_width_m: 3.5,
                width_m: 7.0,
                crown: 0.01,
                grade: 0.0,
                vertical_curvature: 0.0,
                edge_lines: false,
            };
            for (s, u) in [(0.0, 0.0), (20.0, 3.0), (-15.0, -6.0), (40.0, 1.0)] {
                let (x, y, _) = r.point(s, u);
                let (s2, u2) = r.coords(x, y);
                assert!(
                    (s - s2).abs() < 1e-9 && (u - u2).abs() < 1e-9,
                    "k {k}: ({s},{u}) → ({s2},{u2})"
                );
            }
        }
    }

    #[test]
    fn cross_section_has_curb_step_and_labels() {
        let mut s = generate_scene(3, &SceneParams::default());
        s.road = Road {
            p0: (0.0, 2.0),
            heading_rad: 0.0,
            curvature_per_m: 0.0,
            lanes: 2,
            lane_width_m: 3.5,
            width_m: 7.0,
            crown: 0.0,
            grade: 0.0,
            vertical_curvature: 0.0,
            edge_lines: false,
        };
        s.roll_rad = 0.0;
        // Seed 3's objects stood along its own road; none here, so all the road is seen.
        s.objects.clear();
        s.sides[0] = Side {
            curb_width_m: 0.2,
            curb_height_m: 0.15,
            sidewalk_width_m: 2.0,
            terrain_step_m: 0.0,
            terrain_slope: 0.0,
            slope_length_m: 10.0,
            roughness_m: 0.0,
            grass: true,
        };
        // Left edge at y = 2 + 3.5 = 5.5.
        assert_eq!(s.ground(10.0, 5.4).1, Material::Asphalt);
        let (zc, mc) = s.ground(10.0, 5.6);
        assert_eq!(mc, Material::Concrete);
        assert!((zc - (-1.73 + 0.15)).abs() < 1e-9);
        assert_eq!(s.ground(10.0, 6.5).1.ground_label(), Label::Sidewalk);
        assert_eq!(s.ground(10.0, 8.0).1.ground_label(), Label::Terrain);
        let gt = s.bev_ground_truth();
        // At x = 20 m: road from y = -1.5 to 5.5 → 140 cells.
        let (r, _) = bev::cell_of(20.0, 0.0).unwrap();
        assert_eq!(gt.road.row(r).iter().filter(|&&v| v).count(), 140);
        assert!(!gt.valid[[799, 0]] && gt.valid[[0, 200]]);
    }

    /// A flat straight 7 m road ahead with nothing on it.
    fn flat_scene() -> Scene {
        let mut s = generate_scene(3, &SceneParams::default());
        s.road = Road {
            p0: (0.0, 0.0),
            heading_rad: 0.0,
            curvature_per_m: 0.0,
            lanes: 2,
            lane_width_m: 3.5,
            width_m: 7.0,
            crown: 0.0,
            grade: 0.0,
            vertical_curvature: 0.0,
            edge_lines: false,
        };
        s.roll_rad = 0.0;
        s.objects.clear();
        s
    }

    #[test]
    fn ground_truth_is_the_road_the_camera_sees() {
        let mut s = flat_scene();
        let open = s.bev_ground_truth();
        assert_eq!(open.road, s.bev_road_surface().road);
        // A car (1.5 m tall) 20 m ahead in the camera's lane hides the road behind it.
        s.objects.push(Object {
            kind: "car".into(),
            shape: Shape::Box {
                cx: 20.0,
                cy: 0.0,
                yaw: 0.0,
                half_l: 2.2,
                half_w: 0.9,
                z0: -1.58,
                z1: -0.23,
            },
            material: Material::CarBody,
            reflectance: 0.3,
        });
        let gt = s.bev_ground_truth();
        let at = |m: &BevMask, x: f64, y: f64| {
            let (r, c) = bev::cell_of(x, y).unwrap();
            m.road[[r, c]]
        };
        // Before the car: road. Under the car and in its shadow: not road, but still valid.
        assert!(at(&gt, 15.0, 0.0) && at(&gt, 30.0, 3.0));
        assert!(!at(&gt, 20.0, 0.0) && !at(&gt, 30.0, 0.0) && !at(&gt, 45.0, 0.2));
        let (r, c) = bev::cell_of(30.0, 0.0).unwrap();
        assert!(gt.valid[[r, c]]);
        // The shadow's far part: the camera 1.65 m up sees over the 1.5 m-high roof (its
        // near edge 17.5 m away) down to the road only beyond 1.65 / 0.15 × 17.5 m ≈ 190 m.
        assert!(!at(&gt, 40.0, 0.0));
        // A crest: the road falling away beyond 25 m is hidden behind the top.
        let mut c = flat_scene();
        c.road.grade = 0.04;
        c.road.vertical_curvature = -0.004;
        let crest = c.bev_ground_truth();
        // Height along the road: 0.04 s − 0.002 s², the top at 10 m; from 1.65 m above the
        // start the sight line to 40 m (3.33 m below the sensor) passes under the ground at 25 m.
        assert!(at(&crest, 8.0, 0.0) && !at(&crest, 40.0, 0.0));
    }
}
