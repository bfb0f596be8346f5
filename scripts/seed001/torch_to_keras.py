#!/usr/bin/env python3
"""Convert a PyTorch nn.LSTM / nn.GRU (+ nn.Linear head) state_dict to rnnc's Keras-layout npz.

The output has the same keys and layout as tests/fixtures/seed001/{lstm,gru}_weights.npz:
    K/kernel (I, 4H | 3H), K/recurrent_kernel (H, 4H | 3H),
    K/bias (4H,) for lstm | (2, 3H) for gru, dense/kernel (H, O), dense/bias (O,)
with K = lstm or gru, float64.

Mapping (../shared/reference/methods.md section 3.4; PyTorch matrices are (out, in), used as
W.x; Keras matrices are (in, out), used as x.W):
  LSTM  gate order is the same ([i f g o] = Keras [i f c o]), no reordering:
        kernel = weight_ih_l0.T, recurrent_kernel = weight_hh_l0.T,
        bias = bias_ih_l0 + bias_hh_l0 (Keras has one bias; the sum is exact in the formula,
        and a single float64 rounding of each element).
  GRU   PyTorch row blocks [r | z | n] -> Keras column blocks [z | r | h]:
        kernel = [W_iz; W_ir; W_in].T, recurrent_kernel = [W_hz; W_hr; W_hn].T,
        bias[0] = [b_iz, b_ir, b_in] (input), bias[1] = [b_hz, b_hr, b_hn] (recurrent).
        PyTorch's GRU is Keras's reset_after=True variant (r multiplies W_hn h + b_hn) and both
        use h' = z*h + (1-z)*n, so no other change is needed.
  Linear: dense/kernel = weight.T, dense/bias = bias.
Only single-layer, unidirectional cells with biases and no projection (proj_size=0) are accepted.

Input: a .pt/.pth file holding a state_dict (needs torch; loaded with weights_only=True), or an
.npz whose arrays are the state_dict's tensors under their state_dict names (numpy only), e.g.
made with  np.savez("sd.npz", **{k: v.double().numpy() for k, v in model.state_dict().items()}).
Keys may carry a module prefix ("rnn.weight_ih_l0", "head.weight"): the recurrent tensors are
found by their suffix, the head as the one remaining 2-D "weight" with its "bias" (or name them
with --rnn-prefix / --linear-prefix). The kind (lstm/gru) is inferred from weight_hh's shape
(4H x H or 3H x H) unless --kind is given.

Usage:
    python3 scripts/seed001/torch_to_keras.py IN.{pt,npz} OUT.npz [--kind lstm|gru]
        [--rnn-prefix rnn.] [--linear-prefix head.]
    python3 scripts/seed001/torch_to_keras.py --self-test
The self-test (numpy only) builds random PyTorch-layout arrays for both kinds, writes them as a
state_dict npz, converts with this tool, and checks a numpy forward pass written from PyTorch's
documented formulas against one written from Keras's (methods.md 3.1 / 3.3) to 1e-12 on every
step (h, c for LSTM, and the head's output). It also converts the committed Keras fixtures back
to PyTorch layout (LSTM: whole bias in bias_ih, zeros in bias_hh) and checks the PyTorch-formula
pass reproduces the fixture CSVs' y, h, c to 1e-12. If torch is importable it also checks real
torch.nn.LSTM/GRU/Linear in float64 against the converted Keras-formula pass.
"""

import argparse
import os
import sys
import tempfile

import numpy as np

ROOT = os.path.abspath(os.path.join(os.path.dirname(__file__), "..", ".."))
FIXTURES = os.path.join(ROOT, "tests", "fixtures", "seed001")
RNN_SUFFIXES = ("weight_ih_l0", "weight_hh_l0", "bias_ih_l0", "bias_hh_l0")


# ---------------------------------------------------------------------------- loading

