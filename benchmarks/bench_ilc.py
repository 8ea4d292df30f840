"""Benchmark: the ILC simulators against per-trial / per-step reference integrations.

Run by hand on a quiet machine::

    python benchmarks/bench_ilc.py [--repeat 3] [--adaptive-trials 30]

Robust ILC (issue 5 target: >= 20x faster, same errors to 1e-8): 30 trials of 5,001 samples
(4 ms, 20 s) of the thesis controller on (1 + 0.5 W2) Gn with W1 = 1/(0.09 s + 1).
- ours: ``ilc.robust_ilc`` end to end (sampling the loop, 30 trials, the (5.2) limit and the
  contraction factor included);
- python-control: the same trials, each trial two ``forced_response`` runs of the closed
  loop's channels plus one of W1, on ``c2d`` systems (FOH for y_d, ZOH for V and W1), which
  is what the simulator's default holds mean.

Adaptive ILC (target: >= 10x faster, same errors to 1e-4 relative): 30 trials of the circle of
sec. 6.2 (5,000 control periods of 4 ms) with the thesis gains on the default arm.
- ours: ``ilc.adaptive_ilc`` with its RK4 kernel at 1 ms;
- scipy: the same controller with ``scipy.integrate.solve_ivp`` (RK45, rtol 1e-10) over each
  control period on the numpy model ``ActuatedArm.derivative``.
"""

from __future__ import annotations

import argparse
import time

import control
import numpy as np

import ilcdata
from ilc import adaptive_ilc, finite_response, robust_ilc, sampled_loop, sine_reference


def best_times(functions, repeat: int):
    """Best wall time and last result of each function, runs interleaved to share the load."""
    best, results = [float("inf")] * len(functions), [None] * len(functions)
    for _ in range(repeat):
        for k, function in enumerate(functions):
            start = time.perf_counter()
            results[k] = function()
            best[k] = min(best[k], time.perf_counter() - start)
    return best, results


def forced_response_trials(G, C, W1, yd, dt, K):
    one = control.ss([], [], [], [[1.0]])
    S = control.feedback(one, control.ss(C) * control.ss(G))
    e_r, u_r = (control.c2d(s, dt, "foh") for s in (S, control.ss(C) * S))
    e_v, u_v = (control.c2d(s, dt, "zoh") for s in (-control.ss(G) * S, S))
    W = control.c2d(control.ss(W1), dt, "zoh")
    t = np.arange(yd.size) * dt

    def sim(sys, u):
        return np.asarray(control.forced_response(sys, t, u).outputs).reshape(-1)

    from_r_e, from_r_u = sim(e_r, yd), sim(u_r, yd)
    V, errors = np.zeros(yd.size), []
    for _ in range(K):
        e, u = from_r_e + sim(e_v, V), from_r_u + sim(u_v, V)
        errors.append(e)
        V = sim(W, u)
    return np.array(errors)


def robust_half(repeat: int) -> None:
    Gn, C, W2, W1 = (ilcdata.load_model(n) for n in ("thesis-g2r", "thesis-controller", "thesis-w2", "thesis-w1"))
    G = (1 + 0.5 * W2) * Gn
    _, yd = sine_reference(dt=0.004)
    (ours, trials, theirs), (r_ours, r_trials, r_theirs) = best_times(
        [lambda: robust_ilc(G, C, W1, yd, 0.004, 30).errors, lambda: trials_only(G, C, W1, yd, 0.004, 30),
         lambda: forced_response_trials(G, C, W1, yd, 0.004, 30)], repeat)
    diff = max(np.max(np.abs(r - r_theirs)) for r in (r_ours, r_trials)) / np.max(np.abs(r_theirs))
    print(f"robust ILC, 30 trials x {yd.size} samples: forced_response {theirs:.3f} s; ours end to end "
          f"(with the (5.2) limit and |W1 S_G|) {ours:.3f} s, ratio {theirs / ours:.1f}x; ours trials only "
          f"(sampling + 30 trials) {trials:.3f} s, ratio {theirs / trials:.1f}x (target >= 20x); "
          f"max |e diff| / max |e| = {diff:.2e} (target <= 1e-8)")


def trials_only(G, C, W1, yd, dt, K):
    """The trial part of robust_ilc through the public pieces: sample once, then K trials."""
    loop, learn = sampled_loop(G, C, dt, yd.size), finite_response(W1, dt, yd.size, "zoh")
    from_r, V, errors = loop.reference(yd), np.zeros(yd.size), []
    for _ in range(K):
        out = from_r + loop.learned(V)
        errors.append(out[:, 0])
        V = learn(out[:, 1])[:, 0]
    return np.array(errors)


def adaptive_half(trials: int) -> None:
    start = time.perf_counter()
    ours = adaptive_ilc(trials)
    t_ours = time.perf_counter() - start
    start = time.perf_counter()
    ref = adaptive_ilc(trials, integrator="solve_ivp")
    t_ref = time.perf_counter() - start
    rel = np.max(np.abs(ours.rms - ref.rms) / ref.rms)
    print(f"adaptive ILC, {trials} trials x {ours.reference.t.size} periods: ours {t_ours:.2f} s, "
          f"solve_ivp per period {t_ref:.2f} s, ratio {t_ref / t_ours:.1f}x (target >= 10x); "
          f"max relative RMS difference {rel:.2e} (target <= 1e-4)")


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--repeat", type=int, default=3, help="interleaved repetitions of the robust half")
    parser.add_argument("--adaptive-trials", type=int, default=30, help="trials of the adaptive half")
    args = parser.parse_args()
    robust_half(args.repeat)
    adaptive_half(args.adaptive_trials)


if __name__ == "__main__":
    main()
