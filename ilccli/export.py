"""``ilc export``: the controller for a real-time target (JSON, MATLAB .mat, C), checked in its digital loop.

Reads a controller artifact (``ilc design``) or a bare controller model (e.g. the bundled
``thesis-controller.json``). A continuous controller is discretized by Tustin at ``--dt``
(optionally prewarped); a controller designed for the digital loop (``ilc design --dt``) is
written as designed, at its own sample time only. A filter the design had in the loop runs
digitally in series with the controller and is exported as part of it.

Before anything is written, the controller is analysed in the sampled-data loop
(``robust.sampled_loop``) with the artifact's nominal plant (or ``--plant``) and, with
``--truth``, with a true plant: when a loop is unstable the command exits with code 3 and
names the largest |z| and the remedies; ``--force`` writes the files anyway and the artifact
records that it was forced. The learning law V_{k+1} = W1 (V_k + U_k) is exported beside the
controller (``robust.learning_law``: W1 by Tustin) when W1 is known (the artifact's, or
``--w1``).

Files beside ``--output`` (a path prefix): an "export" artifact ``PREFIX.json`` (continuous
tf and ss when there is one, discrete ss, second-order sections, difference equation, the
learning law, the plant and weights, ``sampled``: the figures of each loop checked, ``forced``)
with the checks' curves in ``PREFIX.npz`` (``<check>_omega``, ``<check>_rp``,
``<check>_sensitivity``), ``PREFIX.mat`` and ``PREFIX.h`` + ``PREFIX.c``. Every option is
checked before the first file is written, so a bad option leaves earlier files untouched.
"""

from __future__ import annotations

import argparse
import math
import sys
from pathlib import Path

import numpy as np

from ilcbase.artifacts import decode_system, encode_system, read_artifact
from ilcbase.errors import ConfigError
from ilcbase.lti import as_statespace, freqresp, is_continuous, sample_time
from ilcbase.progress import status
from robust import discretize, export_controller, learning_law, sampled_loop, tustin
from robust.ccode import check_identifier
from robust.export import check_formats

from . import mimo
from .options import system_file, weight

__all__ = ["register", "run", "EXIT_UNSTABLE"]

# The same code as `ilc design --require-rp`: the result was computed but fails its check.
EXIT_UNSTABLE = 3


def register(subparsers) -> None:
    parser = subparsers.add_parser(
        "export", help="the controller at the rig's sample time, checked in its digital loop, as JSON, .mat and C",
        description="Tustin discretization (optional prewarp) of a continuous controller, or a digitally designed "
        "controller as designed; checked in the sampled-data loop with the nominal (and --truth) plant, refused "
        "(exit 3) when that loop is unstable unless --force; written as state space, second-order sections and a "
        "difference equation, a MATLAB .mat file and C99 code, with the learning law beside it.")
    parser.add_argument("controller", metavar="CONTROLLER.json", help="controller artifact or controller model file")
    parser.add_argument("--dt", type=float, help="sample time in s (the thesis rig: 0.004); default: the sample "
                        "time of a digitally designed controller (required for a continuous one)")
    parser.add_argument("--prewarp", type=float, metavar="RAD_S",
                        help="frequency (rad/s) where the discrete response is made exact, e.g. the crossover")
    parser.add_argument("--format", default="json,mat,c", help="comma list of json, mat, c (default all three)")
    parser.add_argument("--name", default="ilc_controller", help="prefix of the C identifiers (default ilc_controller)")
    parser.add_argument("--plant", metavar="PLANT.json", help="nominal plant of the check (default: the artifact's)")
    parser.add_argument("--truth", metavar="PLANT.json", help="also check (and refuse on) this true plant, e.g. (4.5)")
    parser.add_argument("--w1", metavar="SPEC", help="learning filter W1 (default: the artifact's); preset, TF text "
                        "or model file")
    parser.add_argument("--w2", metavar="SPEC", help="uncertainty weight of the robust performance check (default: "
                        "the artifact's)")
    parser.add_argument("--force", action="store_true", help="write the files even when a sampled-data loop is "
                        "unstable (the artifact records it)")
    parser.add_argument("-o", "--output", type=Path, default=Path("out/controller-export"),
                        help="path prefix of the files (default out/controller-export)")
    parser.set_defaults(handler=run)


