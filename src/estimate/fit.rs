//! Does a design fit its part? Every resource against its budget, and the clock against
//! the speed grade's DSP48, block-RAM and URAM maximum frequencies.

use crate::config::BudgetPct;
use crate::device::{Part, SpeedGrade};
use crate::resources::{Kind, Resources};
use serde::Serialize;

/// One exceeded limit.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Violation {
    /// A resource key (`lut`, `ff`, `dsp`, `bram36`, `uram`) or `clock_mhz`.
    pub resource: String,
    pub used: f64,
    pub limit: f64,
    /// What sets the limit (budget percentage of the part, or a primitive's fmax).
    pub reason: String,
}

impl Violation {
    /// How far over the limit, in percent of the limit.
    pub fn over_pct(&self) -> f64 {
        if self.limit > 0.0 {
            (self.used / self.limit - 1.0) * 100.0
        } else {
            f64::INFINITY
        }
    }
}

/// The verdict for one design on one part.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Fit {
    pub capacity: Resources,
    /// Capacity × budget: the largest amount allowed.
    pub limits: Resources,
    pub utilization: Resources,
    pub fits: bool,
    pub violations: Vec<Violation>,
}

/// Checks used resources and the clock against a part, speed grade and budget.
pub fn check_fit(
    used: &Resources,
    part: &Part,
    grade: &SpeedGrade,
    budget: &BudgetPct,
    clock_mhz: f64,
) -> Fit {
    let capacity = part.capacity();
    let pct = budget.pct();
    let limits = budget.limits(&capacity);
    let mut violations = Vec::new();
    for k in Kind::ALL {
        let (u, l) = (used.get(k), limits.get(k));
        if u > l + 1e-9 {
            violations.push(Violation {
                resource: k.key().into(),
                used: u,
                limit: l,
                reason: if pct.get(k) < 100.0 {
                    format!(
                        "{} % budget of {} {}",
                        pct.get(k),
                        capacity.get(k),
                        part.name
                    )
                } else {
                    format!("capacity of {}", part.name)
                },
            });
        }
    }
    let mut clock = |limit: f64, what: &str| {
        if clock_mhz > limit {
            violations.push(Violation {
                resource: "clock_mhz".into(),
                used: clock_mhz,
                limit,
                reason: format!("{what} fmax at speed grade {}", grade.grade),
            });
        }
    };
    if used.dsp > 0.0 {
        clock(grade.dsp_fmax_mhz, part.family.dsp_name());
    }
    if used.bram36 > 0.0 {
        clock(grade.bram_fmax_mhz, "block RAM");
    }
    if used.uram > 0.0 {
        if let Some(f) = grade.uram_fmax_mhz {
            clock(f, "URAM288");
        }
    }
    Fit {
        capacity,
        limits,
        utilization: used.utilization(&capacity),
        fits: violations.is_empty(),
        violations,
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::device::lookup;

    fn used(dsp: f64, bram: f64) -> Resources {
        Resources {
            lut: 1000.0,
            ff: 1000.0,
            dsp,
            bram36: bram,
            uram: 0.0,
        }
    }

    #[test]
    fn within_capacity_fits() {
        let p = lookup("xcku115").unwrap();
        let f = check_fit(
            &used(4480.0, 1513.0),
            p,
            p.grade("-2").unwrap(),
            &BudgetPct::default(),
            350.0,
        );
        assert!(f.fits, "{:?}", f.violations);
        assert!((f.utilization.bram36 - 0.7005).abs() < 1e-4);
    }

    #[test]
    fn budget_and_capacity_violations() {
        let p = lookup("xcku115").unwrap();
        let b = BudgetPct {
            dsp: 50.0,
            ..BudgetPct::default()
        };
        let f = check_fit(&used(4480.0, 3000.0), p, p.grade("-2").unwrap(), &b, 350.0);
        assert!(!f.fits);
        let names: Vec<_> = f.violations.iter().map(|v| v.resource.as_str()).collect();
        assert_eq!(names, vec!["dsp", "bram36"]);
        assert_eq!(f.violations[0].limit, 2760.0);
        assert!((f.violations[1].over_pct() - (3000.0 / 2160.0 - 1.0) * 100.0).abs() < 1e-9);
    }

    #[test]
    fn clock_above_fmax_is_a_violation() {
        let p = lookup("xcku115").unwrap();
        let g = p.grade("-1").unwrap();
        let f = check_fit(&used(10.0, 10.0), p, g, &BudgetPct::default(), 600.0);
        let clocks: Vec<_> = f
            .violations
            .iter()
            .filter(|v| v.resource == "clock_mhz")
            .collect();
        assert_eq!(
            clocks.len(),
            2,
            "DSP and BRAM both slower than 600 MHz at -1"
        );
    }
}
