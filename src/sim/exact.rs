//! The exact mode: the layer FSM, the loop FSM, the padding-RAM loader, the scan with its
//! line-buffer window, the pipeline (a shift register of "an output word is in flight"
//! bits, `pass_latency` deep), the shadow-weight loader, the DDR4 read and the DDR4
//! write-back queue, all stepped one clock cycle at a time. Every cycle is charged to
//! exactly one category of the breakdown by the state the machines are in.

use super::{LayerRecord, PassRecord};
use crate::arch::{LayerPlan, Plan, RATE_FRAC_BITS};
use std::collections::VecDeque;

#[derive(Debug, Clone, Copy, PartialEq, Eq)]
enum LayerState {
    EnterLoad(u32),
    WaitBus,
    Load,
    EnterRun(u32),
    Run,
    WaitBusFinal,
    Finish(u32),
    Done,
}

#[derive(Debug, Clone, Copy, PartialEq, Eq)]
enum LoopState {
    Turnaround(u32),
    Wait,
    Scan,
    Drain,
}

#[derive(Debug, Clone, Copy, PartialEq, Eq)]
enum Loader {
    Writing,
    Latency(u32),
    Done,
}

#[derive(Debug, Clone, Copy, PartialEq, Eq)]
enum Reader {
    Latency(u32),
    /// Bytes moved so far, fixed point.
    Transfer(u128),
    /// The last read word's padding-RAM write.
    Tail,
    Done,
}

#[derive(Debug, Clone, Copy, PartialEq, Eq)]
enum Weights {
    Words(u64),
    Latency(u32),
    Ready,
}

impl Weights {
    fn step(&mut self, latency: u32) {
        *self = match *self {
            Weights::Words(n) if n > 1 => Weights::Words(n - 1),
            Weights::Words(_) if latency > 0 => Weights::Latency(latency),
            Weights::Words(_) => Weights::Ready,
            Weights::Latency(n) if n > 1 => Weights::Latency(n - 1),
            Weights::Latency(_) | Weights::Ready => Weights::Ready,
        }
    }
}

/// The DDR4 write-back queue: jobs (bytes, fixed point) served in order at the link rate.
struct Bus {
    jobs: VecDeque<u128>,
    moved: u128,
    rate: u128,
}

impl Bus {
    fn step(&mut self) {
        if let Some(&job) = self.jobs.front() {
            self.moved += self.rate;
            if self.moved >= job {
                self.jobs.pop_front();
                self.moved = 0;
            }
        }
    }
}

/// The pass the loop FSM is on.
#[derive(Debug, Clone, Copy)]
struct Pass {
    index: u32,
    ig: u32,
    last_ig: bool,
    maps: u64,
    units: u64,
    writes: bool,
    needs_buffer: bool,
    rec: PassRecord,
}

fn begin_pass(plan: &Plan, l: &LayerPlan, index: u32, start: u64) -> Pass {
    let og = index / l.in_groups;
    let ig = index % l.in_groups;
    let dram = plan.dram.as_ref();
    let writes = dram.is_some() && ig + 1 == l.in_groups;
    Pass {
        index,
        ig,
        last_ig: ig + 1 == l.in_groups,
        maps: plan.maps_in_group(l, og) as u64,
        units: plan.units_in_group(l, ig) as u64,
        writes,
        needs_buffer: dram.is_some_and(|d| !d.overlap || writes),
        rec: PassRecord {
            layer: l.index,
            pass: index,
            out_group: og,
            in_group: ig,
            start,
            ..PassRecord::default()
        },
    }
}

fn new_layer(l: &LayerPlan, start: u64) -> LayerRecord {
    LayerRecord {
        layer: l.index,
        passes: l.passes,
        start,
        ..LayerRecord::default()
    }
}

