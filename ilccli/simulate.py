"""``ilc simulate``: robust ILC trials of a controller before it goes on the rig.

Reads a controller artifact (kind "controller": controller, plant Gn, W1, W2 and filter
inside) or a bare controller model such as the bundled ``thesis-controller.json`` (then
``--plant`` and ``--w2`` are required), runs ``ilc.robust_ilc`` on the true plant
(1 + delta W2) Gn or ``--truth``, optionally a Monte Carlo over random Delta, and writes a
"trials" artifact.
"""

from __future__ import annotations

import argparse
from pathlib import Path

from ilcbase.artifacts import decode_system, read_artifact, write_artifact
from ilcbase.errors import ConfigError
from ilcbase.progress import status
from ilc import HOLDS, monte_carlo, robust_ilc, sine_reference, split_arrays
from robust import perturbed_plant

from .options import low_pass, system_file, weight

__all__ = ["register", "run"]



def register(subparsers) -> None:
    parser = subparsers.add_parser(
        "simulate", help="robust ILC trials of a controller (fig. 5.2), optionally Monte Carlo over Delta",
        description="Simulate the robust ILC scheme V_{k+1} = W1 (V_k + U_k) with the controller on the true "
        "plant (1 + delta W2) Gn or --truth, exactly at the samples, and write a 'trials' artifact.")
    parser.add_argument("controller", metavar="CONTROLLER.json", help="controller artifact or controller model file")
    parser.add_argument("--plant", metavar="PLANT.json", help="nominal plant Gn (required for a bare controller model)")
    parser.add_argument("--w1", metavar="SPEC", help="learning filter W1: preset (thesis, unity, high), TF text such "
                        "as '1/(0.09s+1)', or a model file (default: the artifact's W1)")
    parser.add_argument("--w2", metavar="SPEC", help="uncertainty weight: 'tau=0.01,r0=0.5,rinf=2', TF text or a "
                        "model file (required for a bare controller model)")
    parser.add_argument("--filter", metavar="SPEC", help="implementation low-pass in series with C (sec. 5.6): a "
                        "cut-off in rad/s (10 means 10/(s+10)), TF text or thesis-filter.json; 'none' to drop the "
                        "artifact's filter")
    parser.add_argument("--delta", type=float, default=0.5, help="scalar Delta of the true plant (default 0.5)")
    parser.add_argument("--truth", metavar="PLANT.json", help="true plant instead of (1 + delta W2) Gn, e.g. (4.5)")
    parser.add_argument("--iterations", type=int, default=30, help="number of trials (default 30)")
    parser.add_argument("--dt", type=float, default=0.004, help="sample time in s (default 0.004)")
    parser.add_argument("--duration", type=float, default=20.0, help="trial length in s (default 20)")
    parser.add_argument("--amplitude", type=float, default=100.0, help="y_d amplitude in degrees (default 100)")
    parser.add_argument("--omega", type=float, default=0.1571, help="y_d frequency in rad/s (default 0.1571)")
    parser.add_argument("--hold", choices=HOLDS, default="zoh", help="hold of V and W1 (default zoh, the DAC)")
    parser.add_argument("--monte-carlo", type=int, metavar="N", help="also run N random admissible Delta")
    parser.add_argument("--seed", type=int, default=0, help="seed of the Monte Carlo draws (default 0)")
    parser.add_argument("-o", "--output", type=Path, default=Path("out/trials.json"), help="artifact to write (default out/trials.json)")
    parser.set_defaults(handler=run)


def run(args: argparse.Namespace) -> int:
    systems, inputs = _systems(args)
    plant = systems["truth"] if systems["truth"] is not None else perturbed_plant(systems["Gn"], systems["W2"], args.delta)
    t, yd = sine_reference(args.amplitude, args.omega, args.duration, args.dt)
    result = robust_ilc(plant, systems["C"], systems["W1"], yd, args.dt, args.iterations,
                        filter=systems["filter"], hold=args.hold)
    payload, arrays = split_arrays(result.to_dict(), "trials")
    document = {"trials": payload, "delta": args.delta, "truth": args.truth is not None,
                "plant": systems["Gn"], "w2": systems["W2"]}
    if args.monte_carlo:
        mc = monte_carlo(systems["Gn"], systems["C"], systems["W1"], systems["W2"], yd, args.dt, args.iterations,
                         samples=args.monte_carlo, seed=args.seed, filter=systems["filter"], hold=args.hold)
        mc_payload, mc_arrays = split_arrays(mc.to_dict(), "monte_carlo")
        document["monte_carlo"], arrays = mc_payload, {**arrays, **mc_arrays}
    path = write_artifact(args.output, "trials", document, arrays=arrays, inputs=inputs, config=_config(args))
    _summary(result, document.get("monte_carlo"), path)
    return 0


def _systems(args):
    inputs = {"controller": args.controller}
    artifact = read_artifact(args.controller, ("controller", "model"))
    payload = artifact.payload
    if "system" not in payload:
        raise ConfigError(f"'{args.controller}': no controller under 'system'; payload keys are {sorted(payload)}")
    C = decode_system(payload["system"], f"artifact '{args.controller}', field 'system'")
    bare = artifact.kind == "model"
    Gn = system_file(args.plant, "--plant", inputs) if args.plant else _field(payload, "plant", args.controller, bare)
    W2 = weight(args.w2, "--w2", inputs) if args.w2 else _field(payload, "w2", args.controller, bare)
    W1 = weight(args.w1, "--w1", inputs) if args.w1 else _field(payload, "w1", args.controller, bare)
    if args.filter and args.filter.strip().lower() == "none":
        F = None
    elif args.filter:
        F = low_pass(args.filter, "--filter", inputs)
    else:
        F = None if bare or payload.get("filter") is None else decode_system(payload["filter"], "field 'filter'")
    truth = system_file(args.truth, "--truth", inputs) if args.truth else None
    return {"C": C, "Gn": Gn, "W1": W1, "W2": W2, "filter": F, "truth": truth}, inputs


def _field(payload, key, path, bare):
    option = {"plant": "--plant", "w1": "--w1", "w2": "--w2"}[key]
    if bare or payload.get(key) is None:
        raise ConfigError(f"'{path}' is a bare controller model with no '{key}' inside; give {option} "
                          f"(e.g. {_EXAMPLES[key]})")
    return decode_system(payload[key], f"artifact '{path}', field '{key}'")


_EXAMPLES = {"plant": "--plant thesis-g2r.json", "w1": "--w1 '1/(0.09s+1)'", "w2": "--w2 'tau=0.01,r0=0.5,rinf=2'"}


def _config(args) -> dict:
    return {k: v for k, v in vars(args).items() if k not in ("handler",)}


def _summary(result, mc, path) -> None:
    status(f"wrote {path}")
    print(f"trials: {result.iterations}, RMS error {result.rms[0]:.4g} -> {result.rms[-1]:.4g}"
          + (f" (limit (5.2): {result.limit_rms:.4g})" if result.limit_rms is not None else ""))
    print(f"contraction |W1 S_G|: peak {result.contraction.peak:.4g} at {result.contraction.peak_omega:.4g} rad/s")
    print(result.diagnosis)
    if mc is not None:
        s = mc["summary"]
        print(f"Monte Carlo: {s['samples']} Delta, {100 * s['fraction_converged']:.1f} % converged, worst final RMS "
              f"{s['worst_final_rms']:.4g} (sample {s['worst_index']}), {100 * s['fraction_monotone']:.1f} % monotone")
