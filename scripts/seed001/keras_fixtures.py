#!/usr/bin/env python3
"""Reference fixtures for rnnc's LSTM and GRU circuits, made by Keras 3 in float64.

What it makes (in tests/fixtures/seed001/, relative to the repository root):

  lstm_weights.npz, gru_weights.npz   np.savez (uncompressed), float64 arrays
      K/kernel            (12, 4H) lstm, (12, 3H) gru       H = 8
      K/recurrent_kernel  (H, 4H)  lstm, (H, 3H)  gru
      K/bias              (4H,)    lstm, (2, 3H)  gru       (row 0 input bias, row 1 recurrent bias)
      dense/kernel        (8, 12)
      dense/bias          (12,)
    Keras layouts and gate orders: LSTM [i | f | c | o], GRU [z | r | h] (reset_after=True),
    see docs in ../shared/reference/methods.md section 3.

  lstm_io.csv, gru_io.csv   one row per step t = 0..29, header
      t,x[0],...,x[11],y[0],...,y[11],h[0],...,h[7]        (+ ,c[0],...,c[7] for lstm)
    x[t] the input at step t; h[t] (and c[t]) the cell's state after step t, starting from
    h = c = 0 before step 0; y[t] = Dense(h[t]) the model's output at step t given x[0..t].
    Numbers are Python repr() of float64 (shortest string that round-trips exactly, at most
    17 significant digits); the script reads each CSV back and checks it is bit-exact.

The model, for K in (lstm, gru):
    Input(shape=(None, 12)) -> K(8, return_sequences=True) -> Dense(12)
with Keras defaults (LSTM: tanh / sigmoid, unit_forget_bias (irrelevant, all weights are
overwritten); GRU: reset_after=True, tanh / sigmoid). Every weight, bias included, is set to
normal(0, 0.5) from numpy.random.default_rng(SEED_WEIGHTS[K]); the input sequence is
uniform(-1, 1), shape (30, 12), from default_rng(SEED_X[K]).

Where the numbers come from (all framework code, not our formulas):
  y  model.predict(x) of the full model;
  h  a second keras.Model sharing the same layer objects, outputting the recurrent layer's
     return_sequences output;
  c  (lstm) the layer's own keras.layers.LSTMCell (model.layers[k].cell) called step by step
     on the framework's tensors, states [h, c] carried from zeros. The step-by-step h is also
     checked against the layer's sequence output, and Dense applied to it against y.
A pure-numpy re-computation from the written npz + CSV (the documented formulas) is run only as
a sanity check: max abs diff must be < 1e-12 (it is printed).

How to run (from the repository root; needs keras>=3 and jax[cpu], nothing else):
    pip install keras jax
    python3 scripts/seed001/keras_fixtures.py            # writes tests/fixtures/seed001/*
    python3 scripts/seed001/keras_fixtures.py --check    # recompute, compare with the committed
                                                         # files, write nothing
Float64 set-up (Keras 3.16 + jax 0.10.2): the script sets KERAS_BACKEND=jax and
KERAS_X64_MODE=explicit_x64 before keras is imported, calls jax.config.update("jax_enable_x64",
True) and keras.config.set_floatx("float64"), and passes only float64 arrays. Both flags are
needed here: with jax_enable_x64 alone (Keras's default x64_mode "off", which caps op results to
32 bits) the LSTM's scan fails ("carry input float64, carry output float32"); with explicit_x64
alone jax.random.normal (the orthogonal recurrent initializer) fails on float32*float64. Keras
warns that the two flags "do not match"; that warning is silenced. The script asserts every
weight and output is float64, and the 1e-12 checks would catch any float32 step (float32 gives
~6e-8).

Versions used to make the committed fixtures: CPython 3.11.7, keras 3.16.0, jax 0.10.2 /
jaxlib 0.10.2 (CPU), numpy 2.4.6. The script prints the versions it ran with.
"""

import argparse
import os
import sys

os.environ["KERAS_BACKEND"] = "jax"
os.environ.setdefault("KERAS_X64_MODE", "explicit_x64")

import warnings  # noqa: E402

import numpy as np  # noqa: E402

import jax  # noqa: E402

jax.config.update("jax_enable_x64", True)
warnings.filterwarnings("ignore", message=".*does not match Keras's `x64_mode")
import keras  # noqa: E402

keras.config.set_floatx("float64")

I = 12  # input features
H = 8  # units
O = 12  # Dense outputs
T = 30  # steps
SCALE = 0.5
SEED_WEIGHTS = {"lstm": 1001, "gru": 1002}
SEED_X = {"lstm": 2001, "gru": 2002}

