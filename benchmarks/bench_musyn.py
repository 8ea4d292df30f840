"""Benchmark: ``robust.musyn`` against dkpy 0.1.9's D-K iteration, in the same run.

Run by hand on a quiet machine::

    python benchmarks/bench_musyn.py [--problem thesis|distillation|both] [--repeat 3] [--dkpy-jobs 1]
    python benchmarks/bench_musyn.py --dfit-against REV [--problem ...] [--repeat 3]

Issue 4 target: equal or lower mu on the same dense grid, and >= 10x faster, on

- the thesis problem (link 2): M_Q of (5.8) for Gn = (4.11), W1 = 1/(0.09 s + 1),
  W2 = (0.01 s + 0.5)/(0.005 s + 1), blocks [[1, 1], [1, 1]]; design grid 300 points,
  judged on 3,000 points, 1e-3..1e5 rad/s;
- the distillation column of Skogestad & Postlethwaite (2005), sec. 8.12.4, blocks
  [[1, 1], [1, 1], [2, 2]]; the book's 61-point grid, judged on 2,000 points, 1e-3..1e3 rad/s.

dkpy runs as the issue configures it: ``DkIterFixedOrder`` with ``HinfSynSlicot``,
``SsvLmiBisection`` and ``DScaleFitSlicot``, 4 iterations, fit order 4 (one K-step with
D = I and four with fitted D: five K-steps). Ours runs with its defaults and the same five
K-steps (``max_iterations=5``), its own dense check included in its time. Both are judged
by ``robust.mussv`` on the same dense grid. BLAS runs one thread for both (set below,
before numpy loads); ``--dkpy-jobs`` is dkpy's joblib pool for the mu LMIs (1: one core
like ours; -1: every core, dkpy's default). Ours is timed as the best of ``--repeat`` runs,
dkpy once (it takes minutes).

``--dfit-against REV`` (issue 13: the D-fit was 68 % of the D-K time) times our D-K iteration
instead with ``robust/dfit.py`` as of git revision REV against the working tree's, alternated
``--repeat`` times in one process: CPU time (``process_time``: on a shared machine less noisy
than wall time) of ``musyn`` and of the D-fits inside it, and the largest relative change of
any iteration's gamma and mu peak and of the dense-grid peak (target: <= 1e-6).
"""

from __future__ import annotations

import os

for _var in ("OPENBLAS_NUM_THREADS", "OMP_NUM_THREADS", "MKL_NUM_THREADS"):
    os.environ.setdefault(_var, "1")

import argparse  # noqa: E402  (the thread limits must precede numpy)
import importlib.util  # noqa: E402
import subprocess  # noqa: E402
import sys  # noqa: E402
import tempfile  # noqa: E402
import time  # noqa: E402
import warnings  # noqa: E402
from pathlib import Path  # noqa: E402

import control  # noqa: E402
import numpy as np  # noqa: E402

import ilcdata  # noqa: E402
from ilcbase.lti import freqresp  # noqa: E402
import robust.dksyn  # noqa: E402
import robust.dfit  # noqa: E402
from robust import coprime_factors, generalized_plant, lft_lower, musyn, mussv  # noqa: E402

K_STEPS = 5


def thesis_problem():
    Gn, W1, W2 = (ilcdata.load_model(n) for n in ("thesis-g2r", "thesis-w1", "thesis-w2"))
    P = generalized_plant(coprime_factors(Gn), W1, W2)
    return {"name": "thesis M_Q (5.8), link 2", "P": P, "nmeas": 1, "ncon": 1, "blocks": [[1, 1], [1, 1]],
            "omega": np.logspace(-3, 5, 300), "dense": np.logspace(-3, 5, 3000)}


