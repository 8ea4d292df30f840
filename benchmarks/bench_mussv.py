"""Benchmark: ``robust.mussv`` against dkpy's ``SsvLmiBisection`` on the same frequency data.

Run by hand on a quiet machine::

    python benchmarks/bench_mussv.py [--frequencies 1000] [--repeat 3] [--dkpy-jobs 1]

Issue 3 target: the mu upper bound over 1,000 frequencies >= 100x faster than dkpy's
``SsvLmiBisection`` with the same bound to 1e-4 relative, for

- the thesis M1 of (5.5): thesis controller on Gn (4.11) with W1 = 1/(0.09 s + 1) and
  W2 (5.10), two 1x1 complex blocks, 1e-3..1e5 rad/s;
- a 4x4 MIMO structure with two scalar and one 2x2 full block: robust performance of the
  distillation column with the inverse-based controller (Skogestad & Postlethwaite 2005,
  sec. 8.11.3; mu_RP = 5.77 printed), 1e-3..1e3 rad/s.

dkpy runs with its default solver settings (Clarabel at 1e-9, bisection rtol 1e-4, atol 1e-5;
``--dkpy-rtol``/``--dkpy-atol`` change the bisection) on one process (``--dkpy-jobs 1``) so that both sides use one core; ``--dkpy-jobs -1`` lets joblib
use every core. Ours is timed as the best of ``--repeat`` runs; dkpy once (it takes minutes).
Where the two differ by more than 1e-4, the script reports our lower bound there: when it
equals our upper bound, mu is known exactly and the difference is dkpy's bisection and LMI
strictness margin.
"""

from __future__ import annotations

import argparse
import time
import warnings

import numpy as np

import ilcdata
from ilcbase.lti import freqresp
from robust import mussv


def thesis_m1(omega: np.ndarray) -> np.ndarray:
    """M1 of (5.5) for the thesis controller on (4.11), as frequency data (n, 2, 2)."""
    Gn, C = ilcdata.load_model("thesis-g2r"), ilcdata.load_model("thesis-controller")
    W1, W2 = ilcdata.load_model("thesis-w1"), ilcdata.load_model("thesis-w2")
    L = freqresp(C, omega)[:, 0, 0] * freqresp(Gn, omega)[:, 0, 0]
    a, b = freqresp(W2, omega)[:, 0, 0] * L / (1 + L), freqresp(W1, omega)[:, 0, 0] / (1 + L)
    return np.stack([np.stack([-a, a], -1), np.stack([-b, b], -1)], 1)


def distillation_rp(omega: np.ndarray) -> np.ndarray:
    """N of the distillation column's robust-performance test, (n, 4, 4) (S&P 2005, sec. 8.11.3)."""
    G0 = np.array([[87.8, -86.4], [108.2, -109.6]])
    s = 1j * omega[:, None, None]
    G = G0 / (75 * s + 1)
    K = 0.7 * (75 * s + 1) / s * np.linalg.inv(G0)
    S = np.linalg.inv(np.eye(2) + G @ K)
    TI = K @ G @ np.linalg.inv(np.eye(2) + K @ G)
    WI, WP = (s + 0.2) / (0.5 * s + 1), (s / 2 + 0.05) / s
    return np.block([[WI * TI, WI * K @ S], [WP * S @ G, WP * S]])


def time_ours(M, blocks, omega, repeat: int):
    best, result = float("inf"), None
    for _ in range(repeat):
        start = time.perf_counter()
        result = mussv(M, blocks, omega)
        best = min(best, time.perf_counter() - start)
    return best, result


def time_dkpy(M, blocks, args):
    import dkpy

    solver = dkpy.SsvLmiBisection(n_jobs=None if args.dkpy_jobs == 1 else args.dkpy_jobs,
                                  bisection_rtol=args.dkpy_rtol, bisection_atol=args.dkpy_atol)
    start = time.perf_counter()
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")   # dkpy warns when a bisection start had to be raised
        mu, _, _, info = solver.compute_ssv(np.moveaxis(M, 0, -1), blocks)
    elapsed = time.perf_counter() - start
    if mu is None or np.any([m is None for m in np.atleast_1d(mu)]):
        raise RuntimeError(f"dkpy failed: {info.get('status')}")
    return elapsed, np.asarray(mu, dtype=float)


def compare(name: str, M, blocks, omega, args) -> None:
    ours_time, ours = time_ours(M, blocks, omega, args.repeat)
    try:
        dkpy_time, theirs = time_dkpy(M, blocks, args)
    except BaseException as exc:   # Clarabel's Rust panics surface as BaseException, not Exception
        if isinstance(exc, KeyboardInterrupt):
            raise
        print(f"\n{name}: robust.mussv {ours_time:.3f} s (peak {ours.peak:.6f}); dkpy failed: "
              f"{type(exc).__name__}: {str(exc).splitlines()[0] if str(exc) else ''}")
        return
    relative = theirs / ours.upper - 1.0
    far = np.abs(relative) > 1e-4
    print(f"\n{name}: {omega.size} frequencies, blocks {blocks}")
    print(f"  robust.mussv       {ours_time:9.3f} s   peak {ours.peak:.6f} at {ours.peak_frequency:.4g} rad/s, "
          f"max gap to lower bound {ours.gap.max():.1e}, max D-scaling gap {ours.dscale_gap.max():.1e}")
    print(f"  dkpy SsvLmiBisection {dkpy_time:7.3f} s   peak {theirs.max():.6f}")
    print(f"  speed-up {dkpy_time / ours_time:.0f}x; upper bounds: max |dkpy/ours - 1| = {np.abs(relative).max():.2e}, "
          f"median {np.median(np.abs(relative)):.1e}, {100 * np.mean(~far):.1f} % within 1e-4, "
          f"dkpy below ours by at most {max(0.0, -relative.min()):.1e}")
    resolved = ours.upper >= args.dkpy_atol / args.dkpy_rtol
    if resolved.any():
        print(f"  where mu >= {args.dkpy_atol / args.dkpy_rtol:g} (dkpy's bisection atol <= rtol * mu): "
              f"max |dkpy/ours - 1| = {np.abs(relative[resolved]).max():.2e}, "
              f"{100 * np.mean(np.abs(relative[resolved]) <= 1e-4):.1f} % within 1e-4")
    if far.any():
        exact = ours.gap[far] <= 1e-9
        print(f"  at the {far.sum()} frequencies beyond 1e-4, our lower bound equals our upper bound to 1e-9 at "
              f"{exact.sum()} (mu known exactly there; dkpy is above it by up to {relative[far].max():.1e})")


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--frequencies", type=int, default=1000)
    parser.add_argument("--repeat", type=int, default=3)
    parser.add_argument("--dkpy-jobs", type=int, default=1, help="joblib processes of dkpy (-1: all cores)")
    parser.add_argument("--dkpy-rtol", type=float, default=1e-4, help="dkpy bisection rtol (its default 1e-4)")
    parser.add_argument("--dkpy-atol", type=float, default=1e-5, help="dkpy bisection atol (its default 1e-5)")
    args = parser.parse_args()
    w_thesis = np.logspace(-3, 5, args.frequencies)
    compare("thesis M1 (5.5)", thesis_m1(w_thesis), [[1, 1], [1, 1]], w_thesis, args)
    w_mimo = np.logspace(-3, 3, args.frequencies)
    compare("distillation column RP, 4x4", distillation_rp(w_mimo), [[1, 1], [1, 1], [2, 2]], w_mimo, args)


if __name__ == "__main__":
    main()