ROOT = os.path.abspath(os.path.join(os.path.dirname(__file__), "..", ".."))
OUT = os.path.join(ROOT, "tests", "fixtures", "seed001")


def build(kind):
    inp = keras.Input(shape=(None, I), dtype="float64")
    if kind == "lstm":
        rnn = keras.layers.LSTM(H, return_sequences=True, name="lstm")
    else:
        rnn = keras.layers.GRU(H, return_sequences=True, name="gru")  # reset_after=True default
    dense = keras.layers.Dense(O, name="dense")
    hs = rnn(inp)
    ys = dense(hs)
    model = keras.Model(inp, ys)
    states = keras.Model(inp, hs)  # shares the layer objects, hence the weights
    return model, states, rnn, dense


def set_random_weights(kind, rnn, dense):
    rng = np.random.default_rng(SEED_WEIGHTS[kind])
    weights = {}
    for layer, name in ((rnn, kind), (dense, "dense")):
        arrays = []
        for v in layer.weights:
            short = v.path.split("/")[-1]  # kernel, recurrent_kernel, bias
            a = rng.normal(0.0, SCALE, size=tuple(v.shape)).astype(np.float64)
            weights[f"{name}/{short}"] = a
            arrays.append(a)
        layer.set_weights(arrays)
    # read back what the framework holds
    for layer, name in ((rnn, kind), (dense, "dense")):
        for v in layer.weights:
            short = v.path.split("/")[-1]
            got = np.asarray(v.numpy())
            assert got.dtype == np.float64, (v.path, got.dtype)
            assert np.array_equal(got, weights[f"{name}/{short}"]), v.path
    return weights


def keras_run(kind):
    model, states, rnn, dense = build(kind)
    weights = set_random_weights(kind, rnn, dense)
    x = np.random.default_rng(SEED_X[kind]).uniform(-1.0, 1.0, size=(1, T, I))

    y = np.asarray(model.predict(x, verbose=0))
    h = np.asarray(states.predict(x, verbose=0))
    y_call = np.asarray(model(x))
    for a in (y, h, y_call):
        assert a.dtype == np.float64, a.dtype
    assert y.shape == (1, T, O) and h.shape == (1, T, H)

    # Step by step through the layer's own cell (framework code): gives c_t for LSTM.
    cell = rnn.cell
    hstate = keras.ops.zeros((1, H), dtype="float64")
    st = [hstate, keras.ops.zeros((1, H), dtype="float64")] if kind == "lstm" else [hstate]
    hs_step, cs_step = [], []
    for t in range(T):
        out, st = cell(keras.ops.convert_to_tensor(x[:, t, :], dtype="float64"), st)
        hs_step.append(np.asarray(out)[0])
        if kind == "lstm":
            cs_step.append(np.asarray(st[1])[0])
    hs_step = np.array(hs_step)
    assert hs_step.dtype == np.float64
    y_step = np.asarray(dense(keras.ops.convert_to_tensor(hs_step)))

    d = {
        "predict vs call (y)": np.max(np.abs(y - y_call)),
        "layer seq vs cell steps (h)": np.max(np.abs(h[0] - hs_step)),
        "predict vs Dense(cell h) (y)": np.max(np.abs(y[0] - y_step)),
    }
    for k, v in d.items():
        print(f"  {kind}: keras internal, {k}: max abs diff {v:.3e}")
        assert v < 1e-12, (kind, k, v)

    io = {"x": x[0], "y": y[0], "h": h[0]}
    if kind == "lstm":
        io["c"] = np.array(cs_step)
    return weights, io


def sigmoid(z):
    return 1.0 / (1.0 + np.exp(-z))


def numpy_forward(kind, w, x):
    """Documented Keras formulas (methods.md 3.1), from the npz arrays. Sanity check only."""
    K, R, b = w[f"{kind}/kernel"], w[f"{kind}/recurrent_kernel"], w[f"{kind}/bias"]
    h = np.zeros(H)
    c = np.zeros(H)
    hs, cs = [], []
    for t in range(x.shape[0]):
        if kind == "lstm":
            z = x[t] @ K + h @ R + b
            i, f, g, o = np.split(z, 4)
            c = sigmoid(f) * c + sigmoid(i) * np.tanh(g)
            h = sigmoid(o) * np.tanh(c)
            cs.append(c)
        else:
            xz, xr, xh = np.split(x[t] @ K + b[0], 3)
            rz, rr, rh = np.split(h @ R + b[1], 3)
            z = sigmoid(xz + rz)
            r = sigmoid(xr + rr)
            hh = np.tanh(xh + r * rh)
            h = z * h + (1.0 - z) * hh
        hs.append(h)
    hs = np.array(hs)
    out = {"h": hs, "y": hs @ w["dense/kernel"] + w["dense/bias"]}
    if kind == "lstm":
        out["c"] = np.array(cs)
    return out


