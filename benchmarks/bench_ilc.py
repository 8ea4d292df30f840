"""Benchmark: the ILC simulators against per-trial / per-step reference integrations.

Run by hand on a quiet machine::

    python benchmarks/bench_ilc.py [--repeat 3] [--adaptive-trials 30] [--ivp-trials 3] [--part robust|adaptive|arm|all]

Robust ILC (issue 5 target: >= 20x faster, same errors to 1e-8): 30 trials of 5,001 samples
(4 ms, 20 s) of the thesis controller on (1 + 0.5 W2) Gn with W1 = 1/(0.09 s + 1).
- ours: ``ilc.robust_ilc`` end to end (sampling the loop, 30 trials, the (5.2) limit and the
  contraction factor included);
- python-control: the same trials, each trial two ``forced_response`` runs of the closed
  loop's channels plus one of W1, on ``c2d`` systems (FOH for y_d, ZOH for V and W1), which
  is what the simulator's default holds mean.

Adaptive ILC (issue 13 target: >= 20x faster per trial than the Python loop, same RMS to
1e-9; issue 5: >= 10x faster than solve_ivp, same errors to 1e-4 relative): 30 trials of the
circle of sec. 6.2 (5,000 control periods of 4 ms) with the thesis gains on the default arm.
- ours: ``ilc.adaptive_ilc`` with the compiled kernel (RK4 at 1 ms), end to end;
- the Python loop: the same with ``kernel="python"`` (the reference implementation);
- scipy: the same controller with ``scipy.integrate.solve_ivp`` (RK45, rtol 1e-10) over each
  control period on the numpy model ``ActuatedArm.derivative`` (the first ``--ivp-trials``);
- the variants of ``ilc run`` (filtered velocities; sat with noise and encoder; sgn with
  noise), 3 trials each, compiled against the Python loop;
- the one-time compile and the per-process cache load, each in a fresh process.

Arm step (issue 13/14 target: a trial >= 10x faster than solve_ivp): 5,000 held periods of
recorded commands through ``ilc._kernels.arm_response`` against ``solve_ivp`` per period and
the Python stepper, on the default arm and on 200 random parameter sets (no recompilation).
"""

from __future__ import annotations

import argparse
import os
import subprocess
import sys
import tempfile
import time

import control
import numpy as np

import ilcdata
from ilc import adaptive_ilc, finite_response, robust_ilc, sampled_loop, sine_reference
from ilc.actuated_arm import ActuatedArm
from ilc.dynamics import ArmParameters
from ilc.motor import MotorParameters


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


def adaptive_half(trials: int, ivp_trials: int) -> None:
    compile_cost()
    loop_ratio()
    timed = {}
    for kernel in ("compiled", "python"):
        start = time.perf_counter()
        timed[kernel] = adaptive_ilc(trials, kernel=kernel)
        timed[kernel + " s"] = time.perf_counter() - start
    ours, loop = timed["compiled"], timed["python"]
    per_ours, per_loop = timed["compiled s"] / trials, timed["python s"] / trials
    rel = np.max(np.abs(ours.rms - loop.rms) / loop.rms)
    print(f"adaptive ILC end to end (adaptive_ilc, results and energy included), {trials} trials x "
          f"{ours.reference.t.size} periods: compiled {per_ours * 1e3:.1f} ms/trial, Python loop "
          f"{per_loop * 1e3:.0f} ms/trial, ratio {per_loop / per_ours:.1f}x; max relative RMS difference "
          f"{rel:.1e} (target <= 1e-9)")
    for name, options in VARIANTS.items():
        a, b = (adaptive_ilc(3, kernel=k, **options) for k in ("compiled", "python"))
        print(f"  variant {name}: 3 trials, max relative RMS difference compiled/Python "
              f"{np.max(np.abs(a.rms - b.rms) / b.rms):.1e}, kernel used {a.config['kernel']}")
    start = time.perf_counter()
    ref = adaptive_ilc(ivp_trials, integrator="solve_ivp")
    per_ref = (time.perf_counter() - start) / ivp_trials
    rel = np.max(np.abs(ours.rms[:ivp_trials] - ref.rms) / ref.rms)
    print(f"  solve_ivp per period ({ivp_trials} trials) {per_ref:.2f} s/trial, ratio {per_ref / per_ours:.0f}x "
          f"end to end (target >= 10x); max relative RMS difference {rel:.2e} (target <= 1e-4)")


