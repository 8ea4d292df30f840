"""``ilc simulate``: robust ILC trials of a controller before it goes on the rig.

Reads a controller artifact (kind "controller": controller, plant Gn, W1, W2 and filter
inside), a bare controller model such as the bundled ``thesis-controller.json`` (then
``--plant`` and ``--w2`` are required), or an export artifact (``ilc export``): then the
trials run the exported controller as the C code runs it (its second-order sections) in the
digital loop at the export's sample time, the continuous plant between a ZOH DAC and the
sampler, with the exported learning law, and optionally the rig's encoder quantization
(``--quantization``), measurement noise (``--noise``) and command saturation
(``--saturation``). ``ilc.robust_ilc`` runs on the true plant (1 + delta W2) Gn or
``--truth``, optionally a Monte Carlo over random Delta, and the command writes a "trials"
artifact (for an export: ``digital`` true, the rig effects, and the limit of the digital loop).

Sizes are checked before any work: a trial of fewer than 20 samples is refused, a run whose
trial records would not fit in memory is refused with the estimate, and a trial shorter than
half a period of the reference gets a warning.
"""

from __future__ import annotations

import argparse
from pathlib import Path

import math
import sys

from ilcbase.artifacts import decode_system, read_artifact, write_artifact
from ilcbase.errors import ConfigError
from ilcbase.progress import status
from ilc import HOLDS, check_memory, monte_carlo, robust_ilc, sine_reference, split_arrays
from robust import DiscreteController, LearningLaw, learning_law, perturbed_plant

from .options import count, low_pass, system_file, weight

__all__ = ["register", "run"]

_MIN_SAMPLES = 20
_DEFAULT_DT = 0.004


def register(subparsers) -> None:
    parser = subparsers.add_parser(
        "simulate", help="robust ILC trials of a controller (fig. 5.2), optionally Monte Carlo over Delta",
        description="Simulate the robust ILC scheme V_{k+1} = W1 (V_k + U_k) with the controller on the true "
        "plant (1 + delta W2) Gn or --truth, exactly at the samples, and write a 'trials' artifact.")
    parser.add_argument("controller", metavar="CONTROLLER.json",
                        help="controller artifact, controller model file, or export artifact (ilc export)")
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
    parser.add_argument("--iterations", type=count("--iterations"), default=30, help="number of trials (default 30)")
    parser.add_argument("--dt", type=float, help="sample time in s (default 0.004; an export's own sample time)")
    parser.add_argument("--duration", type=float, default=20.0, help="trial length in s (default 20)")
    parser.add_argument("--amplitude", type=float, default=100.0, help="y_d amplitude in degrees (default 100)")
    parser.add_argument("--omega", type=float, default=0.1571, help="y_d frequency in rad/s (default 0.1571)")
    parser.add_argument("--hold", choices=HOLDS, default="zoh", help="hold of V and W1 (default zoh, the DAC)")
    parser.add_argument("--quantization", type=float, metavar="DEG", help="encoder resolution in degrees (an "
                        "export's digital loop only), e.g. 0.01")
    parser.add_argument("--noise", type=float, metavar="DEG", help="measurement noise standard deviation in "
                        "degrees (an export's digital loop only), e.g. 0.02")
    parser.add_argument("--saturation", type=float, metavar="V", help="command limit in volts (an export's digital "
                        "loop only), e.g. 10")
    parser.add_argument("--monte-carlo", type=count("--monte-carlo"), metavar="N",
                        help="also run N random admissible Delta")
    parser.add_argument("--seed", type=int, default=0, help="seed of the Monte Carlo draws (default 0)")
    parser.add_argument("-o", "--output", type=Path, default=Path("out/trials.json"), help="artifact to write (default out/trials.json)")
    parser.set_defaults(handler=run)


def run(args: argparse.Namespace) -> int:
    systems, inputs = _systems(args)
    dt = _sizes(args, systems)
    plant = systems["truth"] if systems["truth"] is not None else perturbed_plant(systems["Gn"], systems["W2"], args.delta)
    t, yd = sine_reference(args.amplitude, args.omega, args.duration, dt)
    result = robust_ilc(plant, systems["C"], systems["W1"], yd, dt, args.iterations,
                        filter=systems["filter"], hold=args.hold, quantization=args.quantization, noise=args.noise,
                        saturation=args.saturation, seed=args.seed)
    payload, arrays = split_arrays(result.to_dict(), "trials")
    document = {"trials": payload, "delta": args.delta, "truth": args.truth is not None,
                "plant": systems["Gn"], "w2": systems["W2"], "export": systems["export"]}
    if systems["export"]:
        document["learning"] = systems["W1"].to_dict()
    if args.monte_carlo:
        mc = monte_carlo(systems["Gn"], systems["C"], systems["W1"], systems["W2"], yd, dt, args.iterations,
                         samples=args.monte_carlo, seed=args.seed, filter=systems["filter"], hold=args.hold)
        mc_payload, mc_arrays = split_arrays(mc.to_dict(), "monte_carlo")
        document["monte_carlo"], arrays = mc_payload, {**arrays, **mc_arrays}
    path = write_artifact(args.output, "trials", document, arrays=arrays, inputs=inputs, config=_config(args))
    _summary(result, document.get("monte_carlo"), path)
    return 0


