"""``ilc reduce``: balanced reduction of the identified plant to the nominal model Gn (sec. 4.3.1).

Reads a plant artifact (or a bundled model with ``--bundled``), runs
``robust.balanced_reduction`` and writes the "nominal" artifact: the reduced Gn under
``system`` (state space, balanced) and ``tf`` (the same as a transfer function), the full
model, Hankel singular values, the error bound and measured error, the DC gains; the
``.npz`` sidecar holds the Bode data of figures 4.6-4.9 (``omega`` in rad/s; ``full`` and
``reduced``: complex responses of shape (n, outputs, inputs)) and the error grid
``error_omega``. ``--keep-integrators`` keeps poles on or within ``robust.reduce.AXIS_RTOL``
(relative to the largest pole) of the imaginary axis exactly and reduces the rest (an
identified plant with integrators, such as the arm's 2x2 plant); without it they are refused.
"""

from __future__ import annotations

import argparse
from pathlib import Path

import control
import numpy as np

import ilcdata
from ilcbase.artifacts import check_output, encode_system, read_system, write_artifact
from ilcbase.errors import ConfigError, ModelError
from ilcbase.lti import as_statespace, freqresp
from ilcbase.progress import status
from robust import balanced_reduction

__all__ = ["register", "run", "BUNDLED"]

BUNDLED = ("thesis-g1", "thesis-g2")
_PLANT_KINDS = ("plant", "model", "nominal")
_BODE_POINTS = 600


def register(subparsers) -> None:
    parser = subparsers.add_parser(
        "reduce", help="reduce the plant to the nominal model Gn by balanced SPA (thesis sec. 4.3.1)",
        description="Balanced singular perturbation approximation (4.9) or balanced truncation of the plant; "
        "writes the nominal-model artifact with the Hankel singular values, the error bound, the measured "
        "H-infinity error and the Bode data of figures 4.6-4.9.")
    parser.add_argument("plant", nargs="?", metavar="PLANT.json", help="plant artifact (kind plant or model)")
    parser.add_argument("--bundled", choices=BUNDLED, help="reduce a bundled thesis plant, (4.4) or (4.5)")
    parser.add_argument("--order", type=int, default=3, help="order of the nominal model (default 3, as the thesis)")
    parser.add_argument("--method", choices=("spa", "truncate", "matchdc"), default="spa",
                        help="spa: singular perturbation, exact DC gain (default; matchdc is MATLAB's name for it); "
                        "truncate: balanced truncation")
    parser.add_argument("--keep-integrators", action="store_true",
                        help="keep poles on or near the imaginary axis (integrators; within 1e-6 of the largest pole "
                        "magnitude) exactly and reduce the rest; the error bound is that of the reduced part")
    parser.add_argument("-o", "--output", default="out/nominal.json",
                        help="nominal artifact to write (default out/nominal.json)")
    parser.set_defaults(handler=run)


def run(args: argparse.Namespace) -> int:
    output = check_output(args.output, "-o")     # before any work: nothing is written on bad input
    path = _plant_path(args)
    G = read_system(path, _PLANT_KINDS)
    as_statespace(G, str(path))        # finite and proper, with the file named
    try:
        result = balanced_reduction(G, args.order, args.method,
                                    boundary="keep" if args.keep_integrators else "refuse")
    except ModelError as exc:          # the model's own trouble (e.g. an integrator): name the file
        raise ModelError(f"plant '{path}': {exc}") from None
    omega = np.logspace(np.log10(result.omega[0]), np.log10(result.omega[-1]), _BODE_POINTS)
    payload = {**result.to_dict(), "tf": encode_system(control.tf(result.system)),
               "poles": np.sort_complex(result.system.poles()), "source": str(path)}
    del payload["omega"]   # the error grid is long: it goes to the sidecar with the Bode data
    arrays = {"omega": omega, "full": freqresp(G, omega), "reduced": freqresp(result.system, omega),
              "error_omega": result.omega}
    written = write_artifact(output, "nominal", payload, arrays=arrays, inputs={"plant": path},
                             config={"order": args.order, "method": args.method,
                                     "keep_integrators": args.keep_integrators})
    _summary(result, written)
    return 0


def _plant_path(args) -> Path:
    if args.bundled and args.plant:
        raise ConfigError("give either PLANT.json or --bundled NAME, not both")
    if args.bundled:
        return ilcdata.path(f"{args.bundled}.json")
    if not args.plant:
        raise ConfigError("expected PLANT.json (a plant artifact) or --bundled thesis-g2")
    return Path(args.plant)


def _summary(result, path: Path) -> None:
    hsv = ", ".join(f"{s:.4g}" for s in result.hsv)
    print(f"Hankel singular values: {hsv}")
    print(f"{result.method} to order {result.order}: error bound 2*sum(discarded) = {result.bound:.4g}, "
          f"measured H-inf error {result.error:.4g} at {result.error_frequency:.4g} rad/s")
    part = " of the reduced part" if result.n_boundary else ""
    if result.dc_full.size == 1:
        print(f"DC gain{part}: full {result.dc_full.real.item():.6g}, reduced {result.dc_reduced.real.item():.6g} "
              f"(relative difference {result.dc_error:.2e})")
    else:
        print(f"DC gain{part}: sigma_max full {np.linalg.norm(result.dc_full, 2):.6g}, reduced "
              f"{np.linalg.norm(result.dc_reduced, 2):.6g} (relative difference {result.dc_error:.2e})")
    if result.system.ninputs == 1 and result.system.noutputs == 1:
        tf = control.tf(result.system)
        num = " ".join(f"{c:.4g}" for c in tf.num[0][0])
        den = " ".join(f"{c:.4g}" for c in tf.den[0][0])
        print(f"Gn(s) = [{num}] / [{den}]")
    if result.n_unstable or result.n_boundary:
        print(result.note)
    status(f"wrote {path}")
