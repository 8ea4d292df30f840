"""Benchmark: the D-fit's refinement, scipy's ``trf`` against our compiled Levenberg-Marquardt.

Run by hand on a quiet machine::

    python benchmarks/bench_dfit.py [--repeat 3]

The refine calls are the real ones: every ``_Problem.refine`` call (data, start, order) made by
the D-K iteration of the thesis problem (link 2) and of the distillation column
(``bench_musyn.py``'s problems, five K-steps) and by the link-2 uncertainty cover
(``tests/robust/data``), recorded with the ``trf`` refinement the pipeline used before. Each
call is then refined from the same start by both methods, alternated ``--repeat`` times in this
one process; the best CPU time (``process_time``) of each call counts. Printed: the total times
and their ratio (target >= 2x), and the final costs -- their sums, the geometric mean of the
ratio LM / trf, and how many calls each method ends lower by more than 1e-6 relative (target:
LM no worse in aggregate).
"""

from __future__ import annotations

import os

for _var in ("OPENBLAS_NUM_THREADS", "OMP_NUM_THREADS", "MKL_NUM_THREADS"):
    os.environ.setdefault(_var, "1")

import argparse  # noqa: E402  (the thread limits must precede numpy)
import sys  # noqa: E402
import time  # noqa: E402
from pathlib import Path  # noqa: E402

import numpy as np  # noqa: E402

import robust.dfit  # noqa: E402
from robust import musyn, ucover  # noqa: E402

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT / "benchmarks"))
import bench_musyn  # noqa: E402


def recorded_calls():
    """(problem, start, order, source) of every refinement the pipeline makes on the problems."""
    calls = []
    source = [""]

    def record(problem, theta, order):
        calls.append((problem, np.array(theta), order, source[0]))
        return robust.dfit._Problem._refine_trf(problem, theta, order)

    original = robust.dfit._Problem.refine
    robust.dfit._Problem.refine = record
    try:
        for make in (bench_musyn.thesis_problem, bench_musyn.distillation_problem):
            problem = make()
            source[0] = problem["name"]
            musyn(problem["P"], problem["nmeas"], problem["ncon"], problem["blocks"], problem["omega"],
                  max_iterations=bench_musyn.K_STEPS, patience=bench_musyn.K_STEPS)
        data = np.load(ROOT / "tests" / "robust" / "data" / "link2_cover_target.npz")
        source[0] = "link-2 cover"
        ucover(1.0 + data["target"], np.ones(data["omega"].size), 3, omega=data["omega"])
    finally:
        robust.dfit._Problem.refine = original
    return calls


def timed(method, problem, theta, order):
    start = time.process_time()
    _, cost = method(problem, theta, order)
    return time.process_time() - start, cost


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--repeat", type=int, default=3, help="alternated runs; the best time counts (default 3)")
    args = parser.parse_args()
    print(f"load: {' '.join(f'{v:.2f}' for v in os.getloadavg())} (1, 5, 15 min)")
    methods = {"trf": robust.dfit._Problem._refine_trf, "LM": robust.dfit._Problem.refine}
    calls = recorded_calls()
    problem, theta, order, _ = calls[0]
    for method in methods.values():   # compile / load numba's cache outside the timing
        method(problem, theta, order)
    best = {name: np.full(len(calls), np.inf) for name in methods}
    cost = {name: np.empty(len(calls)) for name in methods}
    for _ in range(args.repeat):
        for i, (problem, theta, order, _) in enumerate(calls):
            for name, method in methods.items():
                elapsed, cost[name][i] = timed(method, problem, theta, order)
                best[name][i] = min(best[name][i], elapsed)
    sources = [c[3] for c in calls]
    for label in dict.fromkeys(sources):
        mask = np.array([s == label for s in sources])
        report(f"{label} ({mask.sum()} calls)", {n: b[mask] for n, b in best.items()},
               {n: c[mask] for n, c in cost.items()})
    ok = report(f"all ({len(calls)} calls)", best, cost)
    raise SystemExit(0 if ok else 1)


def report(label, best, cost) -> bool:
    t_trf, t_lm = best["trf"].sum(), best["LM"].sum()
    c_trf, c_lm = cost["trf"], cost["LM"]
    rel = 1e-6 * np.maximum(c_trf, c_lm)
    lower_lm, lower_trf = int(np.sum(c_lm < c_trf - rel)), int(np.sum(c_trf < c_lm - rel))
    geo = float(np.exp(np.mean(np.log(np.maximum(c_lm, 1e-300) / np.maximum(c_trf, 1e-300)))))
    ok = t_trf / t_lm >= 2 and c_lm.sum() <= c_trf.sum() * (1 + 1e-6)
    print(f"== {label}")
    print(f"   time trf {t_trf:7.3f} s, LM {t_lm:7.3f} s: LM {t_trf / t_lm:.1f}x faster")
    print(f"   cost sum trf {c_trf.sum():.6e}, LM {c_lm.sum():.6e}; geometric mean LM/trf {geo:.4f}; "
          f"lower by LM {lower_lm}, by trf {lower_trf}, equal {c_lm.size - lower_lm - lower_trf}")
    return ok


if __name__ == "__main__":
    main()