def load_state_dict(path):
    """Return {name: float64 ndarray} from a .npz or a torch .pt/.pth state_dict."""
    if path.endswith(".npz"):
        with np.load(path) as f:
            return {k: np.asarray(f[k], dtype=np.float64) for k in f.files}
    try:
        import torch
    except ImportError:
        sys.exit(f"{path}: not an .npz, and torch is not installed to read it; save the "
                 "state_dict's tensors with np.savez instead (see --help)")
    sd = torch.load(path, map_location="cpu", weights_only=True)
    if hasattr(sd, "state_dict"):
        sd = sd.state_dict()
    return {k: v.detach().to(torch.float64).numpy() for k, v in sd.items()}


def find_parts(sd, rnn_prefix=None, linear_prefix=None):
    """Pick out the recurrent tensors and the Linear head's weight and bias."""
    if rnn_prefix is None:
        cands = sorted(k[: -len("weight_ih_l0")] for k in sd if k.endswith("weight_ih_l0"))
        if len(cands) != 1:
            sys.exit(f"expected one recurrent module (a key ending in weight_ih_l0), found "
                     f"{len(cands)}: {cands}; use --rnn-prefix")
        rnn_prefix = cands[0]
    extra = [k for k in sd if k.startswith(rnn_prefix) and k[len(rnn_prefix):] not in RNN_SUFFIXES]
    if extra:
        sys.exit(f"unsupported recurrent tensors {extra}: only single-layer, unidirectional cells "
                 "with biases and no projection are converted")
    missing = [s for s in RNN_SUFFIXES if rnn_prefix + s not in sd]
    if missing:
        sys.exit(f"missing {[rnn_prefix + s for s in missing]} (bias=False is not supported)")
    rnn = {s: sd[rnn_prefix + s] for s in RNN_SUFFIXES}
    if linear_prefix is None:
        cands = sorted(k[: -len("weight")] for k, v in sd.items()
                       if k.endswith("weight") and not k.startswith(rnn_prefix) and v.ndim == 2)
        if len(cands) != 1:
            sys.exit(f"expected one Linear head (a 2-D key ending in 'weight' outside the "
                     f"recurrent module), found {len(cands)}: {cands}; use --linear-prefix")
        linear_prefix = cands[0]
    for s in ("weight", "bias"):
        if linear_prefix + s not in sd:
            sys.exit(f"missing {linear_prefix + s}")
    return rnn, sd[linear_prefix + "weight"], sd[linear_prefix + "bias"]


def infer_kind(w_hh):
    g, r = divmod(w_hh.shape[0], w_hh.shape[1])
    if r == 0 and g == 4:
        return "lstm"
    if r == 0 and g == 3:
        return "gru"
    sys.exit(f"weight_hh_l0 has shape {w_hh.shape}: neither (4H, H) (LSTM) nor (3H, H) (GRU)")


# ---------------------------------------------------------------------------- conversion

def convert(rnn, lin_w, lin_b, kind):
    """PyTorch layout -> Keras layout, methods.md 3.4. Returns the npz dict."""
    w_ih, w_hh, b_ih, b_hh = (rnn[s] for s in RNN_SUFFIXES)
    H = w_hh.shape[1]
    G = 4 if kind == "lstm" else 3
    assert w_ih.shape[0] == G * H and w_hh.shape == (G * H, H), (w_ih.shape, w_hh.shape)
    assert b_ih.shape == (G * H,) and b_hh.shape == (G * H,)
    assert lin_w.shape[1] == H and lin_b.shape == (lin_w.shape[0],), (lin_w.shape, lin_b.shape)
    if kind == "lstm":
        out = {
            "lstm/kernel": w_ih.T,
            "lstm/recurrent_kernel": w_hh.T,
            "lstm/bias": b_ih + b_hh,
        }
    else:
        def reorder(a):  # blocks along axis 0: [r, z, n] -> [z, r, n]
            r, z, n = np.split(a, 3, axis=0)
            return np.concatenate([z, r, n], axis=0)
        out = {
            "gru/kernel": reorder(w_ih).T,
            "gru/recurrent_kernel": reorder(w_hh).T,
            "gru/bias": np.stack([reorder(b_ih), reorder(b_hh)]),
        }
    out["dense/kernel"] = lin_w.T
    out["dense/bias"] = lin_b
    return {k: np.ascontiguousarray(v, dtype=np.float64) for k, v in out.items()}


