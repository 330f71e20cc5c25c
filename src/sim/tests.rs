use super::*;
use crate::config::{DesignPoint, Storage};
use crate::reference;

fn plan(f: impl FnOnce(&mut DesignPoint)) -> Plan {
    let mut dp = DesignPoint::paper();
    f(&mut dp);
    dp.validate().unwrap();
    Plan::new(&dp)
}

fn exact(p: &Plan) -> SimResult {
    simulate(p, Mode::Exact, true).unwrap()
}

#[test]
fn paper_point_matches_the_paper_within_5_pct() {
    let p = plan(|_| {});
    let r = exact(&p);
    let f = fast(&p).unwrap();
    assert_eq!(f, r.summary, "fast and exact agree");
    let t = Timing::from_cycles(&p, r.summary.cycles, Mode::Exact);
    let paper = reference::paper();
    assert!(
        (t.latency_ms / paper.latency_ms - 1.0).abs() < 0.05,
        "{}",
        t.latency_ms
    );
    // Every pass of the paper's point is alike.
    let l = &r.layers[1];
    assert_eq!(l.min_pass_cycles, l.max_pass_cycles);
    let per_pass = l.min_pass_cycles as f64;
    assert!(
        (per_pass / paper.cycles_per_pass - 1.0).abs() < 0.05,
        "{per_pass}"
    );
    // Pinned: 321 × 17,703 + 11 loads of 16,384 + 3 + 23 layer-FSM cycles.
    assert_eq!(l.min_pass_cycles, 17_703);
    assert_eq!(r.summary.cycles, 321 * 17_703 + 11 * (16_384 + 3) + 23);
}

#[test]
fn paper_pass_anatomy() {
    let p = plan(|_| {});
    let r = exact(&p);
    let x = &r.passes[0];
    // 68 × 260 padded pixels: 4 lines + 4 pixels of fill, 64 × 256 outputs, 63 × 4 wrap.
    assert_eq!(x.fill + x.stream + x.edge, 68 * 260);
    assert_eq!(x.fill, 4 * 260 + 4);
    assert_eq!(x.stream, 64 * 256);
    assert_eq!(x.edge, 63 * 4);
    // Drain: padding-RAM read 2 + window 1 + DSP48 3 + trees 5 + 6 + 1 + accumulator 1 + requant 2.
    assert_eq!(x.drain, 21);
    assert_eq!(x.turnaround, 2);
    assert_eq!(x.stalls.total(), 0);
    // The weight load (2 × 25 words + 2) hides under the previous pass.
    assert_eq!(r.summary.breakdown.stalls, Stalls::default());
    // Loads write only real pixels (64 × 256 per channel, not 68 × 260): the zeros are
    // pre-stored. 16 input channels, then 64 maps for each of layers 2–11.
    assert_eq!(r.summary.accesses.pad_writes, (16 + 10 * 64) * 64 * 256);
    assert_eq!(
        r.layers[0].breakdown.load,
        64 * 256 + p.schedule.copy_latency as u64
    );
    // Scans read all 68 × 260 words of every unit holding a channel.
    assert_eq!(r.layers[1].accesses.pad_reads, 32 * 64 * 68 * 260);
}

#[test]
fn passes_are_321_not_352() {
    let p = plan(|_| {});
    let r = exact(&p);
    let per: Vec<u32> = r.layers.iter().map(|l| l.passes).collect();
    assert_eq!(per, [vec![32; 10], vec![1]].concat());
    assert_eq!(r.summary.passes, 321);
    assert_eq!(r.passes.len(), 321);
    assert_ne!(r.summary.passes, 11 * 32);
}