def run(args: argparse.Namespace) -> int:
    _check_options(args)
    multi = mimo.mimo_payload(args.controller, ("controller",))
    if multi is not None:   # a decentralized design: the coupled loop checked, one export per joint
        return mimo.export(args, multi, lambda text: print(f"ilc export: error: {text}", file=sys.stderr))
    inputs = {"controller": args.controller}
    systems = _systems(args, inputs)
    dt = _sample_time(args, systems["C"])
    controller = _with_filter(systems["C"], systems["filter"], dt)
    discrete = discretize(controller, dt, prewarp=args.prewarp)
    learning = None if systems["W1"] is None else learning_law(systems["W1"], dt)
    checks = _checks(controller, systems, dt, args.prewarp)
    unstable = {name: check for name, check in checks.items() if not check.stable}
    if unstable and not args.force:
        _refuse(unstable, dt, checks, systems)
        return EXIT_UNSTABLE
    record = {name: None if systems[key] is None else encode_system(systems[key])
              for name, key in (("plant", "Gn"), ("truth", "truth"), ("w1", "W1"), ("w2", "W2"), ("filter", "filter"))}
    record["filter_included"] = systems["filter"] is not None
    written = export_controller(discrete, args.output, args.format, c_name=args.name, inputs=inputs,
                                learning=learning, checks=checks, forced=bool(unstable), record=record)
    _summary(discrete, learning, checks, bool(unstable), written)
    return 0


def _check_options(args) -> None:
    """Every option that needs no file, before anything is read or written (``--name`` first)."""
    check_identifier(args.name, "--name")
    args.format = ",".join(check_formats([f.strip() for f in args.format.split(",")]))
    if args.dt is not None and not (math.isfinite(args.dt) and args.dt > 0):
        raise ConfigError(f"'dt': expected a positive sample time in seconds, got {args.dt!r}")
    if args.prewarp is not None and args.dt is not None and not 0 < args.prewarp < math.pi / args.dt:
        raise ConfigError(f"'prewarp': expected a frequency in (0, {math.pi / args.dt:.6g}) rad/s (below Nyquist "
                          f"for dt={args.dt}), got {args.prewarp!r}")
    for option in ("plant", "truth"):
        path = getattr(args, option)
        if path is not None and not Path(path).is_file():
            raise ConfigError(f"--{option} '{path}': file not found")
    if args.output.is_dir() or str(args.output) in ("", "."):
        raise ConfigError(f"-o '{args.output}': expected a path prefix for the files (e.g. out/link2), "
                          "not a directory")


def _systems(args, inputs) -> dict:
    if not Path(args.controller).is_file():
        raise ConfigError(f"CONTROLLER.json '{args.controller}': file not found")
    artifact = read_artifact(args.controller, ("controller", "model"))
    payload = artifact.payload
    if "system" not in payload:
        raise ConfigError(f"'{args.controller}': no controller under 'system'; payload keys are {sorted(payload)}")

    def field(key):
        value = payload.get(key) if artifact.kind == "controller" else None
        return None if value is None else decode_system(value, f"'{args.controller}', field '{key}'")

    return {
        "C": decode_system(payload["system"], f"'{args.controller}', field 'system'"),
        "Gn": system_file(args.plant, "--plant", inputs) if args.plant else field("plant"),
        "truth": system_file(args.truth, "--truth", inputs) if args.truth else None,
        "W1": weight(args.w1, "--w1", inputs) if args.w1 else field("w1"),
        "W2": weight(args.w2, "--w2", inputs) if args.w2 else field("w2"),
        "filter": field("filter"),
    }


def _sample_time(args, C) -> float:
    if is_continuous(C) or not as_statespace(C).nstates:
        if args.dt is None:
            raise ConfigError("--dt is required for a continuous controller (the rig's sample time, e.g. 0.004)")
        return float(args.dt)
    designed = sample_time(C)
    if args.dt is not None and not math.isclose(args.dt, designed, rel_tol=1e-12):
        raise ConfigError(
            f"'{args.controller}' was designed for the digital loop at dt = {designed:g} s; exporting it at "
            f"--dt {args.dt:g} would resample a controller nobody validated: omit --dt (or give {designed:g}), "
            f"or design for {args.dt:g} s (ilc design NOMINAL.json --dt {args.dt:g})"
        )
    return designed


def _with_filter(C, F, dt):
    """The controller the rig runs: C, or F C when the design had a filter in the loop."""
    if F is None:
        return C
    if is_continuous(C):
        return as_statespace(F, "filter") * as_statespace(C, "controller")
    return tustin(F, dt, name="filter") * as_statespace(C, "controller")


