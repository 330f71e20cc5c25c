//! The cycle simulator of the engine's schedule, reading only the `arch::Plan`.
//!
//! Timeline of one inference: for every layer the layer FSM enters its load state, waits
//! until no DDR4 write-back is outstanding (DDR4 mode), writes the layer input into the
//! zero-padding RAMs (the host's scan for layer 1, the previous layer's maps after; only
//! real pixels, the zeros are pre-stored), enters the run state; the loop FSM then runs
//! one pass per (output group, input group), output-group-major. A pass is: turnaround,
//! a wait for the shadow weights or a free staging buffer, the scan of the padded image
//! (fill, stream, row-wrap edge), the pipeline drain. `exact` steps these state machines
//! cycle by cycle (the reference); `fast` computes the same counts in closed form.

mod exact;
mod fast;
pub mod trace;

use crate::arch::Plan;
use crate::error::{Error, Result};
use serde::Serialize;

/// How a timing was obtained.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize)]
#[serde(rename_all = "snake_case")]
pub enum Mode {
    /// The state machines stepped cycle by cycle (the reference).
    Exact,
    /// The same counts in closed form, per layer (per pass for a saturated DDR4 link).
    Fast,
}

impl Mode {
    pub fn name(self) -> &'static str {
        match self {
            Mode::Exact => "exact",
            Mode::Fast => "fast",
        }
    }

    /// What the mode computes, for reports.
    pub fn describe(self) -> &'static str {
        match self {
            Mode::Exact => "exact: FSMs stepped cycle by cycle",
            Mode::Fast => "fast: closed-form schedule (agrees with exact to the cycle)",
        }
    }
}

/// Cycles the engine waits, by cause.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize)]
pub struct Stalls {
    /// A pass waits for its shadow weights (a pass shorter than the weight load).
    pub weight_load: u64,
    /// Input channels that share a padding RAM's single write port load one after another.
    pub port_conflict: u64,
    /// A load phase waits for DDR4 read data beyond its on-chip writes.
    pub ddr4_read: u64,
    /// The engine waits for a DDR4 write-back (staging buffer busy, or write-before-read
    /// at a layer boundary).
    pub ddr4_write: u64,
}

impl Stalls {
    /// The causes in report order, as JSON keys.
    pub const CAUSES: [&'static str; 4] =
        ["weight_load", "port_conflict", "ddr4_read", "ddr4_write"];

    pub fn total(&self) -> u64 {
        self.weight_load + self.port_conflict + self.ddr4_read + self.ddr4_write
    }

    /// The value of a cause by its key.
    pub fn get(&self, cause: &str) -> u64 {
        match cause {
            "weight_load" => self.weight_load,
            "port_conflict" => self.port_conflict,
            "ddr4_read" => self.ddr4_read,
            "ddr4_write" => self.ddr4_write,
            _ => 0,
        }
    }

    pub fn add(&mut self, o: &Stalls) {
        self.add_scaled(o, 1);
    }

    /// Adds `k` times `o`.
    pub fn add_scaled(&mut self, o: &Stalls, k: u64) {
        self.weight_load += k * o.weight_load;
        self.port_conflict += k * o.port_conflict;
        self.ddr4_read += k * o.ddr4_read;
        self.ddr4_write += k * o.ddr4_write;
    }
}

/// Where every cycle goes. The fields add up to the total.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize)]
pub struct Breakdown {
    /// Scan cycles before a pass's first valid window: (K−1) lines + lookahead words.
    pub fill: u64,
    /// Scan cycles that complete an output word.
    pub stream: u64,
    /// Scan cycles after the fill that complete nothing (the row wrap of the window).
    pub edge: u64,
    /// Cycles after a pass's last read until its last write (the pipeline latency).
    pub drain: u64,
    /// Loop-FSM control cycles between passes.
    pub pass_turnaround: u64,
    /// Padding-RAM writes of a layer's input (one channel per unit) and the copy latency.
    pub load: u64,
    /// Layer-FSM control cycles (enter load, enter run, finish).
    pub layer_turnaround: u64,
    pub stalls: Stalls,
}

impl Breakdown {
    /// The categories other than stalls, in report order, as JSON keys.
    pub const PHASES: [&'static str; 7] = [
        "stream",
        "fill",
        "edge",
        "drain",
        "pass_turnaround",
        "load",
        "layer_turnaround",
    ];

