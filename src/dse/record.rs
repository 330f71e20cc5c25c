//! One evaluated sweep point: its index in the space, resources, utilization, timing and
//! feasibility — small and copyable, so millions stream through without allocation.

use super::pareto::{Key, MAX_OBJECTIVES};
use super::spec::{Constraints, Metric, Objective, SweepSpec};
use crate::arch::Plan;
use crate::config::{DesignPoint, Invalid};
use crate::estimate::{self, check_fit};
use crate::resources::{Kind, Resources};

/// Violation flags (one bit per resource, one for the clock, one per constraint).
pub mod flag {
    pub const CLOCK: u16 = 1 << 5;
    pub const LATENCY: u16 = 1 << 6;
    pub const FPS: u16 = 1 << 7;
    pub const MAX_F: u16 = 1 << 8;
    pub const AGREEMENT: u16 = 1 << 9;
}

/// The figures of one design point.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Record {
    /// Position in the sweep's cartesian product.
    pub index: u64,
    pub resources: Resources,
    pub utilization: Resources,
    pub cycles: u64,
    pub latency_ms: f64,
    pub fps: f64,
    /// Achieved giga-operations per second (1 MAC = 2 operations).
    pub gops: f64,
    pub dsp_efficiency: f64,
    /// Within every resource budget and the clock limits of the part.
    pub fits: bool,
    /// Within the sweep's latency, throughput and accuracy constraints.
    pub meets_constraints: bool,
    /// BEV MaxF of the fixed-point datapath, and its class agreement with the float
    /// reference (NaN when the sweep does not validate).
    pub max_f: f64,
    pub agreement: f64,
    /// Bits of `flag` and `1 << Kind as usize` for each violated limit.
    pub violations: u16,
}

impl Record {
    pub fn feasible(&self) -> bool {
        self.fits && self.meets_constraints
    }

    pub fn metric(&self, m: Metric) -> f64 {
        match m {
            Metric::LatencyMs => self.latency_ms,
            Metric::Fps => self.fps,
            Metric::Cycles => self.cycles as f64,
            Metric::Lut => self.resources.lut,
            Metric::Ff => self.resources.ff,
            Metric::Dsp => self.resources.dsp,
            Metric::Bram36 => self.resources.bram36,
            Metric::Uram => self.resources.uram,
            Metric::MaxF => self.max_f,
            Metric::Agreement => self.agreement,
        }
    }

    /// The objective vector, smaller is better in each coordinate.
    pub fn key(&self, objectives: &[Objective]) -> Key {
        let mut k = [0.0; MAX_OBJECTIVES];
        for (slot, o) in k.iter_mut().zip(objectives) {
            let v = self.metric(o.metric);
            *slot = if o.maximize { -v } else { v };
        }
        k
    }

    /// The violated limits, e.g. "dsp;bram36;clock_mhz".
    pub fn violation_list(&self) -> String {
        let mut v: Vec<&str> = Kind::ALL
            .iter()
            .enumerate()
            .filter(|(i, _)| self.violations & (1 << i) != 0)
            .map(|(_, k)| k.key())
            .collect();
        for (bit, name) in [
            (flag::CLOCK, "clock_mhz"),
            (flag::LATENCY, "max_latency_ms"),
            (flag::FPS, "min_fps"),
            (flag::MAX_F, "min_max_f"),
            (flag::AGREEMENT, "min_agreement"),
        ] {
            if self.violations & bit != 0 {
                v.push(name);
            }
        }
        v.join(";")
    }
}

/// The design point at `index` of the sweep: the base with every axis set.
pub fn point_at(spec: &SweepSpec, index: u64) -> DesignPoint {
    let mut dp = spec.base.clone();
    for (axis, vi) in spec.axes.iter().zip(super::space::decode(spec, index)) {
        axis.param.apply(&mut dp, &axis.values[vi]);
    }
    dp
}

/// Evaluates one point; `Err` is the validation failure that makes it invalid.
pub fn evaluate(spec: &SweepSpec, index: u64) -> Result<Record, Invalid> {
    let dp = point_at(spec, index);
    dp.validate()?;
    Ok(evaluate_point(&dp, index, &spec.constraints))
}

/// Evaluates a validated design point.
pub fn evaluate_point(dp: &DesignPoint, index: u64, c: &Constraints) -> Record {
    let part = dp.target.part_ref().expect("validated: the part exists");
    let grade = part
        .grade(&dp.target.speed_grade)
        .expect("validated: the grade exists");
    let plan = Plan::new(dp);
    let est = estimate::estimate(&plan, part);
    let fit = check_fit(
        &est.total,
        part,
        grade,
        &dp.target.budget_pct,
        plan.clock_mhz,
    );
    let t = crate::evaluate::timing(&plan);
    let mut violations = 0u16;
    for v in &fit.violations {
        violations |= match Kind::parse(&v.resource) {
            Some(k) => 1 << (k as usize),
            None => flag::CLOCK,
        };
    }
    if c.max_latency_ms.is_some_and(|m| t.latency_ms > m) {
        violations |= flag::LATENCY;
    }
    if c.min_fps.is_some_and(|m| t.fps < m) {
        violations |= flag::FPS;
    }
    Record {
        index,
        resources: est.total,
        utilization: fit.utilization,
        cycles: t.cycles,
        latency_ms: t.latency_ms,
        fps: t.fps,
        gops: 2.0 * plan.total_macs() as f64 / (t.latency_ms * 1e-3) / 1e9,
        dsp_efficiency: t.dsp_efficiency,
        fits: fit.fits,
        meets_constraints: violations & (flag::LATENCY | flag::FPS) == 0,
        max_f: f64::NAN,
        agreement: f64::NAN,
        violations,
    }
}

impl Record {
    /// Adds the accuracy of the point's arithmetic and checks the accuracy constraints.
    pub fn set_accuracy(&mut self, a: &super::accuracy::Accuracy, c: &Constraints) {
        self.max_f = a.max_f_fixed;
        self.agreement = a.agreement;
        // A MaxF that could not be measured (no ground truth) fails a MaxF constraint.
        if c.min_max_f
            .is_some_and(|m| a.max_f_fixed.is_nan() || a.max_f_fixed < m)
        {
            self.violations |= flag::MAX_F;
        }
        if c.min_agreement.is_some_and(|m| a.agreement < m) {
            self.violations |= flag::AGREEMENT;
        }
        self.meets_constraints =
            self.violations & (flag::LATENCY | flag::FPS | flag::MAX_F | flag::AGREEMENT) == 0;
    }
}