def _sizes(args, systems) -> float:
    """The sample time, after the checks that need no work: samples per trial, memory, period."""
    dt = args.dt if args.dt is not None else systems["dt"] or _DEFAULT_DT
    if not (math.isfinite(dt) and dt > 0):
        raise ConfigError(f"'dt' = {dt!r}: expected a finite sample time > 0 s")
    if systems["dt"] and not math.isclose(dt, systems["dt"], rel_tol=1e-12):
        raise ConfigError(f"--dt {dt:g}: '{args.controller}' was exported for dt = {systems['dt']:g} s and runs only "
                          "at that rate; omit --dt, or export at the rate you want")
    if not (math.isfinite(args.duration) and args.duration > 0):
        raise ConfigError(f"--duration {args.duration!r}: expected a positive trial length in seconds")
    samples = int(round(args.duration / dt)) + 1
    if samples < _MIN_SAMPLES:
        raise ConfigError(f"--dt {dt:g} s leaves {samples} samples in a {args.duration:g} s trial; expected at least "
                          f"{_MIN_SAMPLES} (dt <= {args.duration / (_MIN_SAMPLES - 1):.3g} s)")
    check_memory(args.iterations, samples)
    if args.omega > 0 and args.duration < 0.999 * math.pi / args.omega:
        print(f"ilc simulate: warning: the trial ({args.duration:g} s) is shorter than half a period of the reference "
              f"({math.pi / args.omega:.4g} s at --omega {args.omega:g} rad/s): y_d only rises during a trial and "
              "never comes back; was a longer --duration or a higher --omega meant?", file=sys.stderr)
    return dt


def _systems(args):
    inputs = {"controller": args.controller}
    artifact = read_artifact(args.controller, ("controller", "model", "export"))
    if artifact.kind == "export":
        return _exported(args, artifact, inputs), inputs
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
    return {"C": C, "Gn": Gn, "W1": W1, "W2": W2, "filter": F, "truth": truth, "export": False, "dt": None}, inputs


def _exported(args, artifact, inputs) -> dict:
    """The systems of an export: the controller as its sections run, the exported learning law."""
    payload, path = artifact.payload, args.controller
    try:
        discrete = DiscreteController.from_dict(payload)
    except (KeyError, TypeError) as exc:
        raise ConfigError(f"'{path}': malformed export payload (missing {exc})") from None

    def field(key):
        if payload.get(key) is None:
            raise ConfigError(f"'{path}' is an export without '{key}'; give {_OPTIONS[key]} (e.g. {_EXAMPLES[key]})")
        return decode_system(payload[key], f"artifact '{path}', field '{key}'")

    if args.w1:
        W1 = learning_law(weight(args.w1, "--w1", inputs), discrete.dt)
    elif payload.get("learning") is not None:
        W1 = LearningLaw.from_dict(payload["learning"])
    else:
        W1 = learning_law(field("w1"), discrete.dt)
    if args.filter and args.filter.strip().lower() != "none":
        F = low_pass(args.filter, "--filter", inputs)
    else:
        F = None   # a design's filter is part of the exported controller
    return {"C": discrete.implementation, "Gn": system_file(args.plant, "--plant", inputs) if args.plant else field("plant"),
            "W1": W1, "W2": weight(args.w2, "--w2", inputs) if args.w2 else field("w2"), "filter": F,
            "truth": system_file(args.truth, "--truth", inputs) if args.truth else None, "export": True,
            "dt": discrete.dt}


_OPTIONS = {"plant": "--plant", "w1": "--w1", "w2": "--w2"}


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
    if result.digital:
        print(f"digital loop at dt = {result.dt:g} s: largest closed-loop |z| = {1 - result.stability_margin:.6g}"
              + ("" if result.rig is None else "; rig effects: " + ", ".join(
                  f"{k} {v:g}" for k, v in result.rig.to_dict().items() if v is not None and k != "seed")))
    limit = "the digital loop's limit" if result.digital else "limit (5.2)"
    print(f"trials: {result.iterations}, RMS error {result.rms[0]:.4g} -> {result.rms[-1]:.4g}"
          + (f" ({limit}: {result.limit_rms:.4g})" if result.limit_rms is not None else ""))
    print(f"contraction |W1 S_G|: peak {result.contraction.peak:.4g} at {result.contraction.peak_omega:.4g} rad/s")
    print(result.diagnosis)
    if mc is not None:
        s = mc["summary"]
        print(f"Monte Carlo: {s['samples']} Delta, {100 * s['fraction_converged']:.1f} % converged, worst final RMS "
              f"{s['worst_final_rms']:.4g} (sample {s['worst_index']}), {100 * s['fraction_monotone']:.1f} % monotone")