def distillation_problem():
    """S&P (2005) sec. 8.12.4: G = G0/(75 s + 1), w_I = (s + 0.2)/(0.5 s + 1),
    w_P = (s/2 + 0.05)/(s + 1e-6). Inputs [d_I (2), w (2), u (2)], outputs
    [w_I u (2), w_P (G (u + d_I) + w) (2), -(G (u + d_I) + w) (2)]."""
    G0 = np.array([[87.8, -86.4], [108.2, -109.6]])
    A, B, C, D = (np.zeros((6, 6)) for _ in range(4))
    for i in range(2):
        g, p, q = i, 2 + i, 4 + i                       # G output i, w_P filter i, w_I filter i
        A[g, g], B[g, 0:2], B[g, 4:6] = -1 / 75, G0[i] / 75, G0[i] / 75
        A[p, p], A[p, g], B[p, 2 + i] = -1e-6, 1.0, 1.0  # w_P = 0.5 + (0.05 - 0.5e-6)/(s + 1e-6)
        A[q, q], B[q, 4 + i] = -2.0, 1.0                 # w_I = 2 - 3.6/(s + 2)
        C[i, q], D[i, 4 + i] = -3.6, 2.0
        C[2 + i, p], C[2 + i, g], D[2 + i, 2 + i] = 0.05 - 0.5e-6, 0.5, 0.5
        C[4 + i, g], D[4 + i, 2 + i] = -1.0, -1.0
    return {"name": "distillation column (S&P 2005, 8.12.4)", "P": control.ss(A, B, C, D), "nmeas": 2, "ncon": 2,
            "blocks": [[1, 1], [1, 1], [2, 2]], "omega": np.logspace(-3, 3, 61), "dense": np.logspace(-3, 3, 2000)}


def judge(P, K, blocks, dense) -> float:
    return mussv(freqresp(lft_lower(P, control.ss(K)), dense), blocks, dense).peak


def run_ours(problem, repeat):
    best, result = np.inf, None
    for _ in range(repeat):
        start = time.perf_counter()
        result = musyn(problem["P"], problem["nmeas"], problem["ncon"], problem["blocks"], problem["omega"],
                       max_iterations=K_STEPS, patience=K_STEPS)
        best = min(best, time.perf_counter() - start)
    return best, result


def run_dkpy(problem, jobs):
    import dkpy

    blocks = [dkpy.ComplexFullBlock(r, c) for r, c in problem["blocks"]]
    dk = dkpy.DkIterFixedOrder(
        controller_synthesis=dkpy.HinfSynSlicot(),
        structured_singular_value=dkpy.SsvLmiBisection(n_jobs=None if jobs == 1 else jobs),
        d_scale_fit=dkpy.DScaleFitSlicot(), n_iterations=K_STEPS - 1, fit_order=4)
    start = time.perf_counter()
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        K, _, mu, info, _ = dk.synthesize(problem["P"], problem["nmeas"], problem["ncon"], problem["omega"], blocks)
    elapsed = time.perf_counter() - start
    if K is None:
        raise SystemExit(f"dkpy returned no controller on the {problem['name']}")
    return elapsed, K, float(mu), [float(np.max(it.mu_omega)) for it in info]


def compare(problem, repeat, jobs) -> bool:
    print(f"== {problem['name']}: design grid {problem['omega'].size} points, judged on {problem['dense'].size}")
    ours_time, ours = run_ours(problem, repeat)
    ours_mu = judge(problem["P"], ours.controller, problem["blocks"], problem["dense"])
    print(f"ours: {ours_time:8.2f} s  mu {ours_mu:.6f}  (per K-step: "
          f"{', '.join(f'{it.mu_peak:.5f}' for it in ours.history)}; controller order {ours.controller.nstates})")
    dk_time, K, dk_mu_own, dk_history = run_dkpy(problem, jobs)
    dk_mu = judge(problem["P"], K, problem["blocks"], problem["dense"])
    print(f"dkpy: {dk_time:8.2f} s  mu {dk_mu:.6f}  (its own bound {dk_mu_own:.5f}; per iteration "
          f"{', '.join(f'{m:.5f}' for m in dk_history)}; controller order {K.nstates})")
    ratio = dk_time / ours_time
    ok = ours_mu <= dk_mu * (1 + 1e-9) and ratio >= 10
    print(f"speed-up {ratio:.1f}x; mu ours/dkpy = {ours_mu / dk_mu:.6f}  -> "
          f"{'target met' if ok else 'target NOT met'} (equal or lower mu, >= 10x)")
    return ok


