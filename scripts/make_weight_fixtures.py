#!/usr/bin/env python3
"""Writes the small weights files of tests/weights/ with numpy (tests/weights.rs reads them).

Run from the repository root: python3 scripts/make_weight_fixtures.py
The files are committed; run this again only to change them.
"""

import json
import os
import struct

import numpy as np

OUT = os.path.join(os.path.dirname(__file__), "..", "tests", "weights")


def main():
    os.makedirs(OUT, exist_ok=True)
    # Scalar params of tests/weights.rs's circuit, as numpy.savez writes them (stored entries),
    # one a 0-d array, one of shape (1,) in float32.
    np.savez(os.path.join(OUT, "scalars.npz"), gain=np.float64(2.5), **{"osc/bias": np.array([0.25], dtype="<f4")})
    # Deflated entries and every dtype the reader takes.
    np.savez_compressed(
        os.path.join(OUT, "dtypes.npz"),
        f8=np.array([1.5, -2.0], dtype="<f8"),
        f4=np.array([1.5, -2.0], dtype="<f4"),
        i8=np.array([7, -3], dtype="<i8"),
        i4=np.array([7, -3], dtype="<i4"),
        **{"lstm/kernel": np.arange(6, dtype="<f8").reshape(2, 3)},
    )
    # Fortran order: the reader gives row-major [[0, 1, 2], [3, 4, 5]].
    np.save(os.path.join(OUT, "fortran.npy"), np.asfortranarray(np.arange(6, dtype="<f8").reshape(2, 3)))
    # Big-endian: refused.
    np.save(os.path.join(OUT, "big_endian.npy"), np.array([1.0, 2.0], dtype=">f8"))
    # A safetensors file written by hand (the format is an 8-byte header length, a JSON header,
    # the data), so that the script needs numpy only.
    kernel = np.arange(6, dtype="<f8").reshape(2, 3).tobytes()
    bias = np.array([0.5, -0.5, 1.0], dtype="<f4").tobytes()
    header = {
        "lstm/kernel": {"dtype": "F64", "shape": [2, 3], "data_offsets": [0, len(kernel)]},
        "lstm/bias": {"dtype": "F32", "shape": [3], "data_offsets": [len(kernel), len(kernel) + len(bias)]},
    }
    text = json.dumps(header, separators=(",", ":")).encode()
    text += b" " * ((8 - len(text) % 8) % 8)
    with open(os.path.join(OUT, "lstm.safetensors"), "wb") as f:
        f.write(struct.pack("<Q", len(text)) + text + kernel + bias)


if __name__ == "__main__":
    main()
