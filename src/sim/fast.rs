//! The fast mode: the schedule in closed form. A layer costs O(1): its load phase is a
//! max of the on-chip writes and the DDR4 read, and its passes repeat with one constant
//! gap (a larger one after a write-back when DDR4 transfers do not overlap compute).
//! Only a DDR4 link too slow for the ping-pong buffers (a write-back longer than the time
//! between two write-backs) makes the passes of a layer differ; such a layer is walked
//! pass by pass with the same recurrence that produces the per-pass records (O(passes),
//! still no cycle stepping).

use super::{LayerRecord, PassRecord, Summary};
use crate::arch::{LayerPlan, Plan};

/// What one layer hands the next: the time, when the shadow weights of the next pass are
/// ready, and when the DDR4 bus is free.
#[derive(Debug, Clone, Copy, Default)]
struct Carry {
    t: u64,
    weights_ready: u64,
    bus_free: u64,
}

fn transfer(plan: &Plan, bytes: u64) -> u64 {
    plan.dram
        .as_ref()
        .and_then(|d| d.transfer_cycles(bytes))
        .unwrap_or(0)
}

/// The layer FSM from entering the load state to entering the run state.
fn head(plan: &Plan, l: &LayerPlan, c: &mut Carry) -> LayerRecord {
    let s = &plan.schedule;
    let mut r = LayerRecord {
        layer: l.index,
        passes: l.passes,
        start: c.t,
        ..LayerRecord::default()
    };
    let b = &mut r.breakdown;
    let mut t = c.t + s.enter_load_cycles as u64;
    if plan.dram.is_some() {
        let w = c.bus_free.saturating_sub(t);
        b.stalls.ddr4_write += w;
        t += w;
    }
    let per_channel = plan.geometry.rows as u64 * s.load_words_per_row;
    let onchip = l.in_groups as u64 * per_channel + s.copy_latency as u64;
    let mut phase = onchip;
    if let Some(d) = &plan.dram {
        let bytes = l.in_channels as u64 * d.map_bytes;
        let busy = d.read_latency as u64 + transfer(plan, bytes);
        phase = phase.max(busy + 1);
        c.bus_free = c.bus_free.max(t + busy);
        r.accesses.ddr4_read_bytes = bytes;
    }
    b.load = per_channel + s.copy_latency as u64;
    b.stalls.port_conflict = (l.in_groups as u64 - 1) * per_channel;
    b.stalls.ddr4_read = phase - onchip;
    b.layer_turnaround = (s.enter_load_cycles + s.enter_run_cycles) as u64;
    r.accesses.pad_writes = l.in_channels as u64 * per_channel;
    c.t = t + phase + s.enter_run_cycles as u64;
    r
}

/// Scan + drain of one pass.
fn body(plan: &Plan) -> u64 {
    plan.schedule.scan_cycles + plan.schedule.pass_latency as u64
}

/// Output words of one map.
fn map_words(plan: &Plan) -> u64 {
    plan.geometry.rows as u64 * plan.schedule.out_words_per_row
}

