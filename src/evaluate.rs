//! One design point judged end to end: its plan, resources, fit on the target and timing.

use crate::arch::Plan;
use crate::config::DesignPoint;
use crate::device::Part;
use crate::error::{Error, Result};
use crate::estimate::{self, check_fit, Estimate, Fit};
use crate::sim::{self, Timing};

/// Everything the tool computes for a design point without running the network.
#[derive(Debug, Clone)]
pub struct Evaluation {
    pub plan: Plan,
    pub part: Part,
    pub speed_grade: String,
    pub estimate: Estimate,
    pub fit: Fit,
    pub timing: Timing,
}

/// Evaluates a validated design point, on `part` when given (e.g. `--part`) or on its target.
pub fn evaluate(dp: &DesignPoint, part: Option<Part>) -> Result<Evaluation> {
    let part = match part {
        Some(p) => p,
        None => dp.target.part().map_err(Error::Invalid)?,
    };
    let grade = part
        .grade(&dp.target.speed_grade)
        .or_else(|| part.speed_grades.first())
        .cloned()
        .ok_or_else(|| Error::Invalid(format!("part {} lists no speed grades", part.name)))?;
    let plan = Plan::new(dp);
    let estimate = estimate::estimate(&plan, &part);
    let fit = check_fit(
        &estimate.total,
        &part,
        &grade,
        &dp.target.budget_pct,
        plan.clock_mhz,
    );
    // A plan that cannot run (no DDR4 bandwidth) is an error here, with its reason.
    let timing = sim::fast_timing(&plan)?;
    Ok(Evaluation {
        plan,
        part,
        speed_grade: grade.grade,
        estimate,
        fit,
        timing,
    })
}

/// The timing model every evaluation uses (the sweep's too): the simulator's fast mode
/// (cycle-exact closed form). A plan that cannot run (a DDR4 link slower than 1/65536 byte
/// per cycle) gets infinite latency and 0 fps, so any latency or fps constraint rejects it.
pub fn timing(plan: &Plan) -> Timing {
    sim::fast_timing(plan).unwrap_or(Timing {
        cycles: u64::MAX,
        latency_ms: f64::INFINITY,
        fps: 0.0,
        clock_mhz: plan.clock_mhz,
        dsp_efficiency: 0.0,
        mode: sim::Mode::Fast,
    })
}