    pub fn get(&self, phase: &str) -> u64 {
        match phase {
            "stream" => self.stream,
            "fill" => self.fill,
            "edge" => self.edge,
            "drain" => self.drain,
            "pass_turnaround" => self.pass_turnaround,
            "load" => self.load,
            "layer_turnaround" => self.layer_turnaround,
            _ => self.stalls.get(phase),
        }
    }

    pub fn total(&self) -> u64 {
        self.fill
            + self.stream
            + self.edge
            + self.drain
            + self.pass_turnaround
            + self.load
            + self.layer_turnaround
            + self.stalls.total()
    }

    pub fn add(&mut self, o: &Breakdown) {
        self.add_scaled(o, 1);
    }

    /// Adds `k` times `o`.
    pub fn add_scaled(&mut self, o: &Breakdown, k: u64) {
        self.fill += k * o.fill;
        self.stream += k * o.stream;
        self.edge += k * o.edge;
        self.drain += k * o.drain;
        self.pass_turnaround += k * o.pass_turnaround;
        self.load += k * o.load;
        self.layer_turnaround += k * o.layer_turnaround;
        self.stalls.add_scaled(&o.stalls, k);
    }
}

/// Memory traffic: words per instance summed over instances, and DDR4 bytes.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize)]
pub struct Accesses {
    /// Padding-RAM words written by loads (real pixels only).
    pub pad_writes: u64,
    /// Padding-RAM words read by scans (units holding a channel of the group).
    pub pad_reads: u64,
    /// Output words written to the feature maps (or the DDR4 staging buffers).
    pub out_writes: u64,
    /// Partial-sum words read (passes after a layer's first input group).
    pub psum_reads: u64,
    /// Partial-sum words written (passes before a layer's last input group).
    pub psum_writes: u64,
    pub ddr4_read_bytes: u64,
    pub ddr4_write_bytes: u64,
}

impl Accesses {
    pub fn add(&mut self, o: &Accesses) {
        self.add_scaled(o, 1);
    }

    /// Adds `k` times `o`.
    pub fn add_scaled(&mut self, o: &Accesses, k: u64) {
        self.pad_writes += k * o.pad_writes;
        self.pad_reads += k * o.pad_reads;
        self.out_writes += k * o.out_writes;
        self.psum_reads += k * o.psum_reads;
        self.psum_writes += k * o.psum_writes;
        self.ddr4_read_bytes += k * o.ddr4_read_bytes;
        self.ddr4_write_bytes += k * o.ddr4_write_bytes;
    }
}

/// One pass of the engine. Times are cycles from the start of the inference.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize)]
pub struct PassRecord {
    /// 1-based layer.
    pub layer: u32,
    /// 0-based pass within the layer (out_group × in_groups + in_group).
    pub pass: u32,
    pub out_group: u32,
    pub in_group: u32,
    /// First turnaround cycle.
    pub start: u64,
    /// First scan cycle (the weight swap).
    pub scan_start: u64,
    /// First cycle after the pass's last write.
    pub end: u64,
    pub turnaround: u64,
    pub fill: u64,
    pub stream: u64,
    pub edge: u64,
    pub drain: u64,
    /// Pass-level stalls (weight_load, ddr4_write).
    pub stalls: Stalls,
    /// Bytes this pass writes back to DDR4.
    pub ddr4_write_bytes: u64,
}

impl PassRecord {
    pub fn cycles(&self) -> u64 {
        self.end - self.start
    }
}

/// One layer: its load, its passes and (for the last) the finish.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize)]
pub struct LayerRecord {
    pub layer: u32,
    pub passes: u32,
    pub start: u64,
    pub end: u64,
    /// Cycles of its passes (turnaround to last write), summed.
    pub pass_cycles: u64,
    /// The shortest and the longest of its passes.
    pub min_pass_cycles: u64,
    pub max_pass_cycles: u64,
    pub breakdown: Breakdown,
    pub accesses: Accesses,
}

impl LayerRecord {
    pub fn cycles(&self) -> u64 {
        self.end - self.start
    }