def keras_to_torch(w, kind):
    """Inverse, for the self-test only. LSTM's single bias goes wholly into bias_ih."""
    K, R, b = w[f"{kind}/kernel"], w[f"{kind}/recurrent_kernel"], w[f"{kind}/bias"]
    if kind == "lstm":
        rnn = {"weight_ih_l0": K.T, "weight_hh_l0": R.T, "bias_ih_l0": b.copy(),
               "bias_hh_l0": np.zeros_like(b)}
    else:
        def unorder(a):  # [z, r, n] -> [r, z, n]
            z, r, n = np.split(a, 3, axis=0)
            return np.concatenate([r, z, n], axis=0)
        rnn = {"weight_ih_l0": unorder(K.T), "weight_hh_l0": unorder(R.T),
               "bias_ih_l0": unorder(b[0]), "bias_hh_l0": unorder(b[1])}
    return rnn, w["dense/kernel"].T, w["dense/bias"]


# ---------------------------------------------------------------------------- forward passes

def sigmoid(z):
    return 1.0 / (1.0 + np.exp(-z))


def torch_forward(kind, rnn, lin_w, lin_b, x):
    """PyTorch's documented formulas (torch.nn.LSTM / torch.nn.GRU), h0 = c0 = 0."""
    w_ih, w_hh, b_ih, b_hh = (rnn[s] for s in RNN_SUFFIXES)
    H = w_hh.shape[1]
    h, c = np.zeros(H), np.zeros(H)
    hs, cs = [], []
    for xt in x:
        gi = w_ih @ xt + b_ih
        gh = w_hh @ h + b_hh
        if kind == "lstm":
            i, f, g, o = np.split(gi + gh, 4)  # [i f g o]
            i, f, g, o = sigmoid(i), sigmoid(f), np.tanh(g), sigmoid(o)
            c = f * c + i * g
            h = o * np.tanh(c)
            cs.append(c)
        else:
            i_r, i_z, i_n = np.split(gi, 3)  # [r z n]
            h_r, h_z, h_n = np.split(gh, 3)
            r = sigmoid(i_r + h_r)
            z = sigmoid(i_z + h_z)
            n = np.tanh(i_n + r * h_n)
            h = (1.0 - z) * n + z * h
        hs.append(h)
    hs = np.array(hs)
    out = {"h": hs, "y": hs @ lin_w.T + lin_b}
    if kind == "lstm":
        out["c"] = np.array(cs)
    return out


def keras_forward(kind, w, x):
    """Keras 3's formulas (keras/src/layers/rnn/{lstm,gru}.py, GRU reset_after=True), h0 = c0 = 0."""
    K, R, b = w[f"{kind}/kernel"], w[f"{kind}/recurrent_kernel"], w[f"{kind}/bias"]
    H = R.shape[0]
    h, c = np.zeros(H), np.zeros(H)
    hs, cs = [], []
    for xt in x:
        if kind == "lstm":
            i, f, g, o = np.split(xt @ K + h @ R + b, 4)  # [i f c o]
            c = sigmoid(f) * c + sigmoid(i) * np.tanh(g)
            h = sigmoid(o) * np.tanh(c)
            cs.append(c)
        else:
            x_z, x_r, x_h = np.split(xt @ K + b[0], 3)  # [z r h]
            r_z, r_r, r_h = np.split(h @ R + b[1], 3)
            z = sigmoid(x_z + r_z)
            r = sigmoid(x_r + r_r)
            hh = np.tanh(x_h + r * r_h)
            h = z * h + (1.0 - z) * hh
        hs.append(h)
    hs = np.array(hs)
    out = {"h": hs, "y": hs @ w["dense/kernel"] + w["dense/bias"]}
    if kind == "lstm":
        out["c"] = np.array(cs)
    return out