def dfit_of(revision: str):
    """robust/dfit.py as of a git revision, imported as a separate module."""
    root = Path(__file__).resolve().parents[1]
    source = subprocess.run(["git", "show", f"{revision}:robust/dfit.py"], cwd=root, check=True,
                            capture_output=True, text=True).stdout
    path = Path(tempfile.mkdtemp()) / "dfit_baseline.py"
    path.write_text(source)
    spec = importlib.util.spec_from_file_location("dfit_baseline", path)
    module = importlib.util.module_from_spec(spec)
    sys.modules[spec.name] = module   # dataclasses look their module up while the class is built
    spec.loader.exec_module(module)
    return module


def timed_dk(problem, dfit):
    """CPU seconds of musyn and of the D-fits inside it, with ``dfit``'s iter_magnitude_fits."""
    spent = [0.0]

    def fits(*args, **kwargs):
        sequence = dfit.iter_magnitude_fits(*args, **kwargs)
        while True:
            start = time.process_time()
            fit = next(sequence, None)
            spent[0] += time.process_time() - start
            if fit is None:
                return
            yield fit

    robust.dksyn.iter_magnitude_fits = fits
    try:
        start = time.process_time()
        result = musyn(problem["P"], problem["nmeas"], problem["ncon"], problem["blocks"], problem["omega"],
                       max_iterations=K_STEPS, patience=K_STEPS)
        return time.process_time() - start, spent[0], result
    finally:
        robust.dksyn.iter_magnitude_fits = robust.dfit.iter_magnitude_fits


def compare_dfit(problem, revision, repeat) -> bool:
    print(f"== {problem['name']}: D-fit of {revision} against the working tree, {K_STEPS} K-steps, CPU time")
    versions = {revision: dfit_of(revision), "working tree": robust.dfit}
    best = {}
    for _ in range(repeat):
        for label, module in versions.items():
            total, fit, result = timed_dk(problem, module)
            if label not in best or total < best[label][0]:
                best[label] = (total, fit, result)
    (t0, f0, r0), (t1, f1, r1) = best[revision], best["working tree"]
    pairs = [(a.gamma, b.gamma) for a, b in zip(r0.history, r1.history)]
    pairs += [(a.mu_peak, b.mu_peak) for a, b in zip(r0.history, r1.history)] + [(r0.mu_peak_check, r1.mu_peak_check)]
    change = max(abs(b - a) / abs(a) for a, b in pairs) if len(r0.history) == len(r1.history) else float("inf")
    for label, (total, fit, _) in best.items():
        print(f"{label:>14}: musyn {total:6.2f} s, D-fit {fit:6.2f} s ({100 * fit / total:.0f} % of D-K)")
    print(f"D-K {t0 / t1:.2f}x, D-fit {f0 / f1:.2f}x faster; largest relative change of gamma / mu peaks "
          f"{change:.1e} (target <= 1e-6)")
    return change <= 1e-6


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--problem", choices=("thesis", "distillation", "both"), default="both")
    parser.add_argument("--repeat", type=int, default=3, help="runs of ours; the best time counts (default 3)")
    parser.add_argument("--dkpy-jobs", type=int, default=1, help="dkpy's joblib pool for the mu LMIs (default 1)")
    parser.add_argument("--dfit-against", metavar="REV", help="time our D-K with robust/dfit.py of git REV instead")
    args = parser.parse_args()
    print(f"load: {' '.join(f'{v:.2f}' for v in os.getloadavg())} (1, 5, 15 min)")
    problems = {"thesis": [thesis_problem], "distillation": [distillation_problem],
                "both": [thesis_problem, distillation_problem]}[args.problem]
    if args.dfit_against:
        results = [compare_dfit(make(), args.dfit_against, args.repeat) for make in problems]
    else:
        results = [compare(make(), args.repeat, args.dkpy_jobs) for make in problems]
    raise SystemExit(0 if all(results) else 1)


if __name__ == "__main__":
    main()