def _checks(controller, systems, dt, prewarp) -> dict:
    weights = (systems["W1"], systems["W2"]) if systems["W1"] is not None and systems["W2"] is not None else (None, None)
    checks = {}
    for name, key in (("nominal", "Gn"), ("truth", "truth")):
        if systems[key] is not None:
            checks[name] = sampled_loop(controller, systems[key], dt, *weights, prewarp=prewarp)
    if not checks:
        print("ilc export: warning: no plant to check the sampled-data loop with (a bare controller model); "
              "give --plant (and --truth) to check it", file=sys.stderr)
    return checks


def _refuse(unstable, dt, checks, systems) -> None:
    designed = not is_continuous(systems["C"]) and as_statespace(systems["C"]).nstates > 0
    for name, check in unstable.items():
        pole = check.poles[np.argmax(np.abs(check.poles))]
        frequency = abs(float(np.angle(pole))) / dt
        remedies = [] if designed else [f"design for the digital loop (ilc design NOMINAL.json --dt {dt:g})"]
        why = ""
        if name == "truth" and "nominal" in checks:
            why, remedy = _outside_uncertainty(check, checks["nominal"], systems["W2"], frequency, dt)
            remedies.append(remedy)
        remedies.append("run the controller faster (a smaller --dt)")
        print(f"ilc export: error: the controller destabilizes the sampled-data loop with the {name} plant at "
              f"dt = {dt:g} s: largest closed-loop |z| = {check.max_pole:.6g} > 1 (a mode at {frequency:.4g} "
              f"rad/s){why}. Remedies: {'; or '.join(remedies)}; --force writes it anyway. Nothing was written.",
              file=sys.stderr)


def _outside_uncertainty(check, nominal, W2, frequency, dt):
    """Why a plant the design was robust for can still be destabilized: it is outside (5.10) there."""
    z = [min(frequency, math.pi / dt)]
    error = abs(freqresp(check.plant, z)[0, 0, 0] / freqresp(nominal.plant, z)[0, 0, 0] - 1.0)
    why = f"; there the sampled plant differs from the nominal by |G/Gn - 1| = {error:.3g}"
    if W2 is not None:
        allowed = abs(freqresp(tustin(W2, dt), z)[0, 0, 0])
        why += f", while the uncertainty weight allows |W2| = {allowed:.3g}"
    return why, f"an uncertainty weight W2 that covers this plant at {frequency:.4g} rad/s (ilc design --w2, " \
                f"e.g. a larger rinf), or a controller that rolls off below it (ilc design --filter)"


def _summary(d, learning, checks, forced, written) -> None:
    if d.source == "discrete design":
        print(f"designed for the digital loop at dt = {d.dt:.6g} s, exported as designed: {d.sos.shape[0]} "
              f"second-order sections, order {d.denominator.size - 1} difference equation")
    else:
        warp = "" if d.prewarp is None else f", prewarped at {d.prewarp:.6g} rad/s"
        print(f"Tustin at dt = {d.dt:.6g} s{warp}: {d.sos.shape[0]} second-order sections, order "
              f"{d.denominator.size - 1} difference equation")
        print(f"|C(z)| within {d.max_deviation_db:.3g} dB of |C(s)| up to {d.band:.4g} rad/s (0.1 x Nyquist); "
              f"sections match the state-space model to {d.sos_mismatch:.1e}")
    for name, c in checks.items():
        verdict = "stable" if c.stable else "UNSTABLE"
        print(f"sampled-data loop with the {name} plant: {verdict}, largest |z| = {c.max_pole:.6g}; " + _margins(c))
    if forced:
        print("written with --force although a sampled-data loop is unstable; the artifact says so")
    if learning is not None:
        print(f"learning law: W1 by Tustin, {learning.sos.shape[0]} second-order section(s), causal over the "
              "stored trial")
    for path in written.values():
        status(f"wrote {path}")


def _margins(c) -> str:
    gm = "none (no gain increase destabilizes it)" if c.gain_margin_frequency is None else \
        f"{c.gain_margin:.4g} at {c.gain_margin_frequency:.4g} rad/s"
    pm = "no gain crossover" if c.phase_margin is None else \
        f"{c.phase_margin:.4g} deg at {c.phase_margin_frequency:.4g} rad/s"
    text = f"gain margin {gm}, phase margin {pm}, min |1 + L| {c.modulus_margin:.4g} at " \
           f"{c.modulus_margin_frequency:.4g} rad/s"
    if c.rp_peak is not None:
        text += f"; |W1 S| + |W2 T| peaks at {c.rp_peak:.5g} at {c.rp_peak_frequency:.4g} rad/s on the unit circle"
    return text
