"""``ilc identify``: routes, order sweep and selection on closed-loop records; the plant artifact.

The controller the rig ran comes from the records' sidecars or ``--controller``, given as PD
gains ``kp,kd,fc``, a transfer function as text (in ``s``, or in ``z`` with the record's sample
time) or a model file (any artifact holding a ``system``). Warnings of the stage (a choice at
the edge of the order range, a validation fit far below the estimation fit) are printed as
``ilc identify: warning: ...`` lines and kept in the artifact.
"""

from __future__ import annotations

import argparse
import math
import warnings
from dataclasses import replace
from pathlib import Path

import numpy as np

import ilcdata
from ilcbase.artifacts import read_artifact, read_system, write_artifact
from ilcbase.errors import ConfigError
from robust.tfparse import parse_tf
from sysid import IdentificationWarning, LTIController, PDController, identify, order_range, read_record
from sysid.candidates import FITS
from sysid.controller import DISCRETIZATIONS, controller_from_dict
from sysid.identify import ROUTES
from sysid.selection import SELECTION_RULES

from . import mimo
from .mimo import is_mimo_record

__all__ = ["register", "run", "BUNDLED"]

BUNDLED = ("link1", "link2", "link1-realistic", "link2-realistic")


def register(subparsers) -> None:
    parser = subparsers.add_parser(
        "identify", help="identify the plant from closed-loop records (thesis ch. 4)",
        description="Order sweep of closed-loop fits (ARX, OE/BJ by prediction error, decimated), plant recovery by "
        "the route the records call for (indirect (4.1) on T(z) for a linear loop; direct or projection when "
        "the command saturates), selection by validation fit, residual tests, the uncertainty set of the plant "
        "and experiment advice; writes the plant artifact.",
    )
    parser.add_argument("estimation", nargs="?", help="estimation record: CSV with t,r,u,y (+ JSON sidecar) or .mat")
    parser.add_argument("--validate", metavar="VAL", help="validation record (same formats)")
    parser.add_argument("--bundled", choices=BUNDLED, help="use the bundled virtual-rig records of a link")
    parser.add_argument("--orders", default="3:15", help="orders LOW:HIGH of the sweep (default 3:15)")
    parser.add_argument("--controller", metavar="SPEC",
                        help="the controller the rig ran: PD gains kp,kd,fc (4.2), a transfer function such as "
                        "'0.5(s+2)/(0.1s+1)' (or in z), or a model file; default: from the sidecars")
    parser.add_argument("--discretization", choices=DISCRETIZATIONS, default="tustin",
                        help="how the rig's DSP discretized a continuous --controller (default tustin)")
    parser.add_argument("--variables", metavar="COL=VAR,...", help=".mat files: variable of each column, e.g. r=ref,y=q2")
    parser.add_argument("--dt", type=float, help=".mat files without a time variable: sample time in s")
    parser.add_argument("--route", choices=ROUTES, default="auto",
                        help="auto (default): from the saturation of u; discrete: (4.1) on T(z) with the digital C; "
                        "thesis: d2c(T) then (4.1); direct: u -> y; projection, two-stage: from the part of u r explains")
    parser.add_argument("--select", choices=SELECTION_RULES, default="parsimony",
                        help="order selection: parsimony (default: lowest order within --tolerance points of the best "
                        "validation fit), fit (the best), aic, mdl, fpe")
    parser.add_argument("--tolerance", type=float, default=0.5, help="parsimony tolerance in points of fit (default 0.5)")
    parser.add_argument("--fits", metavar="KINDS", help=f"kinds of fit, comma-separated among {', '.join(FITS)} "
                        "(default arx,oe)")
    parser.add_argument("--friction", default="auto",
                        help="direct route: auto (estimate a Coulomb friction, default), none, or a level in V")
    parser.add_argument("--no-decimate", action="store_true", help="no fits of the decimated record")
    parser.add_argument("--bootstrap", type=int, default=10, help="bootstrap re-identifications for the uncertainty "
                        "set (default 10; 0: none)")
    parser.add_argument("--seed", type=int, default=0, help="seed of the bootstrap (default 0)")
    parser.add_argument("--dc-accuracy", type=float, default=0.03,
                        help="relative DC accuracy the experiment advice aims at (default 0.03)")
    parser.add_argument("--integrators", choices=("diagonal", "none"), help="multi-channel records (t,r1,r2,..): "
                        "the known integrators of the direct route, 'diagonal' when each channel integrates its own "
                        "command (a joint's drive, default none)")
    parser.add_argument("-o", "--output", type=Path, help="plant artifact (default out/plant-<name>.json)")
    parser.set_defaults(handler=run)


