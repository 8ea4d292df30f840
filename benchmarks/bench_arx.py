"""Benchmark: the ARX order sweep against sippy-unipi and one max-order lstsq; OE and BJ against sippy-unipi.

Run by hand on a quiet machine (``pip install ".[bench]"`` first)::

    OPENBLAS_NUM_THREADS=1 python benchmarks/bench_arx.py [--samples 10000] [--orders 15] [--repeat 7]
        [--pem-orders 2,3,4] [--pem-samples 2000]

Data: a 10,000-sample (40 s) closed-loop record of the virtual rig, link 2 (truth (4.5),
PD of sec. 4.2, measurement noise 0.02 deg, seeded), square-wave set-point; ARX from r to y
with na = nb = n, nk = 1 for n = 1..15 (sippy-unipi: ``ARX_orders=[n, n, 0]``, its delay
counts from one sample, so the same model and the same rows t >= n).

Timed in the same run, best of ``--repeat`` interleaved runs (sippy: best of 2, it takes seconds):
- ours: ``sysid.arx_sweep`` (regressor, one QR, per-order updates, covariances);
- sippy-unipi: ``system_identification(y, u, "ARX", ARX_orders=[n, n, 0])`` for each n;
- lstsq: building the order-15 regressor and one ``numpy.linalg.lstsq``.
Targets (issue 2): sweep >= 30x faster than sippy-unipi, within 2x of the single lstsq, and
coefficients equal to sippy-unipi's to 1e-6 relative.

Prediction-error fits (issue 10), same run: the closed loop T(z) from r to y of an 8 s record
(2,000 samples, as the bundled ones; noise 0.02 deg) by OE [nb nf nk] = [n n 1] and BJ
[n 2 2 n 1] for each n of ``--pem-orders``: ours ``sysid.oe`` / ``sysid.bj`` (Steiglitz-McBride
start, Levenberg-Marquardt; best of ``--repeat``) and sippy-unipi's ``system_identification(y,
u, "OE", OE_orders=[n, n, 0])`` / ``"BJ", BJ_orders=[n, 2, 2, n, 0]`` (its delay counts from one
sample; one run, it takes seconds). Fit (4.3) of each model's simulation on the estimation
record and on a validation record (varying square wave, another noise seed).
"""

from __future__ import annotations

import argparse
import contextlib
import io
import time

import numpy as np

import ilcdata
from ilcdata.reference import PD_GAINS
import control

from sysid import PDController, VirtualRig, arx_sweep, bj, fit_percent, oe, simulate, square_wave, varying_square_wave


def record(samples: int, seed: int = 2024, varying: bool = False):
    plant = ilcdata.load_model("thesis-g2")
    rig = VirtualRig(plant, PDController(**PD_GAINS[2]), noise_std=0.02, seed=seed)
    if varying:
        _, r = varying_square_wave(samples * 0.004, 0.004, rig.settling_time(), seed=seed)
    else:
        _, r = square_wave(samples * 0.004, 0.004)
    return rig.run(r)


def best_times(functions, repeat: int) -> list[float]:
    """Best wall time of each function, the runs interleaved so all see the same machine load."""
    best = [float("inf")] * len(functions)
    for _ in range(repeat):
        for k, function in enumerate(functions):
            start = time.perf_counter()
            function()
            best[k] = min(best[k], time.perf_counter() - start)
    return best


def single_lstsq(y, u, n):
    t0 = n
    columns = [-y[t0 - i: y.size - i] for i in range(1, n + 1)] + [u[t0 - i: u.size - i] for i in range(1, n + 1)]
    return np.linalg.lstsq(np.column_stack(columns), y[t0:], rcond=None)[0]


def sippy_sweep(y, u, orders):
    import sippy_unipi

    models = {}
    with contextlib.redirect_stdout(io.StringIO()):
        for n in orders:
            models[n] = sippy_unipi.system_identification(y, u, "ARX", ARX_orders=[n, n, 0])
    return models


def coefficient_error(ours, theirs) -> float:
    """Largest relative difference of (a, b) over the orders, relative to each vector's size."""
    worst = 0.0
    for n, model in theirs.items():
        a = np.asarray(model.DENOMINATOR[0][0], float).ravel()
        b = np.asarray(model.NUMERATOR[0][0], float).ravel()
        mine_a, mine_b = ours[n].a, ours[n].b
        worst = max(worst, np.max(np.abs(mine_a - a)) / np.max(np.abs(a)),
                    np.max(np.abs(mine_b - b[: mine_b.size])) / np.max(np.abs(b)))
    return float(worst)


