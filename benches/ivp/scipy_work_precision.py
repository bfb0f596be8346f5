#!/usr/bin/env python3
"""SciPy's side of the work-precision table in docs/performance.md (issue 17).

The same initial value problems as `tests/ivp/*.rnn` and `cargo bench --bench ivp`: Robertson,
HIRES and Van der Pol (mu = 1000, the Test Set's VDPOL), each solved at the same tolerances with
SciPy's Radau and BDF (implicit, given the analytic Jacobian) and DOP853 (explicit, only where the
problem is not stiff). For each run it prints the largest relative error of a component at the
end time against the Test Set for IVP Solvers' reference solution (University of Bari, release
2.4), the right-hand-side and Jacobian evaluations, and the wall time of the whole solve (median
of REPEATS runs, in this process, after one warm-up run).

    pip install scipy
    python3 benches/ivp/scipy_work_precision.py            # a few minutes
    REPEATS=1 python3 benches/ivp/scipy_work_precision.py  # quicker, noisier times
"""

import os
import statistics
import time

import numpy as np
import scipy
from scipy.integrate import solve_ivp

REPEATS = int(os.environ.get("REPEATS", "5"))


def rober(t, y):
    y1, y2, y3 = y
    return [-0.04 * y1 + 1e4 * y2 * y3, 0.04 * y1 - 1e4 * y2 * y3 - 3e7 * y2 * y2, 3e7 * y2 * y2]


def rober_jac(t, y):
    _, y2, y3 = y
    return [[-0.04, 1e4 * y3, 1e4 * y2], [0.04, -1e4 * y3 - 6e7 * y2, -1e4 * y2], [0.0, 6e7 * y2, 0.0]]


def hires(t, y):
    y1, y2, y3, y4, y5, y6, y7, y8 = y
    f7 = 280 * y6 * y8 - 1.81 * y7
    return [
        -1.71 * y1 + 0.43 * y2 + 8.32 * y3 + 0.0007,
        1.71 * y1 - 8.75 * y2,
        -10.03 * y3 + 0.43 * y4 + 0.035 * y5,
        8.32 * y2 + 1.71 * y3 - 1.12 * y4,
        -1.745 * y5 + 0.43 * y6 + 0.43 * y7,
        -280 * y6 * y8 + 0.69 * y4 + 1.71 * y5 - 0.43 * y6 + 0.69 * y7,
        f7,
        -f7,
    ]


def hires_jac(t, y):
    j = np.zeros((8, 8))
    j[0, 0], j[0, 1], j[0, 2] = -1.71, 0.43, 8.32
    j[1, 0], j[1, 1] = 1.71, -8.75
    j[2, 2], j[2, 3], j[2, 4] = -10.03, 0.43, 0.035
    j[3, 1], j[3, 2], j[3, 3] = 8.32, 1.71, -1.12
    j[4, 4], j[4, 5], j[4, 6] = -1.745, 0.43, 0.43
    j[5, 3], j[5, 4], j[5, 5], j[5, 6], j[5, 7] = 0.69, 1.71, -280 * y[7] - 0.43, 0.69, -280 * y[5]
    j[6, 5], j[6, 6], j[6, 7] = 280 * y[7], -1.81, 280 * y[5]
    j[7, 5], j[7, 6], j[7, 7] = -280 * y[7], 1.81, -280 * y[5]
    return j


EPS_VDP = 1e-6


def vdpol(t, y):
    return [y[1], ((1 - y[0] ** 2) * y[1] - y[0]) / EPS_VDP]


def vdpol_jac(t, y):
    return [[0.0, 1.0], [(-2 * y[0] * y[1] - 1) / EPS_VDP, (1 - y[0] ** 2) / EPS_VDP]]


# name, f, jac, y0, t_end, atol as a multiple of rtol, stiff, reference at t_end (Test Set for
# IVP Solvers, University of Bari: rober.f, hires.f and vdpol.f, each "computed using double
# precision RADAU" at rtol = atol = 1.1e-18 with uround 1.01e-19).
PROBLEMS = [
    ("Robertson", rober, rober_jac, [1.0, 0.0, 0.0], 1e11, 1e-6, True,
     [0.2083340149701255e-07, 0.8333360770334713e-13, 0.9999999791665050]),
    ("HIRES", hires, hires_jac, [1.0, 0, 0, 0, 0, 0, 0, 0.0057], 321.8122, 1e-4, False,
     [0.7371312573325668e-3, 0.1442485726316185e-3, 0.5888729740967575e-4, 0.1175651343283149e-2,
      0.2386356198831331e-2, 0.6238968252742796e-2, 0.2849998395185769e-2, 0.2850001604814231e-2]),
    ("VdP mu=1000", vdpol, vdpol_jac, [2.0, 0.0], 2.0, 1.0, True,
     [0.1706167732170483e+01, -0.8928097010247975e+00]),
]

RTOLS = [1e-4, 1e-6, 1e-8, 1e-10]


def solve(f, jac, y0, t_end, method, rtol, atol):
    kw = {"jac": jac} if method in ("Radau", "BDF") else {}
    return solve_ivp(f, (0.0, t_end), y0, method=method, rtol=rtol, atol=atol, **kw)


def main():
    print(f"scipy {scipy.__version__}, numpy {np.__version__}; wall time: median of {REPEATS} runs")
    print()
    print("| problem | method | rtol | atol | max rel. error | f evals | Jacobians | wall ms |")
    print("|---|---|---:|---:|---:|---:|---:|---:|")
    for name, f, jac, y0, t_end, atol_factor, stiff, ref in PROBLEMS:
        methods = ["Radau", "BDF"] + ([] if stiff else ["DOP853"])
        for method in methods:
            for rtol in RTOLS:
                atol = rtol * atol_factor
                sol = solve(f, jac, y0, t_end, method, rtol, atol)
                if not sol.success:
                    print(f"| {name} | {method} | {rtol:.0e} | {atol:.0e} | failed: {sol.message} | | | |")
                    continue
                times = []
                for _ in range(REPEATS):
                    start = time.perf_counter()
                    solve(f, jac, y0, t_end, method, rtol, atol)
                    times.append(time.perf_counter() - start)
                y = sol.y[:, -1]
                err = max(abs(a - b) / abs(b) for a, b in zip(y, ref))
                print(f"| {name} | {method} | {rtol:.0e} | {atol:.0e} | {err:.1e} | {sol.nfev} | {sol.njev} | "
                      f"{statistics.median(times) * 1e3:.1f} |")


if __name__ == "__main__":
    main()