    /// Mean cycles of one pass.
    pub fn mean_pass_cycles(&self) -> f64 {
        self.pass_cycles as f64 / self.passes.max(1) as f64
    }
}

/// The counts of one inference, without per-layer detail (no allocation).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize)]
pub struct Summary {
    pub cycles: u64,
    pub passes: u64,
    pub breakdown: Breakdown,
    pub accesses: Accesses,
}

impl Summary {
    fn add_layer(&mut self, l: &LayerRecord) {
        self.cycles = l.end;
        self.passes += l.passes as u64;
        self.breakdown.add(&l.breakdown);
        self.accesses.add(&l.accesses);
    }
}

/// A simulation with per-layer records and (when asked) per-pass records.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct SimResult {
    pub mode: Mode,
    pub summary: Summary,
    pub layers: Vec<LayerRecord>,
    /// Empty unless passes were asked for.
    pub passes: Vec<PassRecord>,
}

/// Adds a pass's cycles to its layer's breakdown (shared by both modes).
fn add_pass(r: &mut LayerRecord, p: &PassRecord) {
    let c = p.cycles();
    if r.pass_cycles == 0 {
        r.min_pass_cycles = c;
    }
    r.pass_cycles += c;
    r.min_pass_cycles = r.min_pass_cycles.min(c);
    r.max_pass_cycles = r.max_pass_cycles.max(c);
    let b = &mut r.breakdown;
    b.pass_turnaround += p.turnaround;
    b.fill += p.fill;
    b.stream += p.stream;
    b.edge += p.edge;
    b.drain += p.drain;
    b.stalls.add(&p.stalls);
}

/// Checks that a plan can run: a positive clock, and DDR4 bandwidth when maps are off chip.
pub fn check(plan: &Plan) -> Result<()> {
    if !(plan.clock_mhz.is_finite() && plan.clock_mhz > 0.0) {
        return Err(Error::Invalid(format!(
            "the plan cannot run: clock is {} MHz (it must be above 0)",
            plan.clock_mhz
        )));
    }
    if plan.layers.is_empty() {
        return Err(Error::Invalid(
            "the plan cannot run: it has no layers".into(),
        ));
    }
    if plan.schedule.pass_latency >= 127 {
        return Err(Error::Invalid(format!(
            "the plan's pipeline is {} stages deep; the simulator models at most 126",
            plan.schedule.pass_latency
        )));
    }
    if let Some(d) = &plan.dram {
        if d.bytes_per_cycle_q16 == 0 {
            return Err(Error::Invalid(format!(
                "the plan cannot run: feature maps are in DDR4 but the link sustains {:e} GB/s \
                 (accelerator.ddr4: channels × channel_gbps × burst_efficiency), under 1/65536 \
                 byte per cycle at {} MHz",
                d.sustained_gbps, plan.clock_mhz
            )));
        }
    }
    Ok(())
}

/// The fast mode's counts of one inference: closed form per layer, no allocation.
/// The hot path of a sweep.
pub fn fast(plan: &Plan) -> Result<Summary> {
    check(plan)?;
    Ok(fast::summary(plan))
}

/// Simulates a plan in `mode`; per-pass records only when `passes` is true.
pub fn simulate(plan: &Plan, mode: Mode, passes: bool) -> Result<SimResult> {
    check(plan)?;
    let (layers, pass_records) = match mode {
        Mode::Fast => {
            let layers = fast::layers(plan);
            let p = if passes {
                fast::passes(plan)
            } else {
                Vec::new()
            };
            (layers, p)
        }
        Mode::Exact => exact::run(plan, passes),
    };
    let mut summary = Summary::default();
    for l in &layers {
        summary.add_layer(l);
    }
    Ok(SimResult {
        mode,
        summary,
        layers,
        passes: pass_records,
    })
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

    /// Achieved GOP/s counting one MAC as two operations (a multiply and an add).
    pub fn gops(&self, plan: &Plan) -> f64 {
        if self.latency_ms > 0.0 {
            2.0 * plan.total_macs() as f64 / (self.latency_ms * 1e-3) / 1e9
        } else {
            0.0
        }
    }
}

/// The fast mode's timing of a plan (what `estimate`, `fit` and a sweep report).
pub fn fast_timing(plan: &Plan) -> Result<Timing> {
    let s = fast(plan)?;
    Ok(Timing::from_cycles(plan, s.cycles, Mode::Fast))
}

#[cfg(test)]
mod tests;