def _sippy_pem(y, u, method, n):
    import sippy_unipi

    orders = {"OE": {"OE_orders": [n, n, 0]}, "BJ": {"BJ_orders": [n, 2, 2, n, 0]}}[method]
    with contextlib.redirect_stdout(io.StringIO()):
        model = sippy_unipi.system_identification(y, u, method, **orders)
    return control.tf(model.G.num[0][0], model.G.den[0][0], 0.004)


def _fits(model, records) -> list[float]:
    out = []
    for rec in records:
        yhat = simulate(model, rec.r)
        out.append(fit_percent(rec.y, yhat) if np.all(np.isfinite(yhat)) else float("nan"))
    return out


def pem_section(samples: int, orders, repeat: int) -> None:
    est, val = record(samples, seed=2025), record(samples, seed=2026, varying=True)
    y, u = est.y, est.r
    print(f"\nprediction error, T(z) from r to y: {est.n} samples, validation {val.n} samples (varying square wave)")
    print(f"{'fit':>4} {'n':>3}  {'ours ms':>9}  {'sippy ms':>10}  {'speed-up':>8}  {'ours est/val %':>17}  "
          f"{'sippy est/val %':>17}")
    for method, ours_fit in (("OE", lambda n: oe(y, u, n, n, 1, dt=est.dt)),
                             ("BJ", lambda n: bj(y, u, n, 2, 2, n, 1, dt=est.dt))):
        for n in orders:
            t_ours = best_times([lambda: ours_fit(n)], repeat)[0]
            ours = ours_fit(n).model
            start = time.perf_counter()
            theirs = _sippy_pem(y, u, method, n)
            t_sippy = time.perf_counter() - start
            fo, ft = _fits(ours, (est, val)), _fits(theirs, (est, val))
            print(f"{method:>4} {n:>3}  {t_ours * 1e3:9.1f}  {t_sippy * 1e3:10.1f}  {t_sippy / t_ours:8.1f}x  "
                  f"{fo[0]:8.3f}/{fo[1]:8.3f}  {ft[0]:8.3f}/{ft[1]:8.3f}")


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--samples", type=int, default=10_000)
    parser.add_argument("--orders", type=int, default=15)
    parser.add_argument("--repeat", type=int, default=15)
    parser.add_argument("--pem-orders", default="2,3,4", help="orders n of the OE and BJ fits, comma-separated")
    parser.add_argument("--pem-samples", type=int, default=2000)
    args = parser.parse_args()
    rec = record(args.samples)
    y, u = rec.y, rec.r
    orders = range(1, args.orders + 1)

    ours = arx_sweep(y, u, orders, dt=rec.dt)
    t_ours, t_lstsq = best_times([lambda: arx_sweep(y, u, orders, dt=rec.dt),
                                  lambda: single_lstsq(y, u, args.orders)], args.repeat)
    start = time.perf_counter()
    theirs = sippy_sweep(y, u, orders)
    t_sippy = time.perf_counter() - start
    start = time.perf_counter()
    sippy_sweep(y, u, orders)
    t_sippy = min(t_sippy, time.perf_counter() - start)

    lstsq_error = np.max(np.abs(ours[args.orders].parameters - single_lstsq(y, u, args.orders)))
    print(f"data: {rec.n} samples, virtual rig link 2, ARX r -> y, orders 1..{args.orders}, nk = 1")
    print(f"ours  arx_sweep             {t_ours * 1e3:9.2f} ms")
    print(f"numpy lstsq (order {args.orders} only) {t_lstsq * 1e3:9.2f} ms")
    print(f"sippy-unipi ARX sweep       {t_sippy * 1e3:9.2f} ms")
    print(f"speed-up over sippy-unipi   {t_sippy / t_ours:9.1f} x   (target >= 30)")
    print(f"time / single lstsq         {t_ours / t_lstsq:9.2f}     (target <= 2)")
    print(f"coefficients vs sippy-unipi {coefficient_error(ours, theirs):9.2e}  relative (target <= 1e-6)")
    print(f"order {args.orders} vs lstsq          {lstsq_error:9.2e}  absolute")
    pem_section(args.pem_samples, [int(n) for n in args.pem_orders.split(",")], max(3, args.repeat // 5))


if __name__ == "__main__":
    main()