def max_diffs(a, b):
    return {k: float(np.max(np.abs(a[k] - b[k]))) for k in a}


# ---------------------------------------------------------------------------- self-test

def read_fixture_csv(path):
    with open(path) as f:
        head = f.readline().strip().split(",")
        a = np.array([[float(s) for s in line.split(",")] for line in f if line.strip()])
    cols = {}
    for j, name in enumerate(head):
        if name != "t":
            cols.setdefault(name.split("[")[0], []).append(j)
    return {k: a[:, js] for k, js in cols.items()}


def self_test():
    tol = 1e-12
    ok = True
    rng = np.random.default_rng(31)
    I, H, O, T = 12, 8, 12, 30
    x = rng.uniform(-1.0, 1.0, size=(T, I))
    with tempfile.TemporaryDirectory() as tmp:
        for kind, G in (("lstm", 4), ("gru", 3)):
            # A state_dict as saved from  nn.Module(rnn=nn.LSTM/GRU(I, H), head=nn.Linear(H, O))
            sd = {
                "rnn.weight_ih_l0": rng.normal(0, 0.5, (G * H, I)),
                "rnn.weight_hh_l0": rng.normal(0, 0.5, (G * H, H)),
                "rnn.bias_ih_l0": rng.normal(0, 0.5, G * H),
                "rnn.bias_hh_l0": rng.normal(0, 0.5, G * H),
                "head.weight": rng.normal(0, 0.5, (O, H)),
                "head.bias": rng.normal(0, 0.5, O),
            }
            sd_path = os.path.join(tmp, f"{kind}_sd.npz")
            out_path = os.path.join(tmp, f"{kind}_keras.npz")
            np.savez(sd_path, **sd)
            run([sd_path, out_path])  # the command-line path, kind and prefixes inferred
            with np.load(out_path) as f:
                w = {k: f[k] for k in f.files}
            shapes = {k: v.shape for k, v in w.items()}
            rnn, lin_w, lin_b = find_parts(load_state_dict(sd_path))
            ref = torch_forward(kind, rnn, lin_w, lin_b, x)
            got = keras_forward(kind, w, x)
            d = max_diffs(ref, got)
            good = max(d.values()) < tol
            ok &= good
            print(f"{kind}: converted {shapes}")
            print(f"{kind}: PyTorch-formula vs Keras-formula on converted weights, max abs diff "
                  + ", ".join(f"{k} {v:.3e}" for k, v in d.items()) + ("" if good else "  FAIL"))
            # Gate-order sanity: a wrong GRU reorder (or none) must be detected by this test.
            if kind == "gru":
                bad = dict(w)
                bad["gru/kernel"] = rnn["weight_ih_l0"].T
                bad["gru/recurrent_kernel"] = rnn["weight_hh_l0"].T
                bad["gru/bias"] = np.stack([rnn["bias_ih_l0"], rnn["bias_hh_l0"]])
                dbad = max(max_diffs(ref, keras_forward(kind, bad, x)).values())
                print(f"gru: (control) without the [r z n] -> [z r h] reorder the diff is {dbad:.3e}")
                ok &= dbad > 1e-3

            # The committed Keras fixtures, converted back to PyTorch layout.
            npz = os.path.join(FIXTURES, f"{kind}_weights.npz")
            csv = os.path.join(FIXTURES, f"{kind}_io.csv")
            if os.path.exists(npz) and os.path.exists(csv):
                with np.load(npz) as f:
                    kw = {k: f[k] for k in f.files}
                io = read_fixture_csv(csv)
                rnn2, lw2, lb2 = keras_to_torch(kw, kind)
                back = convert(rnn2, lw2, lb2, kind)
                assert all(np.array_equal(back[k], kw[k]) for k in kw), "round trip not exact"
                ref2 = torch_forward(kind, rnn2, lw2, lb2, io["x"])
                d2 = max_diffs(ref2, {k: io[k] for k in ref2})
                good = max(d2.values()) < tol
                ok &= good
                print(f"{kind}: PyTorch-formula pass on the Keras fixture (converted back) vs "
                      f"{os.path.basename(csv)}, max abs diff "
                      + ", ".join(f"{k} {v:.3e}" for k, v in d2.items()) + ("" if good else "  FAIL"))
            else:
                print(f"{kind}: fixtures not found in {FIXTURES}, skipped that check")

            try:
                import torch
            except ImportError:
                print(f"{kind}: torch not installed, real-torch check skipped")
            else:
                ok &= torch_check(torch, kind, sd, w, x, tol)
    print("self-test ok" if ok else "self-test FAILED")
    return ok


