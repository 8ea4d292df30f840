"""``ilc export``: the controller discretized for a real-time target (JSON, MATLAB .mat, C).

Reads a controller artifact (``ilc design``) or a bare controller model (e.g. the bundled
``thesis-controller.json``), discretizes ``system`` by Tustin at ``--dt`` (optionally
prewarped), and writes the requested formats beside ``--output`` (a path prefix): an
"export" artifact ``PREFIX.json`` (continuous tf and ss, discrete ss, second-order
sections, difference equation, the checks), ``PREFIX.mat`` and ``PREFIX.h`` + ``PREFIX.c``.
"""

from __future__ import annotations

import argparse
from pathlib import Path

from ilcbase.artifacts import decode_system, read_artifact
from ilcbase.errors import ConfigError
from ilcbase.progress import status
from robust import discretize, export_controller

__all__ = ["register", "run"]


def register(subparsers) -> None:
    parser = subparsers.add_parser(
        "export", help="discretize the controller (Tustin) and write it as JSON, .mat and C code",
        description="Tustin discretization (optional prewarp) of the controller as state space, second-order "
        "sections and a difference equation; a MATLAB .mat file; a C99 header and source with a fixed-size "
        "state and one step function.")
    parser.add_argument("controller", metavar="CONTROLLER.json", help="controller artifact or controller model file")
    parser.add_argument("--dt", type=float, required=True, help="sample time in s (the thesis rig: 0.004)")
    parser.add_argument("--prewarp", type=float, metavar="RAD_S",
                        help="frequency (rad/s) where the discrete response is made exact, e.g. the crossover")
    parser.add_argument("--format", default="json,mat,c", help="comma list of json, mat, c (default all three)")
    parser.add_argument("--name", default="ilc_controller", help="prefix of the C identifiers (default ilc_controller)")
    parser.add_argument("-o", "--output", type=Path, default=Path("out/controller-export"),
                        help="path prefix of the files (default out/controller-export)")
    parser.set_defaults(handler=run)


def run(args: argparse.Namespace) -> int:
    if not Path(args.controller).is_file():
        raise ConfigError(f"CONTROLLER.json '{args.controller}': file not found")
    artifact = read_artifact(args.controller, ("controller", "model"))
    if "system" not in artifact.payload:
        raise ConfigError(f"'{args.controller}': no controller under 'system'; payload keys are {sorted(artifact.payload)}")
    C = decode_system(artifact.payload["system"], f"'{args.controller}', field 'system'")
    discrete = discretize(C, args.dt, prewarp=args.prewarp)
    written = export_controller(discrete, args.output, args.format, c_name=args.name,
                                inputs={"controller": args.controller})
    _summary(discrete, written)
    return 0


def _summary(d, written) -> None:
    warp = "" if d.prewarp is None else f", prewarped at {d.prewarp:.6g} rad/s"
    print(f"Tustin at dt = {d.dt:.6g} s{warp}: {d.sos.shape[0]} second-order sections, order "
          f"{d.denominator.size - 1} difference equation")
    print(f"|C(z)| within {d.max_deviation_db:.3g} dB of |C(s)| up to {d.band:.4g} rad/s (0.1 x Nyquist); "
          f"sections match the state-space model to {d.sos_mismatch:.1e}")
    for path in written.values():
        status(f"wrote {path}")
