#!/usr/bin/env python3
"""Seed 001's free-running test error: each test sequence's first row in, then the model's own
outputs fed back (circuits/seed001/KIND_robot.rnn without a robot, `handover=0`: no walker's
start), against rows 2-64.

    python3 scripts/seed001/free_running.py lstm|gru [RNNC]

RNNC defaults to target/release/rnnc. Reads target/seed001/data/test/*.csv and
target/seed001/KIND/trained.npz; prints rnnc's E (mean over rows of 1/2 sum over the 12 joints
of (y - d)^2, the loss `rnnc train` logs) and Keras's MSE = E / 6, over all 130 sequences.
Standard library only.
"""
import csv
import glob
import os
import subprocess
import sys

kind = sys.argv[1] if len(sys.argv) > 1 else "lstm"
rnnc = sys.argv[2] if len(sys.argv) > 2 else "target/release/rnnc"
files = sorted(glob.glob("target/seed001/data/test/*.csv"))
if not files:
    sys.exit("no test data: run `rnnc walk --data target/seed001/data` first")
weights = f"target/seed001/{kind}/trained.npz"
total, rows = 0.0, 0
for f in files:
    data = list(csv.reader(open(f)))
    joints, body = data[0][1:], [[float(v) for v in r[1:]] for r in data[1:]]
    # The cell drives from the first row: no walker's start (its goals are the robot runs').
    sets = ["--set", "handover=0"]
    for j, v in enumerate(body[0]):
        sets += ["--set", f"prev[{j}]={v!r}"]
    steps = len(body) - 2  # outputs at t = 0..62 predict rows 1..63
    out = subprocess.run(
        [rnnc, "run", f"circuits/seed001/{kind}_robot.rnn", "--weights", weights, *sets,
         "--method", "euler", "--dt", "0.06", "--duration", repr(0.06 * steps)],
        capture_output=True, text=True)
    if out.returncode != 0:
        sys.exit(out.stderr)
    got = list(csv.DictReader(out.stdout.splitlines()))
    for t in range(steps + 1):
        e = sum((float(got[t][name]) - body[t + 1][j]) ** 2 for j, name in enumerate(joints))
        total += 0.5 * e
        rows += 1
    if os.environ.get("VERBOSE"):
        print(f, total / rows)
E = total / rows
print(f"{kind}: free-running test E = {E:.5g} (Keras MSE {E / 6:.5g}) over {len(files)} sequences, {rows} rows")