/// The passes of a layer one by one (the reference recurrence of the closed form).
fn walk(
    plan: &Plan,
    l: &LayerPlan,
    c: &mut Carry,
    r: &mut LayerRecord,
    mut sink: impl FnMut(PassRecord),
) {
    let s = &plan.schedule;
    let turn = s.pass_turnaround as u64;
    let body = body(plan);
    let mw = map_words(plan);
    let dram = plan.dram.as_ref();
    let cap = dram.map_or(1, |d| d.staging_buffers as usize);
    let mut done = [0u64; 2];
    let mut jobs = 0usize;
    let mut pass = 0;
    for og in 0..l.out_groups {
        let maps = plan.maps_in_group(l, og) as u64;
        for ig in 0..l.in_groups {
            let start = c.t;
            let ready = start + turn;
            let writes = dram.is_some() && ig == l.in_groups - 1;
            let need = dram.is_some_and(|d| !d.overlap || writes);
            let buf = if need && jobs >= cap {
                done[(jobs - cap) % 2]
            } else {
                0
            };
            let scan = ready.max(c.weights_ready).max(buf);
            let ddr4_write = buf.saturating_sub(ready);
            let weight_load = scan - ready - ddr4_write;
            c.weights_ready = scan + s.weight_load_cycles;
            let end = scan + body;
            let mut bytes = 0;
            if let (true, Some(d)) = (writes, dram) {
                bytes = maps * d.map_bytes;
                let begin = end.max(c.bus_free);
                c.bus_free = begin + transfer(plan, bytes);
                done[jobs % 2] = c.bus_free;
                jobs += 1;
            }
            c.t = end;
            let p = PassRecord {
                layer: l.index,
                pass,
                out_group: og,
                in_group: ig,
                start,
                scan_start: scan,
                end,
                turnaround: turn,
                fill: s.fill_cycles,
                stream: s.stream_cycles,
                edge: s.edge_cycles,
                drain: s.pass_latency as u64,
                stalls: super::Stalls {
                    weight_load,
                    ddr4_write,
                    ..Default::default()
                },
                ddr4_write_bytes: bytes,
            };
            super::add_pass(r, &p);
            let a = &mut r.accesses;
            a.pad_reads += plan.units_in_group(l, ig) as u64 * s.scan_cycles;
            if ig > 0 {
                a.psum_reads += maps * mw;
            }
            if ig + 1 < l.in_groups {
                a.psum_writes += maps * mw;
            } else {
                a.out_writes += maps * mw;
            }
            a.ddr4_write_bytes += bytes;
            sink(p);
            pass += 1;
        }
    }
    r.end = c.t;
}

/// The passes of a layer in closed form (falls back to `walk` for a saturated link).
fn closed(plan: &Plan, l: &LayerPlan, c: &mut Carry, r: &mut LayerRecord) {
    let s = &plan.schedule;
    let turn = s.pass_turnaround as u64;
    let body = body(plan);
    let wl = s.weight_load_cycles;
    let n = l.passes as u64;
    let og = l.out_groups as u64;
    let ig = l.in_groups as u64;
    let fpu = plan.engine.filters_per_unit as u64;
    // Gap after a pass that writes nothing back: turnaround, or the weight load if longer.
    let gap = turn.max(wl.saturating_sub(body));
    // A full output group's write-back, and the gap after it when transfers do not overlap.
    let (full_job, serial) = match &plan.dram {
        Some(d) => (transfer(plan, fpu * d.map_bytes), !d.overlap),
        None => (0, false),
    };
    if plan.dram.is_some() && !serial && og >= 2 && full_job > ig * (body + gap) {
        walk(plan, l, c, r, |_| {});
        return;
    }
    let gap_w = if serial { gap.max(full_job) } else { gap };
    let first = (c.t + turn).max(c.weights_ready) - (c.t + turn);
    let first_len = turn + first + body;
    let total = first_len + (og - 1) * (gap_w + body) + (n - og) * (gap + body);
    let end = c.t + total;
    r.pass_cycles = total;
    let (mut lo, mut hi) = (first_len, first_len);
    for (count, len) in [(og - 1, gap_w + body), (n - og, gap + body)] {
        if count > 0 {
            lo = lo.min(len);
            hi = hi.max(len);
        }
    }
    r.min_pass_cycles = lo;
    r.max_pass_cycles = hi;
    let b = &mut r.breakdown;
    b.pass_turnaround += n * turn;
    b.fill += n * s.fill_cycles;
    b.stream += n * s.stream_cycles;
    b.edge += n * s.edge_cycles;
    b.drain += n * s.pass_latency as u64;
    let (ddr_each, weight_w) = if serial {
        let d = full_job.saturating_sub(turn);
        (d, wl.saturating_sub(body + turn.max(full_job)))
    } else {
        (0, wl.saturating_sub(body + turn))
    };
    b.stalls.ddr4_write += (og - 1) * ddr_each;
    b.stalls.weight_load += first + (og - 1) * weight_w + (n - og) * (gap - turn);
    let a = &mut r.accesses;
    let mw = map_words(plan);
    let cout = l.out_channels as u64;
    a.pad_reads += og * l.in_channels as u64 * s.scan_cycles;
    a.psum_reads += (ig - 1) * cout * mw;
    a.psum_writes += (ig - 1) * cout * mw;
    a.out_writes += cout * mw;
    if let Some(d) = &plan.dram {
        a.ddr4_write_bytes += cout * d.map_bytes;
        let last = plan.maps_in_group(l, l.out_groups - 1) as u64;
        c.bus_free = c.bus_free.max(end) + transfer(plan, last * d.map_bytes);
    }
    c.weights_ready = end - body + wl;
    c.t = end;
    r.end = end;
}

