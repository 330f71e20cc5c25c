//! Laws of the LiDAR pipeline, checked on random inputs.

use ndarray::Array2;
use proptest::prelude::*;
use roadseg_dse::lidar::bev::BevMask;
use roadseg_dse::lidar::kitti::{reindex, Point};
use roadseg_dse::lidar::metrics::{evaluate, Sample};
use roadseg_dse::lidar::projection::{self, project, ProjectionConfig, NO_POINT};

fn point_strategy() -> impl Strategy<Value = (f32, f32, f32)> {
    // Azimuth within ±60°, elevation −26…+3°, range 2…60 m: inside and around the window.
    (-60.0f32..60.0, -26.0f32..3.0, 2.0f32..60.0)
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(48))]

    #[test]
    fn projection_keeps_lowest_and_highest_point_of_each_cell(
        raw in prop::collection::vec(point_strategy(), 1..1500),
        coarse in any::<bool>(),
    ) {
        // Coarse columns crowd many points into a cell; heights are quantized to force ties.
        let cfg = ProjectionConfig {
            resolution_deg: if coarse { 4.0 } else { 0.4 },
            cols: if coarse { 25 } else { 256 },
            ..ProjectionConfig::by_elevation()
        };
        let mut pts: Vec<Point> = raw
            .iter()
            .map(|&(az, el, r)| {
                let (a, e) = (az.to_radians(), el.to_radians());
                let z = ((r * e.sin()) * 4.0).round() / 4.0;
                Point::new(r * e.cos() * a.cos(), r * e.cos() * a.sin(), z, r / 60.0)
            })
            .collect();
        reindex(&mut pts);
        let p = project(&pts, &cfg);
        let rings = projection::rings_by_elevation(&pts, &cfg.elevations_deg);
        // Brute force: the first point with the minimum z and the first with the maximum.
        let mut lo = Array2::from_elem((cfg.rows, cfg.cols), NO_POINT);
        let mut hi = Array2::from_elem((cfg.rows, cfg.cols), NO_POINT);
        let mut n = 0usize;
        for (k, q) in pts.iter().enumerate() {
            let r = rings.ring[k];
            let az = projection::azimuth_deg(q);
            let (Some(j), true) = (cfg.column_of(az), r >= 0) else { continue };
            let i = r as usize;
            n += 1;
            if lo[[i, j]] == NO_POINT || q.z < pts[lo[[i, j]] as usize].z { lo[[i, j]] = k as u32; }
            if hi[[i, j]] == NO_POINT || q.z > pts[hi[[i, j]] as usize].z { hi[[i, j]] = k as u32; }
        }
        prop_assert_eq!(p.points_in_window, n);
        prop_assert_eq!(&p.low, &lo);
        prop_assert_eq!(&p.high, &hi);
        for ((i, j), &l) in lo.indexed_iter() {
            prop_assert_eq!(p.mask[[i, j]], l != NO_POINT);
            if l != NO_POINT {
                let (a, b) = (&pts[l as usize], &pts[hi[[i, j]] as usize]);
                prop_assert_eq!(p.channels[[2, i, j]], a.z);
                prop_assert_eq!(p.channels[[9, i, j]], b.z);
                prop_assert_eq!(p.channels[[0, i, j]], a.x);
                prop_assert_eq!(p.channels[[13, i, j]], b.intensity);
                prop_assert!(p.channels[[2, i, j]] <= p.channels[[9, i, j]]);
            } else {
                for c in 0..14 { prop_assert_eq!(p.channels[[c, i, j]], 0.0); }
            }
        }
    }

    #[test]
    fn metrics_do_not_depend_on_image_order(
        imgs in prop::collection::vec(prop::collection::vec((0u8..=255, any::<bool>(), prop::bool::weighted(0.9)), 12), 1..6),
        rot in 0usize..6,
    ) {
        let mk = |v: &Vec<(u8, bool, bool)>| {
            let prob = Array2::from_shape_vec((3, 4), v.iter().map(|t| t.0 as f32 / 255.0).collect()).unwrap();
            let road = Array2::from_shape_vec((3, 4), v.iter().map(|t| t.1).collect()).unwrap();
            let valid = Array2::from_shape_vec((3, 4), v.iter().map(|t| t.2).collect()).unwrap();
            Sample::new(prob, BevMask { road, valid })
        };
        let mut s: Vec<Sample> = imgs.iter().map(mk).collect();
        let a = evaluate(&s);
        let r = rot % s.len();
        s.rotate_left(r);
        s.reverse();
        let b = evaluate(&s);
        match (a, b) {
            (Ok(a), Ok(b)) => prop_assert_eq!(a, b),
            (Err(_), Err(_)) => {}
            (a, b) => prop_assert!(false, "{:?} vs {:?}", a, b),
        }
    }

    #[test]
    fn a_perfect_prediction_scores_one(
        imgs in prop::collection::vec(prop::collection::vec(any::<bool>(), 20), 1..5),
    ) {
        prop_assume!(imgs.iter().flatten().any(|&r| r));
        let s: Vec<Sample> = imgs
            .iter()
            .map(|v| {
                let road = Array2::from_shape_vec((4, 5), v.clone()).unwrap();
                let prob = road.mapv(|r| if r { 1.0f32 } else { 0.0 });
                Sample::new(prob, BevMask { valid: road.mapv(|_| true), road })
            })
            .collect();
        let m = evaluate(&s).unwrap();
        prop_assert!((m.max_f - 1.0).abs() < 1e-9, "MaxF {}", m.max_f);
        prop_assert!((m.ap - 1.0).abs() < 1e-9, "AP {}", m.ap);
        prop_assert_eq!(m.fp + m.fn_, 0);
    }
}
