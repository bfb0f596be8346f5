#!/usr/bin/env python3
"""Timing reference: one Keras training epoch of seed 001's models (for a later rnnc benchmark).

Model (seed 001, "Trajectory Learning for Stable Bipedal Walking Robots using Sequential
Networks", section IV.B): Input (63, 12) -> LSTM(100) or GRU(100) (return_sequences=True,
Keras defaults; GRU reset_after=True) -> Dense(12) per step; Adam(lr 1e-3), MSE loss,
batch_size=1, 734 training sequences of (63, 12) inputs -> (63, 12) targets (the next step).
Parameter counts: LSTM 46,412, GRU 35,412 (printed, and asserted).

L2 1e-3: the seed only says "we have used l2 regularizer with value 1e-3"; it does not say
which weights. Default here: kernel_regularizer=L2(1e-3) on the recurrent layer's input kernel
only (the usual reading; recurrent kernel, biases and Dense unregularised). --reg all also
regularises the recurrent kernel and the Dense kernel; --reg none turns it off.

Data: random (uniform(-1, 1) inputs, targets = inputs shifted one step plus noise), only the
shapes matter for timing. It is NOT the seed's walking data.

Timing: per variant, a fresh process builds the model, runs 1 warm-up epoch (includes JAX
compilation), then times 1 epoch of model.fit(..., epochs=1, batch_size=1, verbose=0) with
time.perf_counter(). float64 runs use KERAS_X64_MODE=explicit_x64 + jax_enable_x64 and floatx
float64 (see scripts/seed001/keras_fixtures.py for why both); float32 runs use Keras's defaults.

Usage (repository root):
    pip install keras jax
    python3 benches/seed001/keras_epoch.py                  # lstm, gru x float64, float32
    python3 benches/seed001/keras_epoch.py --cell gru --dtype float32
Versions used for the numbers in tests/fixtures/seed001/README.md: CPython 3.11.7,
keras 3.16.0, jax 0.10.2 (CPU), numpy 2.4.6.
"""

import argparse
import json
import os
import subprocess
import sys
import time

N_SEQ, T, F, UNITS = 734, 63, 12, 100


def one(cell, dtype, reg, threads):
    os.environ["KERAS_BACKEND"] = "jax"
    if dtype == "float64":
        os.environ["KERAS_X64_MODE"] = "explicit_x64"
    import warnings

    import numpy as np
    import jax

    if dtype == "float64":
        jax.config.update("jax_enable_x64", True)
        warnings.filterwarnings("ignore", message=".*does not match Keras's `x64_mode")
    import keras

    keras.config.set_floatx(dtype)
    keras.utils.set_random_seed(1)
    rng = np.random.default_rng(7)
    seqs = rng.uniform(-1.0, 1.0, size=(N_SEQ, T + 1, F))
    x = seqs[:, :-1, :].astype(dtype)
    y = (seqs[:, 1:, :] + 0.01 * rng.normal(size=(N_SEQ, T, F))).astype(dtype)

    l2 = keras.regularizers.L2(1e-3)
    kw = {}
    if reg in ("kernel", "all"):
        kw["kernel_regularizer"] = l2
    if reg == "all":
        kw["recurrent_regularizer"] = l2
    layer = keras.layers.LSTM if cell == "lstm" else keras.layers.GRU
    model = keras.Sequential([
        keras.Input(shape=(T, F), dtype=dtype),
        layer(UNITS, return_sequences=True, **kw),
        keras.layers.Dense(F, kernel_regularizer=l2 if reg == "all" else None),
    ])
    n_params = model.count_params()
    assert n_params == {"lstm": 46412, "gru": 35412}[cell], n_params
    model.compile(optimizer=keras.optimizers.Adam(learning_rate=1e-3), loss="mse")
    assert all(str(w.dtype) == dtype for w in model.weights)

    t0 = time.perf_counter()
    model.fit(x, y, epochs=1, batch_size=1, verbose=0)
    warm = time.perf_counter() - t0
    t0 = time.perf_counter()
    hist = model.fit(x, y, epochs=1, batch_size=1, verbose=0)
    timed = time.perf_counter() - t0
    return {
        "cell": cell, "dtype": dtype, "reg": reg, "params": n_params,
        "warmup_epoch_s": warm, "epoch_s": timed, "ms_per_step": 1e3 * timed / N_SEQ,
        "loss": float(hist.history["loss"][-1]),
        "keras": keras.__version__, "jax": jax.__version__, "numpy": np.__version__,
        "devices": [str(d) for d in jax.devices()], "threads": threads,
    }


def main():
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--cell", choices=("lstm", "gru", "both"), default="both")
    ap.add_argument("--dtype", choices=("float64", "float32", "both"), default="both")
    ap.add_argument("--reg", choices=("kernel", "all", "none"), default="kernel")
    ap.add_argument("--one", action="store_true", help=argparse.SUPPRESS)  # child process
    args = ap.parse_args()
    cells = ("lstm", "gru") if args.cell == "both" else (args.cell,)
    dtypes = ("float64", "float32") if args.dtype == "both" else (args.dtype,)
    threads = os.cpu_count()
    if args.one:
        print(json.dumps(one(cells[0], dtypes[0], args.reg, threads)))
        return
    print(f"python {sys.version.split()[0]}, {threads} cpus, load average "
          f"{os.getloadavg()[0]:.2f} at start; {N_SEQ} sequences x ({T}, {F}), batch_size=1, "
          f"L2 1e-3 on: {args.reg}")
    for cell in cells:
        for dtype in dtypes:
            out = subprocess.run(
                [sys.executable, __file__, "--one", "--cell", cell, "--dtype", dtype,
                 "--reg", args.reg], capture_output=True, text=True)
            if out.returncode != 0:
                print(f"{cell} {dtype}: FAILED\n{out.stderr[-3000:]}")
                continue
            r = json.loads(out.stdout.strip().splitlines()[-1])
            print(f"{cell:4} {dtype}: epoch {r['epoch_s']:.2f} s ({r['ms_per_step']:.2f} ms/step), "
                  f"warm-up epoch {r['warmup_epoch_s']:.2f} s, params {r['params']}, "
                  f"loss {r['loss']:.4f}  [keras {r['keras']}, jax {r['jax']}, {r['devices']}]",
                  flush=True)
    print(f"load average {os.getloadavg()[0]:.2f} at end")


if __name__ == "__main__":
    main()
