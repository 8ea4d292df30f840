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

The reference y_d is the sine ``--amplitude`` sin(``--frequency`` t) over ``--duration`` s
(sec. 5.5), or a file given to ``--reference`` (:func:`ilc.read_reference`: CSV with a header
naming the columns ``t`` (s) and ``y_d`` (deg), sampled at the trial's sample time from t = 0;
used as it is, never resampled). ``--frequency`` is the sine's frequency in rad/s; ``--omega``
is a frequency grid in every other command, and here it is refused with the new name.

Sizes are checked before any work: a trial of fewer than 20 samples is refused, a run whose
trial records would not fit in memory is refused with the estimate, and a trial shorter than
half a period of the reference gets a warning.
"""

from __future__ import annotations

import argparse
from pathlib import Path

import math
import sys

import numpy as np

from ilcbase.artifacts import decode_system, read_artifact, write_artifact
from ilcbase.errors import ConfigError
from ilcbase.progress import status
from ilc import HOLDS, check_memory, monte_carlo, read_reference, robust_ilc, sine_reference, split_arrays
from robust import DiscreteController, LearningLaw, learning_law, perturbed_plant

from . import mimo
from .options import count, low_pass, renamed, system_file, weight

__all__ = ["register", "run"]

_MIN_SAMPLES = 20
_DEFAULT_DT = 0.004
# The sine of sec. 5.5 (y_d = 100 sin(0.1571 t) deg over 20 s) when no --reference is given.
_SINE = {"amplitude": 100.0, "frequency": 0.1571, "duration": 20.0}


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
    parser.add_argument("--dt", type=float, metavar="SECONDS", help="sample time in s (default: an export's own "
                        "sample time, the --reference file's step, or 0.004)")
    parser.add_argument("--reference", metavar="FILE.csv", help="y_d from a file instead of the sine: CSV with a "
                        "header naming columns t (s) and y_d (deg), sampled at the trial's dt from t = 0 (not resampled)")
    parser.add_argument("--duration", type=float, metavar="SECONDS",
                        help=f"trial length of the sine reference in s (default {_SINE['duration']:g})")
    parser.add_argument("--amplitude", type=float, metavar="DEG",
                        help=f"amplitude of the sine reference in degrees (default {_SINE['amplitude']:g})")
    parser.add_argument("--frequency", type=float, metavar="RAD_S",
                        help=f"frequency of the sine reference in rad/s (default {_SINE['frequency']:g})")
    renamed(parser, "--omega", "--frequency", "the sine reference's frequency in rad/s; --omega is a frequency "
            "grid LOW:HIGH:N in the other commands")
    parser.add_argument("--hold", choices=HOLDS, default="zoh", help="hold of V and W1 (default zoh, the DAC)")
    parser.add_argument("--quantization", type=float, metavar="DEG", help="encoder resolution in degrees (an "
                        "export's digital loop only), e.g. 0.01")
    parser.add_argument("--noise", type=float, metavar="DEG", help="measurement noise standard deviation in "
                        "degrees (an export's digital loop only), e.g. 0.02")
    parser.add_argument("--saturation", type=float, metavar="V", help="command limit in volts (an export's digital "
                        "loop only), e.g. 10")
    parser.add_argument("--monte-carlo", type=count("--monte-carlo"), metavar="N",
                        help="also run N random admissible Delta")
    parser.add_argument("--uncertainty", choices=("continuous", "sampled"), help="the set of the Monte Carlo draws: "
                        "'continuous' (1 + Delta W2) Gn, or 'sampled' ZOH(Gn) (1 + Delta W2) at the w-plane frequencies, "
                        "the set a design at the export's sample time covers (default: sampled for an export of a "
                        "digital design, else continuous)")
    parser.add_argument("--seed", type=int, default=0, help="seed of the Monte Carlo draws (default 0)")
    parser.add_argument("--arms", type=count("--arms"), metavar="N", help="an arm export: the same trials on N "
                        "random arms (masses and inertias +-20 %%, motor constants +-10 %%, friction), seeded by --seed")
    parser.add_argument("--jobs", type=count("--jobs"), metavar="N", help="with --arms: processes that run the arms "
                        "(default: the machine's cores; within `ilc run`, its --jobs); the results do not depend on it")
    parser.add_argument("-o", "--output", type=Path, default=Path("out/trials.json"), help="artifact to write (default out/trials.json)")
    parser.set_defaults(handler=run)


def run(args: argparse.Namespace) -> int:
    if args.jobs is not None and args.arms is None:
        raise ConfigError("'--jobs' sets the processes of --arms (random arms of an arm export); without --arms "
                          "there is nothing to run in parallel: leave --jobs out")
    multi = mimo.mimo_payload(args.controller, ("export",))
    if multi is not None:   # an arm export: robust ILC on the nonlinear arm
        return mimo.simulate(args, multi)
    if args.arms is not None:
        raise ConfigError(f"'--arms' runs random arms with an arm export (`ilc export` of a multi-channel design); "
                          f"'{args.controller}' is a single-channel controller: leave --arms out")
    systems, inputs = _systems(args)
    dt, yd, reference = _trial(args, systems, inputs)
    uncertainty = _uncertainty(args, systems)
    plant = systems["truth"] if systems["truth"] is not None else perturbed_plant(systems["Gn"], systems["W2"], args.delta)
    result = robust_ilc(plant, systems["C"], systems["W1"], yd, dt, args.iterations,
                        filter=systems["filter"], hold=args.hold, quantization=args.quantization, noise=args.noise,
                        saturation=args.saturation, seed=args.seed)
    payload, arrays = split_arrays(result.to_dict(), "trials")
    document = {"trials": payload, "delta": args.delta, "truth": args.truth is not None,
                "plant": systems["Gn"], "w2": systems["W2"], "export": systems["export"], "reference": reference}
    if systems["export"]:
        document["learning"] = systems["W1"].to_dict()
    if args.monte_carlo:
        mc = monte_carlo(systems["Gn"], systems["C"], systems["W1"], systems["W2"], yd, dt, args.iterations,
                         samples=args.monte_carlo, seed=args.seed, filter=systems["filter"], hold=args.hold,
                         uncertainty=uncertainty)
        mc_payload, mc_arrays = split_arrays(mc.to_dict(), "monte_carlo")
        document["monte_carlo"], arrays = mc_payload, {**arrays, **mc_arrays}
    path = write_artifact(args.output, "trials", document, arrays=arrays, inputs=inputs, config=_config(args))
    _summary(result, document.get("monte_carlo"), path)
    return 0


def _uncertainty(args, systems) -> str:
    """The Monte Carlo's set: a digital design covers the sampled set (it is designed in the w-plane)."""
    if args.uncertainty == "sampled" and not systems["export"]:
        raise ConfigError("--uncertainty sampled: expected an export artifact (EXPORT.json of `ilc export`); the "
                          "sampled set is that of a digital controller at its sample time")
    return args.uncertainty or ("sampled" if systems["designed_discrete"] else "continuous")


