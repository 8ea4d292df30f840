"""Benchmark: the digital design (``design_rilc(..., dt=0.004)``) beside the continuous one, same run.

Run by hand on a quiet machine::

    python benchmarks/bench_digital.py [--repeat 1] [--dt 0.004]

The thesis link-2 problem (Gn = (4.11), W1 = 1/(0.09 s + 1), W2 = (0.01 s + 0.5)/(0.005 s + 1)),
each design with its defaults (D-K iteration, BSPA reduction within 2 %), timed as the best
of ``--repeat`` runs. Printed for each: the wall time, the robust performance peak of the full
and of the reduced controller in the design's own domain (continuous: on the j-axis;
digital: on the unit circle), the order, and the figures that matter on the rig: the
controller as it runs at dt (the continuous one discretized by Tustin, as ``ilc export``
does) in the sampled-data loop with the ZOH plant, nominal (4.11) and true (4.5): largest
|z| and the robust performance peak on the unit circle. The last line gives the time ratio
digital / continuous. No peer is timed: neither python-control nor dkpy designs discrete
mu-synthesis controllers.
"""

from __future__ import annotations

import os

for _var in ("OPENBLAS_NUM_THREADS", "OMP_NUM_THREADS", "MKL_NUM_THREADS"):
    os.environ.setdefault(_var, "1")

import argparse  # noqa: E402  (the thread limits must precede numpy)
import time  # noqa: E402

import ilcdata  # noqa: E402
from robust import design_rilc, sampled_loop  # noqa: E402


def run(dt, repeat):
    Gn, W1, W2 = (ilcdata.load_model(n) for n in ("thesis-g2r", "thesis-w1", "thesis-w2"))
    best, design = float("inf"), None
    for _ in range(repeat):
        start = time.perf_counter()
        design = design_rilc(Gn, W1, W2, dt=dt)
        best = min(best, time.perf_counter() - start)
    return best, design


def report(label, seconds, design, dt):
    Gn, G, W1, W2 = (ilcdata.load_model(n) for n in ("thesis-g2r", "thesis-g2", "thesis-w1", "thesis-w2"))
    domain = "unit circle" if design.dt else "j-axis"
    print(f"{label}: {seconds:8.2f} s  mu full {design.mu_peak_full:.4f}, used {design.mu_peak:.4f} (order "
          f"{design.controller.nstates}, {domain}); D-K iterations {len(design.synthesis.history)}")
    for name, plant in (("nominal (4.11)", Gn), ("true (4.5)", G)):
        loop = sampled_loop(design.controller, plant, dt, W1, W2)
        print(f"    at {dt * 1000:g} ms with {name}: largest |z| {loop.max_pole:.4f} "
              f"({'stable' if loop.stable else 'UNSTABLE'}), RP peak on the unit circle {loop.rp_peak:.4f}, "
              f"min |1 + L| {loop.modulus_margin:.3f}")


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--repeat", type=int, default=1, help="runs of each design; the best time counts")
    parser.add_argument("--dt", type=float, default=0.004, help="sample time of the digital design (default 0.004)")
    args = parser.parse_args()
    print(f"load: {os.getloadavg()[0]:.2f} (1 min average), BLAS threads {os.environ['OPENBLAS_NUM_THREADS']}")
    t_cont, continuous = run(None, args.repeat)
    t_dig, digital = run(args.dt, args.repeat)
    report("continuous", t_cont, continuous, args.dt)
    report(f"digital {args.dt * 1000:g} ms", t_dig, digital, args.dt)
    print(f"time ratio digital / continuous = {t_dig / t_cont:.2f}; mu (used) digital / continuous = "
          f"{digital.mu_peak / continuous.mu_peak:.4f}")


if __name__ == "__main__":
    main()
