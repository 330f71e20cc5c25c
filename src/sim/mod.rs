//! Timing of a plan. This file holds the shared `Timing` record and the closed-form
//! first estimate (Σ passes × padded pixels / pixels_per_cycle at the clock); the cycle
//! simulator builds on it.

use crate::arch::Plan;
use serde::Serialize;

/// How a timing was obtained.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize)]
#[serde(rename_all = "snake_case")]
pub enum Mode {
    /// Σ passes × padded pixels / pixels_per_cycle: streaming only, no fill or control.
    ClosedForm,
}

impl Mode {
    pub fn name(self) -> &'static str {
        match self {
            Mode::ClosedForm => "closed_form",
        }
    }
}

/// Latency of one inference (one scan).
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct Timing {
    pub cycles: u64,
    pub latency_ms: f64,
    pub fps: f64,
    pub clock_mhz: f64,
    /// Useful MACs / (multipliers × cycles).
    pub dsp_efficiency: f64,
    pub mode: Mode,
}

impl Timing {
    /// Builds the derived figures from a cycle count.
    pub fn from_cycles(plan: &Plan, cycles: u64, mode: Mode) -> Timing {
        let latency_ms = cycles as f64 / (plan.clock_mhz * 1e3);
        let mult = plan.engine.mult.count as f64;
        Timing {
            cycles,
            latency_ms,
            fps: if latency_ms > 0.0 {
                1e3 / latency_ms
            } else {
                0.0
            },
            clock_mhz: plan.clock_mhz,
            dsp_efficiency: if cycles > 0 {
                plan.total_macs() as f64 / (mult * cycles as f64)
            } else {
                0.0
            },
            mode,
        }
    }
}

/// The closed-form latency: every pass streams the padded image at pixels_per_cycle.
pub fn closed_form(plan: &Plan) -> Timing {
    let cycles = plan.total_passes() * plan.stream_cycles_per_pass();
    Timing::from_cycles(plan, cycles, Mode::ClosedForm)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::config::DesignPoint;

    #[test]
    fn paper_closed_form() {
        let t = closed_form(&Plan::new(&DesignPoint::paper()));
        assert_eq!(t.cycles, 321 * 68 * 260);
        assert!((t.latency_ms - 321.0 * 68.0 * 260.0 / 350e3).abs() < 1e-9);
        assert!(t.dsp_efficiency > 0.0 && t.dsp_efficiency <= 1.0);
    }
}