def loop_ratio(rounds: int = 5) -> None:
    """The trial loop alone (today's Python loop against the compiled kernel), one trial of each
    in turn so that both see the same load; the median of each."""
    from ilc.adaptive import AdaptiveGains, _compiled_trial, _python_trial

    run = adaptive_ilc(1)
    model, gains, ref, dt, config = ActuatedArm(), AdaptiveGains(), run.reference, run.dt, run.config
    trials = {"compiled": _compiled_trial(model, ref, gains, dt, config),
              "python": _python_trial(model.stepper(dt, config["substeps"]), ref, gains, dt, config)}
    thetas = {k: np.zeros((ref.t.size, 2)) for k in trials}
    times, last = {k: [] for k in trials}, {}
    for _ in range(rounds):
        for kernel, trial in trials.items():
            start = time.perf_counter()
            last[kernel] = trial(thetas[kernel], None)
            times[kernel].append(time.perf_counter() - start)
    ours, loop = (float(np.median(times[k])) for k in ("compiled", "python"))
    same = all(np.array_equal(a, b) for a, b in zip(last["compiled"], last["python"]))
    print(f"adaptive ILC trial loop ({rounds} trials each, interleaved, median): compiled {ours * 1e3:.1f} ms, "
          f"Python loop {loop * 1e3:.0f} ms, ratio {loop / ours:.0f}x (target >= 20x); "
          f"trial {rounds} bit-identical: {same}")


VARIANTS = {"filtered": {"velocity": "filtered"},
            "sat": {"velocity": "filtered", "sat": 0.05, "noise": 0.02, "quantization": 0.01},
            "sgn-noise": {"velocity": "filtered", "noise": 0.02, "quantization": 0.01}}

_FIRST_CALL = """
import time
start = time.perf_counter()
import numba
imported = time.perf_counter()
from ilc import adaptive_ilc, circle, joint_reference
from ilc.trajectory import JointReference
r = joint_reference(circle(dt=0.004), 0.5, 0.4)
tiny = JointReference(r.t[:2], r.q[:2], r.qd[:2], r.qdd[:2])
ready = time.perf_counter()
adaptive_ilc(1, reference=tiny)
print(imported - start, time.perf_counter() - ready)
"""


def compile_cost() -> None:
    """First compiled call in a fresh process with an empty numba cache, then with the cache."""
    with tempfile.TemporaryDirectory() as cache:
        env = {**os.environ, "NUMBA_CACHE_DIR": cache}
        runs = [subprocess.run([sys.executable, "-c", _FIRST_CALL], env=env, check=True, capture_output=True,
                               text=True).stdout.split() for _ in range(2)]
    (imp, cold), (_, warm) = ([float(v) for v in run] for run in runs)
    print(f"adaptive kernel: one-time compile {cold:.2f} s (empty cache), first call with the cache {warm:.2f} s, "
          f"numba import {imp:.2f} s (fresh processes)")


