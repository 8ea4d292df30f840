"""The 2-DOF arm end to end (issue 14): identification from the bundled encoder records, the
decentralized and the MIMO mu design and their check on the coupled plant, robust ILC on the
nonlinear arm with each beside the adaptive ILC (with the command's chatter from the encoder's
quantization), random arms, and one trial's time against scipy's solve_ivp.

Run by hand: ``OPENBLAS_NUM_THREADS=1 python benchmarks/bench_arm.py [--arms 200]``. Every figure
printed is measured in this run; the speed ratio compares the compiled trial with the same
closed loop (same controller matrices, same held commands) integrated by ``solve_ivp`` per period.
"""

from __future__ import annotations

import argparse
import math
import os
import time

import control
import numpy as np

import ilcdata
from ilc import ActuatedArm, adaptive_ilc, arm_loop, arm_study, linearize, robust_ilc_arm
from ilc.arm_rig import ARM_PD
from ilc.trajectory import circle, joint_reference
from ilcbase.lti import freqresp
from robust import coupled_loop_poles, coupled_mu, decentralized_rilc, inner_closed, mimo_rilc
from sysid import controller_system, oe_mimo, read_mimo_record

DT = 0.004
W1 = control.tf([1.0], [0.09, 1.0])                 # thesis sec. 5.5
W2 = control.tf([0.01, 0.5], [0.005, 1.0])          # thesis (5.10)
# W2 rising a decade from 200 rad/s (x10 at Nyquist): a larger set, which forbids the joint
# designs' high gain near Nyquist (|C| 137 / 2697 there) that turns the encoder's steps into chatter
W2_ROLLOFF = W2 * control.tf([1 / 200.0, 1.0], [1 / 2000.0, 1.0])


def identification():
    record = read_mimo_record(ilcdata.path("arm-square.csv"))
    y0, u0 = record.operating_point()
    start = time.perf_counter()
    model = oe_mimo(record.y - y0, record.u - u0, 3, 2, 1, integrators=[[1, 0], [0, 1]], dt=DT, name=record.name)
    elapsed = time.perf_counter() - start
    omega = np.logspace(-1, math.log10(30.0), 200)
    truth = freqresp(linearize(q=y0), omega)
    error = np.abs(20 * np.log10(np.abs(freqresp(model.model, omega)) / np.abs(truth)))
    strong = 20 * np.log10(np.abs(truth[:, 0, 1]) / np.abs(truth[:, 0, 0])) > -20
    print(f"identification (MIMO OE, direct u->y, arm-square, {record.n} samples, {elapsed:.2f} s): max error vs "
          f"linearization over 0.1-30 rad/s: G11 {error[:, 0, 0].max():.2f} dB, G22 {error[:, 1, 1].max():.2f} dB "
          f"(target 2), G12 where above -20 dB of G11 {error[strong, 0, 1].max():.2f} dB (target 6); G21 is below "
          f"-20 dB of G22 everywhere (max error {error[:, 1, 0].max():.1f} dB, no target)")
    return model, y0


def design(model, y0, w2=W2, label="decentralized design"):
    P = controller_system(ARM_PD, DT)
    # each joint's own PD (a sub-block of the 2x2 realization P is not minimal)
    plants = [inner_closed(model.element(i, i), controller_system([ARM_PD[i]], DT), DT) for i in range(2)]
    start = time.perf_counter()
    decentral = decentralized_rilc(plants, W1, w2, dt=DT)
    elapsed = time.perf_counter() - start
    L = linearize(q=y0)
    poles = coupled_loop_poles(L, P, decentral.controller, DT)
    mu = coupled_mu(L, P, decentral.controller, W1, W2, DT)   # for the thesis set (5.10), comparable
    nyquist = [abs(freqresp(d.controller, [0.999 * math.pi / DT])[0, 0, 0]) for d in decentral.designs]
    print(f"{label} (two design_rilc at {DT} s on the identified diagonal with its PD loop closed, "
          f"{elapsed:.1f} s): orders {[d.controller.nstates for d in decentral.designs]}, peaks (5.1) "
          f"{', '.join(f'{p:.4f}' for p in decentral.peaks)}; coupled loop on the linearization at 4 ms: "
          f"{poles.size} poles, largest |z| = {np.abs(poles).max():.6f}; mu for the coupled plant "
          f"(diag(Delta1, Delta2) + full 2x2 performance, W2 of (5.10)) = {mu.peak:.4f} at {mu.peak_frequency:.1f} "
          f"rad/s; |C_i| at Nyquist {nyquist[0]:.3g} / {nyquist[1]:.3g}")
    return decentral


def mimo_design(model, y0):
    """One 2x2 controller by mu-synthesis for the identified coupled plant with its PD loops closed."""
    P = controller_system(ARM_PD, DT)
    start = time.perf_counter()
    mimo = mimo_rilc(inner_closed(model.model, P, DT), W1, W2, dt=DT)
    elapsed = time.perf_counter() - start
    L = linearize(q=y0)
    poles = coupled_loop_poles(L, P, mimo.controller, DT)
    mu = coupled_mu(L, P, mimo.controller, W1, W2, DT)
    print(f"MIMO design (mimo_rilc at {DT} s on the identified 2x2 plant with its PD loops closed, {elapsed:.1f} s): "
          f"full order {mimo.full.nstates}, mu {mimo.mu_peak_full:.4f}; reduced to order {mimo.order}, mu "
          f"{mimo.mu_peak:.4f} ({mimo.synthesis.stop_reason} after {len(mimo.synthesis.history)} D-K iterations); "
          f"coupled loop on the linearization at 4 ms: largest |z| = {np.abs(poles).max():.6f}; mu for the "
          f"linearization = {mu.peak:.4f} at {mu.peak_frequency:.1f} rad/s")
    return mimo


