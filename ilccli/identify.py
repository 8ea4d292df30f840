"""``ilc identify``: order sweep on closed-loop records, plant recovery, the plant artifact."""

from __future__ import annotations

import argparse
from pathlib import Path

import numpy as np

import ilcdata
from ilcbase.artifacts import write_artifact
from ilcbase.errors import ConfigError
from sysid import PDController, identify, order_range, read_record
from sysid.controller import DISCRETIZATIONS
from sysid.identify import ROUTES

__all__ = ["register", "run", "BUNDLED"]

BUNDLED = ("link1", "link2", "link1-realistic", "link2-realistic")


def register(subparsers) -> None:
    parser = subparsers.add_parser(
        "identify", help="identify the plant from closed-loop records (thesis ch. 4)",
        description="ARX order sweep of the closed loop T(z) from set-point r to position y, plant recovery "
        "G = T/((1-T) C) (4.1), conversion to continuous time, set-point-following validation; writes "
        "the plant artifact.",
    )
    parser.add_argument("estimation", nargs="?", help="estimation record: CSV with t,r,u,y (+ JSON sidecar) or .mat")
    parser.add_argument("--validate", metavar="VAL", help="validation record (same formats)")
    parser.add_argument("--bundled", choices=BUNDLED, help="use the bundled virtual-rig records of a link")
    parser.add_argument("--orders", default="3:15", help="ARX orders LOW:HIGH, na = nb = n, nk = 1 (default 3:15)")
    parser.add_argument("--controller", metavar="KP,KD,FC", help="PD gains of (4.2); default: from the sidecar")
    parser.add_argument("--discretization", choices=DISCRETIZATIONS, default="tustin",
                        help="how the rig discretized --controller (default tustin)")
    parser.add_argument("--variables", metavar="COL=VAR,...", help=".mat files: variable of each column, e.g. r=ref,y=q2")
    parser.add_argument("--dt", type=float, help=".mat files without a time variable: sample time in s")
    parser.add_argument("--route", choices=ROUTES, default="discrete",
                        help="discrete: (4.1) on T(z) with the digital C, then d2c (default); thesis: d2c(T) then (4.1)")
    parser.add_argument("-o", "--output", type=Path, help="plant artifact (default out/plant-<name>.json)")
    parser.set_defaults(handler=run)


def run(args: argparse.Namespace) -> int:
    orders = order_range(args.orders)
    controller = PDController.parse(args.controller, args.discretization) if args.controller else None
    est_path, val_path, label = _record_paths(args)
    variables = _variables(args.variables)
    estimation = read_record(est_path, variables=variables, dt=args.dt)
    validation = read_record(val_path, variables=variables, dt=args.dt)
    result = identify(estimation, validation, orders, controller, route=args.route)
    print(f"closed-loop ARX orders {orders[0]}..{orders[-1]} on '{estimation.name}', "
          f"validated on '{validation.name}' (set-point following):")
    print(result.format_table())
    output = args.output or Path("out") / f"plant-{label}.json"
    config = {"orders": f"{orders[0]}:{orders[-1]}", "controller": result.controller.to_dict(), "route": args.route,
              "nk": 1}
    write_artifact(output, "plant", result.to_dict(), inputs={"estimation": est_path, "validation": val_path},
                   config=config)
    G = result.plant
    poles = np.sort(np.abs(np.asarray(G.poles())))
    print(f"plant G(s): {G.nstates} states, DC gain {float(G.dcgain()):.6g}, pole magnitudes "
          f"{poles.min():.4g}..{poles.max():.4g} rad/s")
    print(f"wrote {output}")
    return 0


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