#[test]
fn doubling_filters_per_unit_halves_the_64_filter_passes() {
    for fpu in [1, 2, 4, 8] {
        let a = exact(&plan(|d| d.accelerator.filters_per_unit = fpu));
        let b = exact(&plan(|d| d.accelerator.filters_per_unit = 2 * fpu));
        for (la, lb) in a.layers.iter().zip(&b.layers) {
            if la.layer <= 10 {
                assert_eq!(la.passes, 2 * lb.passes, "fpu {fpu} layer {}", la.layer);
                // Same pass length: the layer's pass cycles halve.
                assert_eq!(la.pass_cycles, 2 * lb.pass_cycles);
            }
        }
    }
}

#[test]
fn latency_scales_as_one_over_clock() {
    let base = fast_timing(&plan(|_| {})).unwrap();
    for mhz in [100.0, 175.0, 500.0, 700.0] {
        let t = fast_timing(&plan(|d| d.accelerator.clock_mhz = mhz)).unwrap();
        assert_eq!(t.cycles, base.cycles);
        assert!((t.latency_ms * mhz - base.latency_ms * 350.0).abs() < 1e-9);
        assert!((t.fps / mhz - base.fps / 350.0).abs() < 1e-9);
    }
}

#[test]
fn kernel_adds_k_minus_1_rows_and_columns_of_padding() {
    for k in [1u32, 3, 5, 7, 9] {
        let p = plan(|d| d.network.kernel = k);
        let r = exact(&p);
        let x = &r.passes[0];
        let (rows, cols) = (64 + k as u64 - 1, 256 + k as u64 - 1);
        assert_eq!(x.fill + x.stream + x.edge, rows * cols, "K = {k}");
        assert_eq!(x.stream, 64 * 256);
        assert_eq!(x.fill, (k as u64 - 1) * cols + k as u64 - 1);
    }
}

#[test]
fn wider_lanes_shorten_the_scan() {
    let p = plan(|d| d.accelerator.pixels_per_cycle = 4);
    let x = exact(&p).passes[0];
    // 64 output words per row + 1 lookahead word: 65 words per padded row.
    assert_eq!(x.fill + x.stream + x.edge, 68 * 65);
    assert_eq!(x.stream, 64 * 64);
}

#[test]
fn fewer_units_serialize_the_padding_ram_writes() {
    let p = plan(|d| d.accelerator.conv_units = 16);
    let r = exact(&p);
    assert_eq!(fast(&p).unwrap(), r.summary);
    // Layers 2–11 have 64 channels in 4 groups: 3 more channels per padding-RAM write port.
    let l2 = &r.layers[1];
    assert_eq!(l2.breakdown.stalls.port_conflict, 3 * 64 * 256);
    assert_eq!(r.layers[0].breakdown.stalls.port_conflict, 0);
    // Partial sums: read by 3 of 4 input groups, written by 3 of 4, for 64 maps.
    assert_eq!(l2.accesses.psum_reads, 3 * 64 * 64 * 256);
    assert_eq!(l2.accesses.psum_writes, 3 * 64 * 64 * 256);
    assert_eq!(l2.passes, 4 * 32);
}