/// The last layer's wait for outstanding write-backs and the transition to done.
fn finish(plan: &Plan, c: &mut Carry, r: &mut LayerRecord) {
    let w = if plan.dram.is_some() {
        c.bus_free.saturating_sub(c.t)
    } else {
        0
    };
    r.breakdown.stalls.ddr4_write += w;
    r.breakdown.layer_turnaround += plan.schedule.finish_cycles as u64;
    c.t += w + plan.schedule.finish_cycles as u64;
    r.end = c.t;
}

fn start(plan: &Plan) -> Carry {
    Carry {
        t: 0,
        // The first pass's weights load from cycle 0, beside the input load.
        weights_ready: plan.schedule.weight_load_cycles,
        bus_free: 0,
    }
}

/// Runs every layer through `per_layer`, handing each finished record to `out`.
fn layers_with(
    plan: &Plan,
    mut per_layer: impl FnMut(&Plan, &LayerPlan, &mut Carry, &mut LayerRecord),
    mut out: impl FnMut(&LayerRecord),
) {
    let mut c = start(plan);
    let last = plan.layers.len().saturating_sub(1);
    for (i, l) in plan.layers.iter().enumerate() {
        let mut r = head(plan, l, &mut c);
        per_layer(plan, l, &mut c, &mut r);
        if i == last {
            finish(plan, &mut c, &mut r);
        }
        out(&r);
    }
}

/// Totals in closed form, without allocating. A layer's schedule depends on the time only
/// through differences (every step is a max or a sum of times), and the hidden layers are
/// identical; so once a hidden layer starts with the same (weights ready − t, bus free − t)
/// as the previous hidden layer, every remaining hidden layer repeats it exactly and is
/// added in one step.
pub(super) fn summary(plan: &Plan) -> Summary {
    let mut s = Summary::default();
    let mut c = start(plan);
    let n = plan.layers.len();
    let mut prev: Option<((u64, u64), LayerRecord)> = None;
    let mut i = 0;
    while i < n {
        let l = &plan.layers[i];
        let hidden = i > 0 && i + 1 < n;
        let rel = (
            c.weights_ready.wrapping_sub(c.t),
            c.bus_free.wrapping_sub(c.t),
        );
        if let (true, Some((prel, rec))) = (hidden, &prev) {
            if *prel == rel {
                let k = (n - 1 - i) as u64;
                let shift = k * rec.cycles();
                s.passes += k * rec.passes as u64;
                s.breakdown.add_scaled(&rec.breakdown, k);
                s.accesses.add_scaled(&rec.accesses, k);
                c.t += shift;
                c.weights_ready = c.weights_ready.wrapping_add(shift);
                c.bus_free = c.bus_free.wrapping_add(shift);
                s.cycles = c.t;
                i = n - 1;
                continue;
            }
        }
        let mut r = head(plan, l, &mut c);
        closed(plan, l, &mut c, &mut r);
        if i + 1 == n {
            finish(plan, &mut c, &mut r);
        }
        s.add_layer(&r);
        if hidden {
            prev = Some((rel, r));
        }
        i += 1;
    }
    s
}

/// Per-layer records in closed form.
pub(super) fn layers(plan: &Plan) -> Vec<LayerRecord> {
    let mut v = Vec::with_capacity(plan.layers.len());
    layers_with(plan, closed, |r| v.push(*r));
    v
}

/// Per-pass records from the recurrence.
pub(super) fn passes(plan: &Plan) -> Vec<PassRecord> {
    let mut v = Vec::with_capacity(plan.total_passes() as usize);
    layers_with(
        plan,
        |p, l, c, r| walk(p, l, c, r, |x| v.push(x)),
        |_: &LayerRecord| {},
    );
    v
}