def torch_check(torch, kind, sd, w, x, tol):
    I, H, O = x.shape[1], sd["rnn.weight_hh_l0"].shape[1], sd["head.weight"].shape[0]
    cls = torch.nn.LSTM if kind == "lstm" else torch.nn.GRU
    rnn = cls(I, H, batch_first=True).double()
    head = torch.nn.Linear(H, O).double()
    with torch.no_grad():
        for s in RNN_SUFFIXES:
            getattr(rnn, s).copy_(torch.from_numpy(sd["rnn." + s]))
        head.weight.copy_(torch.from_numpy(sd["head.weight"]))
        head.bias.copy_(torch.from_numpy(sd["head.bias"]))
        hs, _ = rnn(torch.from_numpy(x)[None])
        ys = head(hs)
        real = {"h": hs[0].numpy(), "y": ys[0].numpy()}
        if kind == "lstm":  # c_t per step: run prefixes one step at a time through the module
            st, cs = None, []
            for t in range(x.shape[0]):
                _, st = rnn(torch.from_numpy(x[t : t + 1])[None], st)
                cs.append(st[1][0, 0].numpy().copy())
            real["c"] = np.array(cs)
    d = max_diffs(real, keras_forward(kind, w, x))
    good = max(d.values()) < tol
    print(f"{kind}: real torch {torch.__version__} (float64) vs Keras-formula on converted "
          "weights, max abs diff " + ", ".join(f"{k} {v:.3e}" for k, v in d.items())
          + ("" if good else "  FAIL"))
    return good


# ---------------------------------------------------------------------------- main

def run(argv):
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("input", nargs="?", help="state_dict as .pt/.pth (torch) or .npz")
    ap.add_argument("output", nargs="?", help="Keras-layout .npz to write")
    ap.add_argument("--kind", choices=("lstm", "gru"), help="default: inferred from weight_hh_l0")
    ap.add_argument("--rnn-prefix", help="state_dict prefix of the LSTM/GRU, e.g. 'rnn.'")
    ap.add_argument("--linear-prefix", help="state_dict prefix of the Linear head, e.g. 'head.'")
    ap.add_argument("--self-test", action="store_true", help="run the numpy self-test and exit")
    args = ap.parse_args(argv)
    if args.self_test:
        return 0 if self_test() else 1
    if not args.input or not args.output:
        ap.error("INPUT and OUTPUT are required (or --self-test)")
    rnn, lin_w, lin_b = find_parts(load_state_dict(args.input), args.rnn_prefix, args.linear_prefix)
    kind = args.kind or infer_kind(rnn["weight_hh_l0"])
    w = convert(rnn, lin_w, lin_b, kind)
    np.savez(args.output, **w)
    return 0


if __name__ == "__main__":
    sys.exit(run(sys.argv[1:]))