#[test]
fn ddr4_moves_every_map_and_stalls_by_cause() {
    let ddr = |overlap: bool, ch: u32| {
        plan(|d| {
            d.accelerator.feature_storage = Storage::Ddr4;
            d.accelerator.ddr4.overlap = overlap;
            d.accelerator.ddr4.channels = ch;
        })
    };
    let on = fast(&plan(|_| {})).unwrap();
    let ov = exact(&ddr(true, 1));
    let serial = exact(&ddr(false, 1));
    assert_eq!(fast(&ddr(true, 1)).unwrap(), ov.summary);
    assert_eq!(fast(&ddr(false, 1)).unwrap(), serial.summary);
    // Bytes: each layer reads its input maps and writes its output maps, 32 KiB each.
    let l2 = &ov.layers[1];
    assert_eq!(l2.accesses.ddr4_read_bytes, 64 * 32 * 1024);
    assert_eq!(l2.accesses.ddr4_write_bytes, 64 * 32 * 1024);
    assert_eq!(ov.passes[0].ddr4_write_bytes, 2 * 32 * 1024);
    // 15.36 GB/s at 350 MHz: 2 MiB take 47.8 k cycles against 16.4 k of on-chip writes.
    let s = ov.summary.breakdown.stalls;
    assert!(s.ddr4_read > 10 * 30_000, "{s:?}");
    // Ping-pong hides the write-backs inside passes; only layer boundaries wait.
    assert!(ov.passes.iter().all(|p| p.stalls.ddr4_write == 0));
    assert!(s.ddr4_write > 0);
    // Without overlap every write-back (64 KiB: 1,494 cycles) stalls the next pass.
    assert!(serial.passes[1].stalls.ddr4_write > 1_400);
    assert!(serial.summary.cycles > ov.summary.cycles);
    assert!(ov.summary.cycles > on.cycles);
    // A second channel halves the read stalls.
    let two = fast(&ddr(true, 2)).unwrap();
    assert!(two.breakdown.stalls.ddr4_read < s.ddr4_read / 2 + 1_000);
    // The compute cycles are the same in every storage.
    for x in [&ov.summary, &serial.summary, &two] {
        assert_eq!(x.breakdown.stream, on.breakdown.stream);
    }
}

#[test]
fn saturated_ddr4_link_walks_passes_and_agrees() {
    // 0.05 GB/s: every write-back is far longer than a pass.
    let p = plan(|d| {
        d.network.rows = 8;
        d.network.cols = 16;
        d.network.layers = 3;
        d.accelerator.feature_storage = Storage::Ddr4;
        d.accelerator.ddr4.channel_gbps = 0.05;
    });
    let r = exact(&p);
    let f = simulate(&p, Mode::Fast, true).unwrap();
    assert_eq!(r.summary, f.summary);
    assert_eq!(r.layers, f.layers);
    assert_eq!(r.passes, f.passes);
    assert!(r.passes.iter().skip(2).any(|x| x.stalls.ddr4_write > 0));
}

#[test]
fn short_passes_wait_for_their_weights() {
    // A 1 × 1 image with a 9 × 9 kernel: the pass (81 scan cycles) is shorter than
    // loading 8 filters × 81 weights.
    let p = plan(|d| {
        d.network.rows = 1;
        d.network.cols = 1;
        d.network.kernel = 9;
        d.accelerator.pixels_per_cycle = 1;
        d.accelerator.filters_per_unit = 8;
    });
    let r = exact(&p);
    assert_eq!(fast(&p).unwrap(), r.summary);
    let w = p.schedule.weight_load_cycles;
    let body = p.schedule.scan_cycles + p.schedule.pass_latency as u64;
    assert_eq!(r.passes[1].stalls.weight_load, w - body - 2);
}

#[test]
fn a_plan_that_cannot_run_is_an_error() {
    let mut p = plan(|_| {});
    p.clock_mhz = 0.0;
    let e = fast(&p).unwrap_err().to_string();
    assert!(e.contains("clock") && !e.contains('\n'), "{e}");
    let mut p = plan(|d| d.accelerator.feature_storage = Storage::Ddr4);
    p.dram.as_mut().unwrap().bytes_per_cycle_q16 = 0;
    let e = simulate(&p, Mode::Exact, false).unwrap_err().to_string();
    assert!(e.contains("DDR4") && !e.contains('\n'), "{e}");
}

#[test]
fn dsp_efficiency_and_gops() {
    let p = plan(|_| {});
    let t = fast_timing(&p).unwrap();
    let eff = p.total_macs() as f64 / (3200.0 * t.cycles as f64);
    assert!((t.dsp_efficiency - eff).abs() < 1e-12);
    assert!(t.dsp_efficiency > 0.8 && t.dsp_efficiency < 0.9);
    let gops = t.gops(&p);
    assert!((gops - 2.0 * 15.57e9 / (t.latency_ms * 1e-3) / 1e9).abs() < 5.0);
}
