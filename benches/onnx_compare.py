#!/usr/bin/env python3
"""Bit-accurate inference vs ONNX Runtime fp32 on the paper's network, in one run.

Builds the paper's network (11 conv layers, 5x5, padding 2, ReLU but the last;
16 -> 64 x 10 -> 2 channels on a 1 x 16 x 64 x 256 input; 15.57 GMAC) as an ONNX graph
with random He-initialized weights, times ONNX Runtime (CPU provider, default threads)
before and after running `cargo bench --bench infer_time` (our float reference and our
fixed-point datapath on the same network), and prints the times, GMAC/s and the ratios.
The best (minimum) time of each is compared: the machine is shared, and the minimum is
the least disturbed measurement of each.

    pip install onnx onnxruntime
    python3 benches/onnx_compare.py [--reps 10] [--bits 16]
"""
import argparse
import json
import os
import subprocess
import sys
import time

try:
    import numpy as np
    import onnx
    import onnxruntime as ort
    from onnx import TensorProto, helper, numpy_helper
except ImportError as e:  # pragma: no cover
    sys.exit(f"onnx_compare.py needs numpy, onnx and onnxruntime ({e}); run: pip install onnx onnxruntime")

MACS = 64 * 256 * (16 * 64 * 25 + 9 * 64 * 64 * 25 + 64 * 2 * 25)


def build_model(seed: int = 1) -> bytes:
    rng = np.random.default_rng(seed)
    chans = [16] + [64] * 10 + [2]
    nodes, inits, prev = [], [], "x"
    for i in range(11):
        ci, co = chans[i], chans[i + 1]
        w = (rng.standard_normal((co, ci, 5, 5)) * np.sqrt(2.0 / (ci * 25))).astype(np.float32)
        b = np.zeros(co, np.float32)
        inits += [numpy_helper.from_array(w, f"conv{i+1}.weight"), numpy_helper.from_array(b, f"conv{i+1}.bias")]
        nodes.append(helper.make_node("Conv", [prev, f"conv{i+1}.weight", f"conv{i+1}.bias"], [f"c{i}"],
                                      pads=[2, 2, 2, 2], kernel_shape=[5, 5]))
        prev = f"c{i}"
        if i < 10:
            nodes.append(helper.make_node("Relu", [prev], [f"r{i}"]))
            prev = f"r{i}"
    g = helper.make_graph(nodes, "roadseg", [helper.make_tensor_value_info("x", TensorProto.FLOAT, [1, 16, 64, 256])],
                          [helper.make_tensor_value_info(prev, TensorProto.FLOAT, [1, 2, 64, 256])], inits)
    m = helper.make_model(g, opset_imports=[helper.make_opsetid("", 13)])
    onnx.checker.check_model(m)
    return m.SerializeToString()


def time_ort(sess, x, reps):
    out = []
    for _ in range(reps):
        t = time.perf_counter()
        sess.run(None, {"x": x})
        out.append((time.perf_counter() - t) * 1e3)
    return out


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--reps", type=int, default=10)
    ap.add_argument("--bits", type=int, default=16)
    a = ap.parse_args()
    root = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
    sess = ort.InferenceSession(build_model(), providers=["CPUExecutionProvider"])
    x = np.random.default_rng(2).uniform(-1, 1, (1, 16, 64, 256)).astype(np.float32)
    for _ in range(3):
        sess.run(None, {"x": x})
    ort_ms = time_ort(sess, x, a.reps)
    # Build first (not timed), then run our bench.
    subprocess.run(["cargo", "bench", "--bench", "infer_time", "--no-run"], cwd=root, check=True,
                   stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    r = subprocess.run(["cargo", "bench", "--bench", "infer_time", "--", "--reps", str(a.reps), "--bits", str(a.bits)],
                       cwd=root, check=True, capture_output=True, text=True)
    ours = json.loads([l for l in r.stdout.splitlines() if l.startswith("{")][-1])
    ort_ms += time_ort(sess, x, a.reps)
    ort_min, ort_med = min(ort_ms), sorted(ort_ms)[len(ort_ms) // 2]
    rows = [
        ("ONNX Runtime %s fp32" % ort.__version__, ort_min, ort_med),
        ("float reference (f32)", ours["float_ms"]["min"], ours["float_ms"]["median"]),
        ("fixed-point datapath (%d-bit, %s)" % (ours["bits"], "/".join(sorted(set(ours["fixed_methods"])))),
         ours["fixed_ms"]["min"], ours["fixed_ms"]["median"]),
    ]
    print(f"paper network, one 64 x 256 scan, {MACS / 1e9:.2f} GMAC; {os.cpu_count()} CPUs; best of {2 * a.reps} (ORT) / {a.reps} (ours)")
    print(f"{'':42s} {'best ms':>9s} {'median ms':>10s} {'GMAC/s':>8s} {'x ORT':>7s}")
    for name, mn, md in rows:
        print(f"{name:42s} {mn:9.1f} {md:10.1f} {MACS / mn / 1e6:8.1f} {mn / ort_min:7.2f}")
    print(json.dumps({"ort_ms": ort_min, "float_ms": rows[1][1], "fixed_ms": rows[2][1],
                      "float_ratio": rows[1][1] / ort_min, "fixed_ratio": rows[2][1] / ort_min,
                      "amx": ours["amx"], "ort_version": ort.__version__}))


if __name__ == "__main__":
    main()