def run(args: argparse.Namespace) -> int:
    orders = order_range(args.orders)
    if args.estimation and is_mimo_record(args.estimation):   # t,r1,r2,...: the multi-channel identification
        return mimo.identify(args)
    if args.validate and is_mimo_record(args.validate):
        raise ConfigError(f"validation record '{args.validate}' is multi-channel (r1, r2, ...), the estimation record "
                          f"'{args.estimation}' single-channel; expected records of the same columns")
    if args.integrators is not None:
        raise ConfigError(f"'--integrators' applies to multi-channel records (t,r1,r2,...); '{args.estimation}' has "
                          "one channel: leave it out")
    fits = _fits(args.fits)
    friction = _friction(args.friction)
    est_path, val_path, label = _record_paths(args)
    variables = _variables(args.variables)
    estimation, validation = (_with_parsed_controller(read_record(p, variables=variables, dt=args.dt))
                              for p in (est_path, val_path))
    controller = _controller(args.controller, args.discretization, estimation.dt) if args.controller else None
    with warnings.catch_warnings(record=True) as seen:
        warnings.simplefilter("always", IdentificationWarning)
        result = identify(estimation, validation, orders, controller, route=args.route, select=args.select,
                          tolerance=args.tolerance, fits=fits, decimate=not args.no_decimate, friction=friction,
                          bootstrap=args.bootstrap, seed=args.seed, dc_accuracy=args.dc_accuracy)
    _report(result, estimation, validation, orders)
    for message in dict.fromkeys(str(w.message) for w in seen if issubclass(w.category, IdentificationWarning)):
        print(f"ilc identify: warning: {message}")
    output = args.output or Path("out") / f"plant-{label}.json"
    omega, responses = result.uncertainty_response()
    config = {"orders": f"{orders[0]}:{orders[-1]}", "controller": result.controller.to_dict(), "route": args.route,
              "select": args.select, "tolerance": args.tolerance, "fits": list(fits) if fits else None,
              "friction": friction, "decimate": not args.no_decimate, "bootstrap": args.bootstrap,
              "seed": args.seed, "dc_accuracy": args.dc_accuracy, "nk": 1}
    write_artifact(output, "plant", result.to_dict(), inputs={"estimation": est_path, "validation": val_path},
                   config=config, arrays={"uncertainty_omega": omega, "uncertainty_response": responses})
    print(f"wrote {output}")
    return 0


def _report(result, estimation, validation, orders) -> None:
    print(f"orders {orders[0]}..{orders[-1]} on '{estimation.name}', validated on '{validation.name}' "
          "(set-point following):")
    print(f"route: {result.route} ({result.route_reason})")
    print(result.format_table())
    if result.friction is not None:
        print(f"Coulomb friction at the plant input: {result.friction.level:.4g} V")
    test = result.residuals
    if test is not None:
        print(f"residuals: auto-correlation {'white' if test.white else 'not white'} (statistic "
              f"{test.auto_statistic:.4g}, 99 % limit {test.auto_threshold:.4g}); cross-correlation with "
              f"{test.input} {'independent' if test.independent else 'correlated'} (statistic {test.cross_statistic:.4g}, "
              f"limit {test.cross_threshold:.4g})")
    G = result.plant
    poles = np.sort(np.abs(np.asarray(G.poles())))
    print(f"plant G(s): {G.nstates} states, DC gain {float(np.real(G.dcgain())):.6g}, pole magnitudes "
          f"{poles.min():.4g}..{poles.max():.4g} rad/s")
    kinds = [kind for _, kind, _ in result.uncertainty]
    print(f"uncertainty set: {len(kinds)} plants ({kinds.count('sweep')} of the sweep, 1 selected, "
          f"{kinds.count('bootstrap')} bootstrap)")
    if result.advice is not None:
        print(f"experiment: {result.advice.describe()}")


def _with_parsed_controller(record):
    """The record with a text controller of its sidecar parsed (robust.parse_tf), so every later reader has it."""
    spec = record.metadata.get("controller")
    if not (isinstance(spec, dict) and "text" in spec and spec.get("type") == "tf"):
        return record
    where = f"sidecar of '{record.name}', field 'controller'"
    controller = controller_from_dict(spec, where, parse=lambda text, dt: parse_tf(text, dt, name=where))
    return replace(record, metadata={**record.metadata, "controller": controller.to_dict()})


def _controller(text: str, discretization: str, dt: float):
    """--controller: PD gains, a transfer function in s or z, or a model file."""
    spec = text.strip()
    if "," in spec:   # a transfer function has no commas: PD gains (PDController.parse names a bad triple)
        return PDController.parse(spec, discretization)
    if Path(spec).suffix.lower() == ".json" or Path(spec).is_file():
        path = Path(spec)
        if not path.is_file():
            raise ConfigError(f"'--controller': model file '{spec}' not found")
        read_artifact(path)   # names a corrupt file before the system is looked for
        return LTIController(read_system(path), discretization, text=str(path))
    variable_z = "z" in spec and "s" not in spec
    return LTIController(parse_tf(spec, dt if variable_z else 0.0, name="'--controller'"), discretization, text=spec)


def _fits(text):
    if text is None:
        return None
    kinds = [k.strip() for k in text.split(",") if k.strip()]
    bad = [k for k in kinds if k not in FITS]
    if bad or not kinds:
        raise ConfigError(f"'--fits': {text!r}; expected kinds among {', '.join(FITS)}, comma-separated, e.g. arx,oe")
    return tuple(kinds)


def _friction(text: str):
    if text in ("auto", "none"):
        return text
    try:
        value = float(text)
    except ValueError:
        value = math.nan
    if not (math.isfinite(value) and value >= 0):
        raise ConfigError(f"'--friction': {text!r}; expected auto, none or a level >= 0 in V")
    return value


def _record_paths(args) -> tuple[Path, Path, str]:
    if args.bundled:
        if args.estimation or args.validate:
            raise ConfigError("'--bundled' replaces the record arguments; give either --bundled or EST --validate VAL")
        return (ilcdata.path(f"{args.bundled}-square.csv"), ilcdata.path(f"{args.bundled}-varying.csv"),
                args.bundled)
    if not args.estimation or not args.validate:
        raise ConfigError("expected an estimation record and '--validate VAL', or '--bundled LINK'")
    return Path(args.estimation), Path(args.validate), Path(args.estimation).stem


def _variables(text: str | None) -> dict[str, str]:
    if not text:
        return {}
    pairs = [item.split("=") for item in text.split(",")]
    if any(len(p) != 2 or p[0].strip() not in ("t", "r", "u", "y") for p in pairs):
        raise ConfigError(f"'--variables': {text!r}; expected COL=VAR pairs for columns t, r, u, y, e.g. r=ref,y=q2")
    return {p[0].strip(): p[1].strip() for p in pairs}