def learning(decentral, mimo, rolloff):
    designs = (("decentralized", [d.controller for d in decentral.designs]), ("MIMO", mimo.controller),
               ("decentralized, W2 with roll-off", [d.controller for d in rolloff.designs]))
    for name, controller in designs:
        runs = {}
        for label, options in (("ideal sensors", {}), ("encoder 0.01 deg, DAC +-10 V",
                                                       {"quantization": 0.01, "voltage_limit": 10.0})):
            start = time.perf_counter()
            runs[label] = result = robust_ilc_arm(controller, W1, 30, **options)
            elapsed = time.perf_counter() - start
            print(f"robust ILC, {name}, {label} ({elapsed:.2f} s for 30 trials): {result.summary()}; tool sup "
                  f"{1e3 * result.cartesian_sup[0]:.3g} -> {1e3 * result.cartesian_sup[-1]:.3g} mm")
        print(f"  {name}: command chatter at trial 30, {_chatter(*runs.values())}")
    adaptive = adaptive_ilc(30)
    ratio = adaptive.rms[-1] / adaptive.rms[0]
    print(f"adaptive ILC (ch. 6) on the same arm and circle: trial 30 / trial 1 RMS {100 * ratio[0]:.1f} % / "
          f"{100 * ratio[1]:.1f} %")
    return designs[0][1]


def _chatter(ideal, quantized) -> str:
    """What the encoder's steps do to the command: RMS of the command's change from the run with
    ideal sensors, RMS of its sample-to-sample step, and the share of saturated samples (trial 30)."""
    change = np.sqrt(np.mean((quantized.volts[-1] - ideal.volts[-1]) ** 2, axis=0))
    step = np.sqrt(np.mean(np.diff(quantized.volts[-1], axis=0) ** 2, axis=0))
    rails = np.mean(np.abs(quantized.volts[-1]) >= 10.0 * (1 - 1e-9), axis=0)
    return (f"RMS(u - u_ideal) {change[0]:.3g} / {change[1]:.3g} V, RMS(u[k] - u[k-1]) {step[0]:.3g} / "
            f"{step[1]:.3g} V, at the rails {100 * rails[0]:.1f} % / {100 * rails[1]:.1f} % of samples")


def study(controller, arms):
    start = time.perf_counter()
    result = arm_study(controller, W1, arms, seed=14, iterations=30)
    elapsed = time.perf_counter() - start
    print(f"{arms} random arms (masses/inertias +-20 %, motor constants +-10 %, joint friction 0-0.05 N m s/rad), "
          f"same controller, 30 trials each ({elapsed:.1f} s): {100 * result.fraction:.1f} % reach <= 5 % of trial 1 "
          f"on both joints; worst ratio {100 * result.ratios.max(axis=0)[0]:.2f} % / "
          f"{100 * result.ratios.max(axis=0)[1]:.2f} %, median {100 * np.median(result.ratios[:, 0]):.2f} % / "
          f"{100 * np.median(result.ratios[:, 1]):.2f} %")


def speed(controller):
    """One trial (5,000 periods): compiled kernel against the same loop with solve_ivp per period."""
    from scipy.integrate import solve_ivp

    model = ActuatedArm()
    ref = joint_reference(circle(dt=DT), model.arm.a1, model.arm.a2)
    robust_ilc_arm(controller, W1, 1)                 # compile (or load the cache) outside the timing
    start = time.perf_counter()
    ours = robust_ilc_arm(controller, W1, 1)
    t_ours = time.perf_counter() - start
    loop = arm_loop(controller, ARM_PD, DT)
    A, B, C, D = (np.asarray(M) for M in (loop.A, loop.B, loop.C, loop.D))
    q0 = ref.q[0]
    x = np.radians(np.r_[ref.q[0], ref.qd[0]])
    xc, q = np.zeros(A.shape[0]), np.empty_like(ref.q)
    start = time.perf_counter()
    for i in range(ref.t.size):
        q[i] = np.degrees(x[:2])
        inp = np.r_[ref.q[i] - q0, q[i] - q0, 0.0, 0.0]
        volts = (C @ xc + D @ inp)[:2]
        xc = A @ xc + B @ inp
        x = solve_ivp(model.derivative, (0.0, DT), x, args=(volts,), rtol=1e-10, atol=1e-12).y[:, -1]
    t_ivp = time.perf_counter() - start
    gap = np.max(np.abs((ref.q - q) - ours.errors[0]))
    print(f"one trial of {ref.t.size} periods: compiled {1e3 * t_ours:.1f} ms (incl. W1 and norms), solve_ivp "
          f"{t_ivp:.1f} s, ratio {t_ivp / t_ours:.0f}x (target >= 10x); max |error difference| {gap:.2e} deg")


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--arms", type=int, default=200, help="random arms of the parameter study")
    parser.add_argument("--skip-ivp", action="store_true", help="skip the solve_ivp trial (~30-60 s)")
    args = parser.parse_args()
    print(f"load: {os.getloadavg()[0]:.2f} (1 min), OPENBLAS_NUM_THREADS={os.environ.get('OPENBLAS_NUM_THREADS')}")
    start = time.perf_counter()
    model, y0 = identification()
    decentral = design(model, y0)
    mimo = mimo_design(model, y0)
    rolloff = design(model, y0, W2_ROLLOFF, "decentralized design, W2 x (s/200 + 1)/(s/2000 + 1)")
    controller = learning(decentral, mimo, rolloff)
    study(controller, args.arms)
    print(f"the arm path (identify, design, learn, study): {time.perf_counter() - start:.1f} s")
    if not args.skip_ivp:
        speed(controller)


if __name__ == "__main__":
    main()
