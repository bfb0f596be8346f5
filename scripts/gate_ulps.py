#!/usr/bin/env python3
"""Measures the error of rnnc's `tanh` and `sigmoid` (src/ir/math.rs) against 50-digit references.

Run from the repository root, after `cargo build --release`:

    python3 scripts/gate_ulps.py [--points 20000] [--rnnc target/release/rnnc]

It runs a circuit of two dead neurons, `t := tanh(x)` and `s := sigmoid(x)`, through
`rnnc run` over a CSV of arguments (a dense grid on [-20, 20], both branches of `tanh` around
its switch at |x| = 0.375, and magnitudes from 1e-300 to 800), reads the printed values (the
shortest strings that round-trip), and compares each with mpmath's value rounded to the
nearest f64. It prints the largest and the mean error in units in the last place (ulps), and
the same for the platform's functions (Python's math.tanh, and 1 / (1 + exp(-x)) written the
accurate way round for each sign), for comparison. Needs mpmath (`pip install mpmath`).
"""

import argparse
import math
import os
import random
import struct
import subprocess
import sys
import tempfile

import mpmath as mp

CIRCUIT = "circuit gate_ulps { input x; output t(0); output s(0); t := tanh(x); s := sigmoid(x); }\n"


def key(v):
    """A monotone integer for an f64: ulps between two floats are the difference of keys."""
    i = struct.unpack("<q", struct.pack("<d", v))[0]
    return -(i & 0x7FFFFFFFFFFFFFFF) if i < 0 else i


def ulps(got, want):
    return abs(key(got) - key(want))


def arguments(n):
    rng = random.Random(1)
    xs = [-20.0 + 40.0 * k / n for k in range(n)]
    xs += [rng.uniform(0.3, 0.45) * rng.choice([-1, 1]) for _ in range(n // 4)]
    m = 1e-300
    while m < 800:
        xs += [m, -m]
        m *= 1.1
    return xs


def platform_sigmoid(x):
    if x >= 0:
        return 1.0 / (1.0 + math.exp(-x))
    e = math.exp(x)
    return e / (1.0 + e)


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--points", type=int, default=20000)
    ap.add_argument("--rnnc", default="target/release/rnnc")
    args = ap.parse_args()
    mp.mp.dps = 50
    xs = arguments(args.points)
    with tempfile.TemporaryDirectory() as d:
        circ = os.path.join(d, "gate_ulps.rnn")
        csv = os.path.join(d, "x.csv")
        with open(circ, "w") as f:
            f.write(CIRCUIT)
        with open(csv, "w") as f:
            f.write("t,x\n")
            for k, x in enumerate(xs):
                f.write(f"{k},{x!r}\n")
        cmd = [args.rnnc, "run", circ, "--inputs", csv, "--method", "euler", "--dt", "1",
               "--duration", str(len(xs) - 1)]
        out = subprocess.run(cmd, check=True, capture_output=True, text=True).stdout.splitlines()
    header = out[0].split(",")
    it, i_s = header.index("t", 1), header.index("s")
    rows = [line.split(",") for line in out[1:]]
    if len(rows) != len(xs):
        sys.exit(f"expected {len(xs)} rows, got {len(rows)}")
    worst = {"tanh": (0, None), "sigmoid": (0, None), "math.tanh": (0, None), "platform sigmoid": (0, None)}
    total = dict.fromkeys(worst, 0)
    for x, row in zip(xs, rows):
        got_t, got_s = float(row[it]), float(row[i_s])
        want_t, want_s = float(mp.tanh(x)), float(1 / (1 + mp.exp(-mp.mpf(x))))
        for name, got, want in [("tanh", got_t, want_t), ("sigmoid", got_s, want_s),
                                ("math.tanh", math.tanh(x), want_t),
                                ("platform sigmoid", platform_sigmoid(x), want_s)]:
            e = ulps(got, want)
            total[name] += e
            if e > worst[name][0]:
                worst[name] = (e, x)
    print(f"{len(xs)} arguments")
    for name, (e, x) in worst.items():
        print(f"{name:>17}: max {e} ulps (at x = {x!r}), mean {total[name] / len(xs):.3f}")


if __name__ == "__main__":
    main()