def arm_half() -> None:
    from scipy.integrate import solve_ivp

    from ilc import _kernels

    model, dt, substeps = ActuatedArm(), 0.004, 4
    first = adaptive_ilc(1)   # the first trial's commands, from the start of the circle
    volts = first.torques[0, :-1]
    x0 = np.radians(np.concatenate([first.reference.q[0], first.reference.qd[0]]))
    p = model.parameter_vector()
    _kernels.arm_response(x0, volts, p, dt / substeps, substeps)   # compile (or load) outside the timing

    def ivp():
        x, out = x0, [x0]
        for V in volts:
            x = solve_ivp(model.derivative, (0.0, dt), x, args=(V,), rtol=1e-10, atol=1e-12).y[:, -1]
            out.append(x)
        return np.array(out)

    def python():
        step, x, out = model.stepper(dt, substeps), tuple(x0), [tuple(x0)]
        for V1, V2 in volts.tolist():
            x = step(*x, V1, V2)
            out.append(x)
        return np.array(out)

    (t_ours, t_py, t_ivp), (ours, py, ref) = best_times(
        [lambda: _kernels.arm_response(x0, volts, p, dt / substeps, substeps), python, ivp], 1)
    print(f"arm step, one trial of {volts.shape[0]} held periods (RK4 at 1 ms): compiled {t_ours * 1e3:.2f} ms, "
          f"Python stepper {t_py * 1e3:.0f} ms (ratio {t_py / t_ours:.0f}x), solve_ivp per period {t_ivp:.2f} s "
          f"(ratio {t_ivp / t_ours:.0f}x, target >= 10x); max |compiled - Python| {np.max(np.abs(ours - py)):.1e}, "
          f"max |compiled - solve_ivp| / range of x {np.max(np.abs(ours - ref)) / np.max(np.ptp(ref, axis=0)):.1e}")
    rng = np.random.default_rng(14)
    sets = [random_arm(rng).parameter_vector() for _ in range(200)]
    start = time.perf_counter()
    finals = [_kernels.arm_response(x0, volts, q, dt / substeps, substeps)[-1] for q in sets]
    elapsed = time.perf_counter() - start
    print(f"  200 random parameter sets: {elapsed:.2f} s ({elapsed / 200 * 1e3:.2f} ms per trial), compiled "
          f"signatures {len(_kernels.arm_response.signatures)} (no recompilation), final q2 spread "
          f"{np.ptp([f[1] for f in finals]):.3g} rad")


def random_arm(rng) -> ActuatedArm:
    """Bar masses and inertias +-20 %, motor constants +-10 %, joint friction up to 0.05 N m s/rad."""
    base, motor = ArmParameters.default(), MotorParameters()
    f = rng.uniform(0.8, 1.2, 4)
    arm = ArmParameters(base.a1, base.a2, base.m1 * f[0], base.m2 * f[1], base.lc1, base.lc2, base.I1 * f[2],
                        base.I2 * f[3])
    motors = tuple(MotorParameters(resistance=motor.resistance * rng.uniform(0.9, 1.1),
                                   torque_constant=motor.torque_constant * rng.uniform(0.9, 1.1),
                                   back_emf_constant=motor.back_emf_constant * rng.uniform(0.9, 1.1))
                   for _ in range(2))
    return ActuatedArm(arm=arm, motors=motors, joint_damping=tuple(rng.uniform(0.0, 0.05, 2)))


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--repeat", type=int, default=3, help="interleaved repetitions of the robust half")
    parser.add_argument("--adaptive-trials", type=int, default=30, help="trials of the adaptive half")
    parser.add_argument("--ivp-trials", type=int, default=3, help="trials of the solve_ivp reference (~30 s each)")
    parser.add_argument("--part", choices=("robust", "adaptive", "arm", "all"), default="all")
    args = parser.parse_args()
    print(f"load: {os.getloadavg()[0]:.2f} {os.getloadavg()[1]:.2f} {os.getloadavg()[2]:.2f} (1, 5, 15 min); "
          f"OPENBLAS_NUM_THREADS={os.environ.get('OPENBLAS_NUM_THREADS', 'unset')}")
    if args.part in ("robust", "all"):
        robust_half(args.repeat)
    if args.part in ("adaptive", "all"):
        adaptive_half(args.adaptive_trials, args.ivp_trials)
    if args.part in ("arm", "all"):
        arm_half()


if __name__ == "__main__":
    main()
