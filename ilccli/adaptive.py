"""``ilc adaptive``: adaptive ILC (6.2)-(6.3) on the default 2-DOF arm, written as an artifact."""

from __future__ import annotations

import argparse
from pathlib import Path

from ilcbase.artifacts import write_artifact
from ilcbase.errors import ConfigError
from ilcbase.progress import status
from ilc import ELBOWS, VELOCITIES, adaptive_ilc, circle, joint_reference, split_arrays
from ilc.actuated_arm import ActuatedArm

__all__ = ["register", "run"]


def register(subparsers) -> None:
    parser = subparsers.add_parser(
        "adaptive", help="adaptive ILC on the 2-DOF manipulator (ch. 6)",
        description="Run the adaptive ILC of sec. 6.1 with the thesis gains on the default actuator-level arm "
        "tracking the circle of sec. 6.2, and write an 'adaptive' artifact (joint and end-effector trajectories, "
        "error norms per link and trial, theta, commands, composite energy).")
    parser.add_argument("--iterations", type=int, default=30, help="number of trials (default 30)")
    parser.add_argument("--sat", type=float, metavar="LIMIT", help="sat(x/LIMIT) instead of sgn(x), LIMIT in deg/s")
    parser.add_argument("--noise", type=float, default=0.0, help="angle measurement noise, std in degrees")
    parser.add_argument("--quantization", type=float, help="encoder resolution in degrees")
    parser.add_argument("--velocity", choices=VELOCITIES, default="exact",
                        help="exact velocities, or filtered numeric differentiation (default exact)")
    parser.add_argument("--cutoffs", default="6,4", help="low-pass cutoffs of the differentiators, rad/s (default 6,4)")
    parser.add_argument("--period", type=float, default=20.0, help="trial length and circle period in s (default 20)")
    parser.add_argument("--dt", type=float, default=0.004, help="control period in s (default 0.004)")
    parser.add_argument("--substeps", type=int, default=4, help="RK4 steps per control period (default 4)")
    parser.add_argument("--elbow", choices=ELBOWS, default="up", help="inverse-kinematics branch (default up)")
    parser.add_argument("--voltage-limit", type=float, help="clip commands to +- this many volts (DAC: 10)")
    parser.add_argument("--seed", type=int, default=0, help="seed of the measurement noise (default 0)")
    parser.add_argument("-o", "--output", type=Path, default=Path("out/adaptive.json"), help="artifact to write (default out/adaptive.json)")
    parser.set_defaults(handler=run)


def run(args: argparse.Namespace) -> int:
    model = ActuatedArm()
    path_xy = circle(period=args.period, dt=args.dt)
    reference = joint_reference(path_xy, model.arm.a1, model.arm.a2, elbow=args.elbow)
    result = adaptive_ilc(args.iterations, model=model, reference=reference, dt=args.dt, substeps=args.substeps,
                          velocity=args.velocity, cutoffs=_cutoffs(args.cutoffs), sat=args.sat, noise=args.noise,
                          quantization=args.quantization, seed=args.seed, elbow=args.elbow,
                          voltage_limit=args.voltage_limit)
    payload, arrays = split_arrays(result.to_dict(), "adaptive")
    config = {k: v for k, v in vars(args).items() if k != "handler"}
    # the Cartesian reference rides along so fig. 6.7 can be drawn from the artifact alone
    document = {"adaptive": payload, "reference_path": {"$array": "reference_path"}}
    path = write_artifact(args.output, "adaptive", document, arrays={**arrays, "reference_path": path_xy.position},
                          config=config)
    status(f"wrote {path}")
    ratio = result.rms[-1] / result.rms[0]
    print(f"trials: {result.rms.shape[0]}; RMS error link 1 {result.rms[0, 0]:.4g} -> {result.rms[-1, 0]:.4g} deg "
          f"({100 * ratio[0]:.1f} %), link 2 {result.rms[0, 1]:.4g} -> {result.rms[-1, 1]:.4g} deg ({100 * ratio[1]:.1f} %)")
    print(f"composite energy (6.4): {result.energy[0]:.6g} -> {result.energy[-1]:.6g}, "
          f"{'non-increasing' if result.energy_non_increasing else 'NOT monotone'}")
    print(f"high-frequency command energy: {result.hf_torque_energy[0]:.4g} -> {result.hf_torque_energy[-1]:.4g} V^2 s")
    return 0


def _cutoffs(text: str) -> tuple[float, float]:
    try:
        values = tuple(float(v) for v in text.split(","))
    except ValueError:
        raise ConfigError(f"--cutoffs {text!r}: expected two numbers in rad/s such as '6,4'") from None
    if len(values) != 2:
        raise ConfigError(f"--cutoffs {text!r}: expected two values (link 1, link 2), got {len(values)}")
    return values