/// Steps the whole inference; per-pass records only when `want_passes`.
pub(super) fn run(plan: &Plan, want_passes: bool) -> (Vec<LayerRecord>, Vec<PassRecord>) {
    let s = plan.schedule;
    let g = plan.geometry;
    let valid_row = (g.kernel - 1) as u64;
    let look = s.lookahead_words;
    let scan_words = s.scan_words_per_row;
    let padded_rows = g.padded_rows as u64;
    let rows = g.rows as u64;
    let load_words = s.load_words_per_row;
    let lat = s.pass_latency;
    let mask: u128 = (1u128 << lat) - 1;
    let dram = plan.dram.as_ref();
    let cap = dram.map_or(usize::MAX, |d| d.staging_buffers as usize);
    let weight_words = s.weight_words;
    let weight_latency = s.weight_read_latency;
    let total_passes = plan.total_passes();
    let n_layers = plan.layers.len();

    let mut layers = Vec::with_capacity(n_layers);
    let mut passes = Vec::with_capacity(if want_passes {
        total_passes as usize
    } else {
        0
    });
    let mut bus = Bus {
        jobs: VecDeque::with_capacity(4),
        moved: 0,
        rate: dram.map_or(0, |d| d.bytes_per_cycle_q16 as u128),
    };
    let mut weights = Weights::Words(weight_words);
    let mut t: u64 = 0;
    let mut li = 0usize;
    let mut layer = &plan.layers[0];
    let mut cur = new_layer(layer, 0);
    let mut ls = LayerState::EnterLoad(s.enter_load_cycles);
    // Loader and reader of the load phase.
    let mut loader = Loader::Done;
    let (mut lg, mut lr, mut lw) = (0u32, 0u64, 0u64);
    let mut reader = Reader::Done;
    let mut read_bytes: u128 = 0;
    // Loop FSM and scan.
    let mut lp = LoopState::Wait;
    let mut pass = begin_pass(plan, layer, 0, 0);
    let mut global_pass = 0u64;
    let (mut si, mut sj) = (0u64, 0u64);
    let mut started = false;
    let mut pipe: u128 = 0;

    loop {
        // Zero-time transitions, decided on the state at the start of cycle t.
        let mut buffer_busy = false;
        loop {
            match ls {
                LayerState::EnterLoad(0) => ls = LayerState::WaitBus,
                LayerState::WaitBus if bus.jobs.is_empty() => {
                    ls = LayerState::Load;
                    loader = Loader::Writing;
                    (lg, lr, lw) = (0, 0, 0);
                    reader = match dram {
                        Some(d) => {
                            let bytes = layer.in_channels as u64 * d.map_bytes;
                            cur.accesses.ddr4_read_bytes += bytes;
                            read_bytes = (bytes as u128) << RATE_FRAC_BITS;
                            if d.read_latency > 0 {
                                Reader::Latency(d.read_latency)
                            } else {
                                Reader::Transfer(0)
                            }
                        }
                        None => Reader::Done,
                    };
                }
                LayerState::EnterRun(0) => {
                    ls = LayerState::Run;
                    pass = begin_pass(plan, layer, 0, t);
                    lp = LoopState::Turnaround(s.pass_turnaround);
                }
                LayerState::Run => match lp {
                    LoopState::Turnaround(0) => lp = LoopState::Wait,
                    LoopState::Wait => {
                        buffer_busy = pass.needs_buffer && bus.jobs.len() >= cap;
                        if !buffer_busy && weights == Weights::Ready {
                            lp = LoopState::Scan;
                            pass.rec.scan_start = t;
                            (si, sj) = (0, 0);
                            started = false;
                            // Swap: the shadow registers now load the next pass's weights.
                            if global_pass + 1 < total_passes {
                                weights = Weights::Words(weight_words);
                            }
                        }
                        break;
                    }
                    _ => break,
                },
                LayerState::WaitBusFinal if bus.jobs.is_empty() => {
                    ls = LayerState::Finish(s.finish_cycles)
                }
                LayerState::Finish(0) => ls = LayerState::Done,
                _ => break,
            }
        }
        if ls == LayerState::Done {
            break;
        }

        // Machines that run beside the FSMs.
        bus.step();
        weights.step(weight_latency);

        // The work of cycle t, charged to one category.
        let b = &mut cur.breakdown;
        match ls {
            LayerState::EnterLoad(ref mut n)
            | LayerState::EnterRun(ref mut n)
            | LayerState::Finish(ref mut n) => {
                b.layer_turnaround += 1;
                *n -= 1;
            }
            LayerState::WaitBus | LayerState::WaitBusFinal => b.stalls.ddr4_write += 1,
            LayerState::Load => {
                match loader {
                    Loader::Writing => {
                        if lg == 0 {
                            b.load += 1;
                        } else {
                            b.stalls.port_conflict += 1;
                        }
                        cur.accesses.pad_writes += plan.units_in_group(layer, lg) as u64;
                        lw += 1;
                        if lw == load_words {
                            lw = 0;
                            lr += 1;
                            if lr == rows {
                                lr = 0;
                                lg += 1;
                                if lg == layer.in_groups {
                                    loader = if s.copy_latency > 0 {
                                        Loader::Latency(s.copy_latency)
                                    } else {
                                        Loader::Done
                                    };
                                }
                            }
                        }
                    }
                    Loader::Latency(n) => {
                        b.load += 1;
                        loader = if n > 1 {
                            Loader::Latency(n - 1)
                        } else {
                            Loader::Done
                        };
                    }
                    Loader::Done => b.stalls.ddr4_read += 1,
                }
                reader = match reader {
                    Reader::Latency(n) if n > 1 => Reader::Latency(n - 1),
                    Reader::Latency(_) => Reader::Transfer(0),
                    Reader::Transfer(m) if m + bus.rate >= read_bytes => Reader::Tail,
                    Reader::Transfer(m) => Reader::Transfer(m + bus.rate),
                    Reader::Tail | Reader::Done => Reader::Done,
                };
                if loader == Loader::Done && reader == Reader::Done {
                    ls = LayerState::EnterRun(s.enter_run_cycles);
                }
            }
            LayerState::Run => {
                let p = &mut pass.rec;
                let a = &mut cur.accesses;
                match lp {
                    LoopState::Turnaround(ref mut n) => {
                        p.turnaround += 1;
                        *n -= 1;
                    }
                    LoopState::Wait => {
                        if buffer_busy {
                            p.stalls.ddr4_write += 1;
                        } else {
                            p.stalls.weight_load += 1;
                        }
                    }
                    LoopState::Scan | LoopState::Drain => {
                        let mut produce = false;
                        if lp == LoopState::Scan {
                            // The window is valid once K−1 lines sit in the line buffer and
                            // the lookahead words of this line have been read.
                            produce = si >= valid_row && sj >= look;
                            if produce {
                                p.stream += 1;
                                started = true;
                                if pass.ig > 0 {
                                    a.psum_reads += pass.maps;
                                }
                            } else if started {
                                p.edge += 1;
                            } else {
                                p.fill += 1;
                            }
                            a.pad_reads += pass.units;
                            sj += 1;
                            if sj == scan_words {
                                sj = 0;
                                si += 1;
                                if si == padded_rows {
                                    lp = LoopState::Drain;
                                }
                            }
                        } else {
                            p.drain += 1;
                        }
                        pipe = (pipe << 1) | produce as u128;
                        if (pipe >> lat) & 1 == 1 {
                            if pass.last_ig {
                                a.out_writes += pass.maps;
                            } else {
                                a.psum_writes += pass.maps;
                            }
                        }
                        pipe &= mask;
                        if lp == LoopState::Drain && pipe == 0 {
                            // The pass's last write lands in this cycle.
                            p.end = t + 1;
                            if let (true, Some(d)) = (pass.writes, dram) {
                                let bytes = pass.maps * d.map_bytes;
                                p.ddr4_write_bytes = bytes;
                                a.ddr4_write_bytes += bytes;
                                bus.jobs.push_back((bytes as u128) << RATE_FRAC_BITS);
                            }
                            let rec = pass.rec;
                            super::add_pass(&mut cur, &rec);
                            if want_passes {
                                passes.push(rec);
                            }
                            global_pass += 1;
                            if pass.index + 1 < layer.passes {
                                pass = begin_pass(plan, layer, pass.index + 1, t + 1);
                                lp = LoopState::Turnaround(s.pass_turnaround);
                            } else if li + 1 < n_layers {
                                cur.end = t + 1;
                                layers.push(cur);
                                li += 1;
                                layer = &plan.layers[li];
                                cur = new_layer(layer, t + 1);
                                ls = LayerState::EnterLoad(s.enter_load_cycles);
                            } else {
                                ls = LayerState::WaitBusFinal;
                            }
                        }
                    }
                }
            }
            LayerState::Done => unreachable!("the loop ends on Done"),
        }
        t += 1;
    }
    cur.end = t;
    layers.push(cur);
    (layers, passes)
}