def header(kind):
    cols = ["t"] + [f"x[{j}]" for j in range(I)] + [f"y[{j}]" for j in range(O)]
    cols += [f"h[{j}]" for j in range(H)]
    if kind == "lstm":
        cols += [f"c[{j}]" for j in range(H)]
    return cols


def csv_text(kind, io):
    lines = [",".join(header(kind))]
    blocks = ["x", "y", "h"] + (["c"] if kind == "lstm" else [])
    for t in range(T):
        row = [str(t)]
        for k in blocks:
            row += [repr(float(v)) for v in io[k][t]]
        lines.append(",".join(row))
    return "\n".join(lines) + "\n"


def parse_csv(kind, text):
    lines = text.strip("\n").split("\n")
    assert lines[0].split(",") == header(kind)
    rows = [[float(s) for s in line.split(",")] for line in lines[1:]]
    a = np.array(rows)
    assert a.shape[0] == T and np.array_equal(a[:, 0], np.arange(T))
    io = {"x": a[:, 1 : 1 + I], "y": a[:, 1 + I : 1 + I + O], "h": a[:, 1 + I + O : 1 + I + O + H]}
    if kind == "lstm":
        io["c"] = a[:, 1 + I + O + H :]
    return io


def main():
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--check", action="store_true",
                    help="recompute and compare with the committed fixtures; write nothing")
    args = ap.parse_args()
    print(f"python {sys.version.split()[0]}, keras {keras.__version__}, jax {jax.__version__}, "
          f"numpy {np.__version__}, backend {keras.backend.backend()}, floatx "
          f"{keras.config.floatx()}, x64_mode {keras.config.x64_mode()}")
    os.makedirs(OUT, exist_ok=True)
    ok = True
    for kind in ("lstm", "gru"):
        weights, io = keras_run(kind)
        text = csv_text(kind, io)
        npz_path = os.path.join(OUT, f"{kind}_weights.npz")
        csv_path = os.path.join(OUT, f"{kind}_io.csv")
        if args.check:
            with np.load(npz_path) as f:
                old_w = {k: f[k] for k in f.files}
            with open(csv_path) as f:
                old_io = parse_csv(kind, f.read())
            same_w = old_w.keys() == weights.keys() and all(
                np.array_equal(old_w[k], weights[k]) for k in weights)
            dev = max(np.max(np.abs(old_io[k] - io[k])) for k in io)
            print(f"  {kind}: committed weights identical: {same_w}; "
                  f"committed CSV vs this run max abs diff {dev:.3e}")
            ok &= same_w and dev < 1e-12
        else:
            np.savez(npz_path, **weights)
            with open(csv_path, "w") as f:
                f.write(text)
        # Sanity check on what is (now) on disk: round trip, then the numpy formulas.
        with np.load(npz_path) as f:
            w = {k: f[k] for k in f.files}
            for k, a in w.items():
                assert a.dtype == np.float64, (k, a.dtype)
                print(f"  {kind}: {os.path.basename(npz_path)} {k} {a.shape}")
        with open(csv_path) as f:
            disk = parse_csv(kind, f.read())
        if not args.check:
            for k in io:
                assert np.array_equal(disk[k], io[k]), f"CSV round trip not exact: {k}"
        ref = numpy_forward(kind, w, disk["x"])
        for k in ref:
            d = np.max(np.abs(ref[k] - disk[k]))
            print(f"  {kind}: sanity check numpy formulas vs fixture {k}: max abs diff {d:.3e}")
            assert d < 1e-12, (kind, k, d)
        print(f"  {kind}: h range [{disk['h'].min():.3f}, {disk['h'].max():.3f}], "
              f"y range [{disk['y'].min():.3f}, {disk['y'].max():.3f}]"
              + (f", c range [{disk['c'].min():.3f}, {disk['c'].max():.3f}]" if kind == "lstm" else ""))
    if args.check and not ok:
        sys.exit("fixtures differ from this run")
    print("ok")


if __name__ == "__main__":
    main()