def _trial(args, systems, inputs) -> tuple[float, np.ndarray, dict]:
    """Sample time, y_d and the artifact's description of it, after the checks that need no work."""
    if args.reference:
        given = [f"--{k}" for k in _SINE if getattr(args, k) is not None]
        if given:
            raise ConfigError(f"--reference '{args.reference}' gives y_d; {', '.join(given)} describe the sine it "
                              "replaces: give one or the other")
        # without --dt or an export's rate, the file's own step is the sample time
        _, yd, dt = read_reference(args.reference, _sample_time(args, systems, None))
        inputs["reference"] = args.reference
        if abs(yd[0]) > 1e-9 * np.max(np.abs(yd)):
            print(f"ilc simulate: warning: --reference '{args.reference}' starts at y_d(0) = {yd[0]:g} deg; the "
                  "trials start from rest, so every trial begins with that error", file=sys.stderr)
        _check_samples(yd.size, dt, args.iterations, f"--reference '{args.reference}'")
        return dt, yd, {"file": str(args.reference), "samples": int(yd.size), "dt": dt}
    sine = {k: _SINE[k] if getattr(args, k) is None else getattr(args, k) for k in _SINE}
    dt = _sample_time(args, systems, _DEFAULT_DT)
    if not (math.isfinite(sine["duration"]) and sine["duration"] > 0):
        raise ConfigError(f"--duration {sine['duration']!r}: expected a positive trial length in seconds")
    samples = int(round(sine["duration"] / dt)) + 1
    _check_samples(samples, dt, args.iterations, f"a {sine['duration']:g} s trial")
    frequency = sine["frequency"]
    if frequency > 0 and sine["duration"] < 0.999 * math.pi / frequency:
        print(f"ilc simulate: warning: the trial ({sine['duration']:g} s) is shorter than half a period of the "
              f"reference ({math.pi / frequency:.4g} s at --frequency {frequency:g} rad/s): y_d only rises during a "
              "trial and never comes back; was a longer --duration or a higher --frequency meant?", file=sys.stderr)
    _, yd = sine_reference(sine["amplitude"], frequency, sine["duration"], dt)
    return dt, yd, {"sine": sine}


def _sample_time(args, systems, default):
    dt = args.dt if args.dt is not None else systems["dt"] or default
    if dt is None:
        return None
    if not (math.isfinite(dt) and dt > 0):
        raise ConfigError(f"'dt' = {dt!r}: expected a finite sample time > 0 s")
    if systems["dt"] and not math.isclose(dt, systems["dt"], rel_tol=1e-12):
        raise ConfigError(f"--dt {dt:g}: '{args.controller}' was exported for dt = {systems['dt']:g} s and runs only "
                          "at that rate; omit --dt, or export at the rate you want")
    return dt


def _check_samples(samples: int, dt: float, iterations: int, what: str) -> None:
    if samples < _MIN_SAMPLES:
        raise ConfigError(f"--dt {dt:g} s leaves {samples} samples in {what}; expected at least {_MIN_SAMPLES}"
                          + (f" (dt <= {(samples - 1) * dt / (_MIN_SAMPLES - 1):.3g} s)" if samples > 1 else ""))
    check_memory(iterations, samples)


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
    return {"C": C, "Gn": Gn, "W1": W1, "W2": W2, "filter": F, "truth": truth, "export": False, "dt": None,
            "designed_discrete": False}, inputs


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
            "dt": discrete.dt, "designed_discrete": discrete.source == "discrete design"}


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
