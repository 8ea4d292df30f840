"""``ilc analyze``: robust performance of a controller on the nominal model (thesis (5.1), (5.7)).

Reads the nominal plant and the controller (artifacts or model files), the weights as specs
(W1 preset, ``tau=..,r0=..,rinf=..`` or TF text, or model files; defaults from a controller
artifact), and an optional filter in the loop (``--filter 10`` is 10/(s+10)); runs
``robust.robust_performance`` and writes an "analysis" artifact: peak and frequency, mu of M1,
their agreement, the bands where (5.1) fails; the curves go to the ``.npz`` sidecar.

A controller designed for the digital loop (``ilc design --dt``: discrete) is analysed in it,
as the design judged it: the ZOH plant, the weights (and filter) by Tustin, the grid cut at the
Nyquist frequency, which is added; the artifact's ``dt`` says so (null: continuous).
"""

from __future__ import annotations

import argparse
import math
from pathlib import Path

import numpy as np

from ilcbase.artifacts import check_output, decode_system, read_artifact, write_artifact
from ilcbase.errors import ConfigError
from ilcbase.lti import as_lti, is_continuous, poles, sample_time
from ilcbase.progress import status
from robust import robust_performance, tustin, zoh

from .options import frequency_grid, low_pass, system_file, weight

__all__ = ["register", "run"]

_PLANT_KINDS = ("nominal", "plant", "model")
_DEFAULT_GRID = "1e-3:1e5:3000"


def register(subparsers) -> None:
    parser = subparsers.add_parser(
        "analyze", help="robust performance || |W1 S| + |W2 T| ||_inf and mu of M1 (thesis sec. 5.3-5.6)",
        description="Check the robust performance condition (5.1) of a controller on the nominal model, "
        "directly and as mu of M1 (5.5); report the peak, its frequency and where the condition fails.")
    parser.add_argument("--plant", required=True, metavar="NOMINAL.json", help="nominal model Gn (artifact or model)")
    parser.add_argument("--controller", required=True, metavar="C.json", help="controller artifact or model file")
    parser.add_argument("--w1", metavar="SPEC", help="performance weight: preset (thesis, unity, high), TF text or a "
                        "model file (default: the controller artifact's W1)")
    parser.add_argument("--w2", metavar="SPEC", help="uncertainty weight: 'tau=0.01,r0=0.5,rinf=2', TF text or a "
                        "model file (default: the controller artifact's W2)")
    parser.add_argument("--filter", metavar="SPEC", help="filter in the loop: a cut-off in rad/s (10 means "
                        "10/(s+10)), TF text or a model file")
    parser.add_argument("--omega", default=_DEFAULT_GRID, metavar="LOW:HIGH:N",
                        help=f"log-spaced frequency grid in rad/s (default {_DEFAULT_GRID})")
    parser.add_argument("-o", "--output", default="out/analysis.json",
                        help="analysis artifact to write (default out/analysis.json)")
    parser.set_defaults(handler=run)


def run(args: argparse.Namespace) -> int:
    output = check_output(args.output, "-o")     # before any work: nothing is written on bad input
    inputs = {"plant": args.plant, "controller": args.controller}
    Gn = as_lti(system_file(args.plant, "--plant", kinds=_PLANT_KINDS), f"--plant {args.plant}")
    controller = _read_artifact(args.controller, "--controller")
    C = as_lti(decode_system(controller.payload["system"], f"--controller '{args.controller}', field 'system'"),
               f"--controller {args.controller}")
    W1 = _weight(args.w1, "--w1", controller, "w1", inputs)
    W2 = _weight(args.w2, "--w2", controller, "w2", inputs)
    F = low_pass(args.filter, "--filter", inputs) if args.filter else None
    omega = frequency_grid(args.omega, "--omega")
    dt = None if is_continuous(C) or not poles(C).size else sample_time(C)
    if dt:
        Gn, W1, W2, F, omega = _digital_loop(Gn, W1, W2, F, omega, dt)
    result = robust_performance(C, Gn, W1, W2, omega, filter=F)
    payload = {
        "peak": result.peak, "peak_frequency": result.peak_frequency, "mu_peak": result.mu_peak,
        "mu_peak_frequency": result.mu.peak_frequency, "agreement": result.agreement, "holds": result.holds,
        "violations": result.violations, "filtered": result.filtered,
        "closed_loop_poles": result.closed_loop_poles, "plant": Gn, "controller": C, "w1": W1, "w2": W2,
        "filter": F, "dt": dt,
    }
    arrays = {"omega": result.omega, "direct": result.direct, "nominal": result.nominal,
              "stability": result.stability, "mu_upper": result.mu.upper, "mu_lower": result.mu.lower}
    config = {"omega": args.omega, "filter": args.filter, "w1": args.w1, "w2": args.w2}
    written = write_artifact(output, "analysis", payload, arrays=arrays, inputs=inputs, config=config)
    _summary(result, written)
    return 0


def _digital_loop(Gn, W1, W2, F, omega, dt):
    """The loop a digital design runs in: ZOH plant, Tustin weights and filter, the grid up to pi/dt."""
    nyquist = math.pi / dt
    grid = np.append(omega[omega < nyquist], nyquist)
    return (zoh(Gn, dt, name="--plant"), tustin(W1, dt, name="W1"), tustin(W2, dt, name="W2"),
            None if F is None else tustin(F, dt, name="--filter"), grid)


def _read_artifact(path: str, option: str):
    if not Path(path).is_file():
        raise ConfigError(f"{option} '{path}': file not found")
    artifact = read_artifact(path, ("controller", "model"))
    if "system" not in artifact.payload:
        raise ConfigError(f"{option} '{path}': no controller under 'system'; payload keys are "
                          f"{sorted(artifact.payload)}")
    return artifact


def _weight(spec, option, controller, key, inputs):
    """``option``'s weight, or the controller artifact's when the option is not given."""
    if spec is None:
        if controller.payload.get(key) is None:
            raise ConfigError(f"{option} is needed: '{controller.path}' carries no '{key}' "
                              f"(e.g. {option} {'thesis' if key == 'w1' else 'tau=0.01,r0=0.5,rinf=2'})")
        return decode_system(controller.payload[key], f"'{controller.path}', field '{key}'")
    return weight(spec, option, inputs)


def _summary(result, path: Path) -> None:
    verdict = "holds" if result.holds else "is violated"
    print(f"robust performance (5.1): peak |W1 S| + |W2 T| = {result.peak:.5g} at {result.peak_frequency:.4g} rad/s; "
          f"condition {verdict}")
    print(f"mu(M1) (5.7): peak {result.mu_peak:.5g} at {result.mu.peak_frequency:.4g} rad/s "
          f"(agrees with the direct formula to {result.agreement:.1e})")
    for low, high in result.violations:
        print(f"  |W1 S| + |W2 T| > 1 from {low:.4g} to {high:.4g} rad/s")
    status(f"wrote {path}")
