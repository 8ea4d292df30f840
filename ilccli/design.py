"""``ilc design``: the robust ILC controller by mu-synthesis (thesis ch. 5).

Reads the nominal model Gn (a "nominal" artifact from ``ilc reduce``, a plant artifact or a
model file), the weights as specs (W1: preset ``thesis``/``unity``/``high`` or TF text; W2:
``tau=..,r0=..,rinf=..`` or TF text; or model files), runs ``robust.design_rilc`` with one
status line per D-K iteration, and writes the "controller" artifact: the controller to use
under ``system`` (the BSPA-reduced one when it qualifies), ``full``, ``plant``, ``w1``,
``w2``, ``filter``, the peaks, ``rp_achieved`` and the D-K ``history``; the curves go to the
``.npz`` sidecar (``omega``, ``rp``, ``rp_full``: |W1 S| + |W2 T| of the controller used
and of the full one; ``controller``, ``controller_full``: their frequency responses on the
same grid (thesis figs. 5.3, 5.4); ``omega_design``, ``mu_design``: the D-K design grid and
its mu).

With ``--dt T`` the design is made for the digital loop at sample time T (ZOH plant, Tustin
weights; ``robust.design_rilc(..., dt=T)``): ``system``, ``full`` and ``Q`` are discrete, every
peak is on the unit circle up to the Nyquist frequency, and ``ilc export`` writes the
controller as designed. The payload's ``dt`` states the design's sample time (null for a
continuous design, the default and ``--continuous``).

``--w2 cover`` takes W2 from the data (issue 10): ``robust.ucover`` of the uncertainty set of
the plant artifact given by ``--uncertainty`` (``ilc identify``: the sweep's stable plants, the
selected one and bootstrap re-identifications) against Gn, of order at most ``--cover-order``,
at least ``--cover-minimum`` when given (an assumption the data cannot test, e.g. the thesis's
(5.10)). With ``--dt`` the cover holds for the ZOH models on the unit circle through W2's
Tustin image, as the digital design sees it. The artifact's ``cover`` states its order, the
plants, how far the thesis's W2 (5.10) is from covering the same data and where; the ``.npz``
holds ``cover_omega``, ``cover_relative`` (|G_i/Gn - 1| per plant), ``cover_envelope``,
``cover_weight``, ``cover_thesis_w2`` and ``cover_minimum``.

When robust performance (5.1) is not achieved the artifact is still written, the summary
says "robust performance NOT achieved", and ``--require-rp`` makes the exit code 3.
"""

from __future__ import annotations

import argparse
import math
from pathlib import Path

import control
import numpy as np

from ilcbase.artifacts import decode_system, read_artifact, write_artifact
from ilcbase.errors import ConfigError
from ilcbase.lti import freqresp
from ilcbase.progress import status
from robust import design_rilc, ucover, uncertainty_weight

from . import mimo
from .options import frequency_grid, low_pass, renamed, system_file, weight

from .main import EXIT_RP_NOT_ACHIEVED

__all__ = ["register", "run"]

_PLANT_KINDS = ("nominal", "plant", "model")
_CHECK_DEFAULT = "1e-3:1e5:3000"
_COVER = "cover"
# The thesis's W2 (5.10), beside which a cover is reported.
_THESIS_W2 = {"tau": 0.01, "r0": 0.5, "rinf": 2.0}


def register(subparsers) -> None:
    parser = subparsers.add_parser(
        "design", help="robust ILC controller by mu-synthesis (D-K iteration) and BSPA reduction (ch. 5)",
        description="Youla parameterization (5.3) with the generalized plant M_Q (5.8), Q by D-K iteration "
        "(H-infinity K-steps, mu D-steps, D-fits), C by (5.3), then BSPA reduction of C to the lowest order "
        "whose robust performance peak stays within --reduce-rtol of the full controller's.")
    parser.add_argument("plant", metavar="NOMINAL.json", help="nominal model Gn (nominal or plant artifact, model file)")
    parser.add_argument("--w1", default="thesis", metavar="SPEC",
                        help="W1, performance weight and learning filter: preset (thesis, unity, high) or TF text, e.g. "
                        "'1/(0.09s+1)' (default thesis)")
    parser.add_argument("--w2", default="tau=0.01,r0=0.5,rinf=2", metavar="SPEC",
                        help="uncertainty weight (5.10): 'tau=..,r0=..,rinf=..', TF text, a model file, or 'cover': "
                        "from the data of --uncertainty (default the thesis's)")
    parser.add_argument("--uncertainty", metavar="PLANT.json", help="with --w2 cover: the plant artifact (ilc identify) "
                        "whose uncertainty set W2 covers")
    parser.add_argument("--cover-order", type=int, default=3, help="with --w2 cover: highest order of W2 (default 3)")
    parser.add_argument("--cover-minimum", metavar="SPEC", help="with --w2 cover: a weight W2 may not fall below, "
                        "e.g. the thesis's 'tau=0.01,r0=0.5,rinf=2' (default none)")
    timebase = parser.add_mutually_exclusive_group()
    timebase.add_argument("--dt", type=float, metavar="SECONDS",
                          help="design for the digital loop at this sample time (the rig: 0.004): ZOH plant, "
                          "Tustin weights, a discrete controller to export as designed")
    timebase.add_argument("--continuous", action="store_true",
                          help="a continuous design (the default when --dt is not given)")
    parser.add_argument("--filter", metavar="SPEC", help="filter in the loop, designed for: a cut-off in rad/s "
                        "(10 means 10/(s+10)), TF text or a model file")
    parser.add_argument("--omega", metavar="LOW:HIGH:N", help="D-K design grid, log-spaced (default: 40 points "
                        "per decade around the plant's and weights' dynamics); with --dt cut at the Nyquist frequency")
    parser.add_argument("--omega-check", metavar="LOW:HIGH:N",
                        help="dense grid of the reported peaks (robust.design_rilc's omega_check; default "
                        "1e-3:1e5:3000; with --dt the grid is cut at the Nyquist frequency, which is added, and the "
                        "default is the unit-circle image of a w-plane grid, 400 points per decade)")
    renamed(parser, "--check", "--omega-check", "the dense frequency grid LOW:HIGH:N of the reported peaks; "
            "--check is `ilc config --check FILE`")
    parser.add_argument("--structure", choices=("decentralized", "mimo"), help="a multi-channel plant (ilc identify of "
                        "r1,r2,... records): one design per joint (decentralized, the default) or one n x n controller "
                        "by mu-synthesis for the coupled plant (mimo)")
    parser.add_argument("--max-iterations", type=int, default=12, help="cap on D-K iterations (default 12)")
    parser.add_argument("--max-order", type=int, default=6, help="highest order of the reduction (default 6)")
    parser.add_argument("--reduce-rtol", type=float, default=0.02,
                        help="accepted increase of the peak by the reduction (default 0.02 = 2 %%)")
    parser.add_argument("--require-rp", action="store_true",
                        help=f"exit with code {EXIT_RP_NOT_ACHIEVED} when robust performance (5.1) is not achieved")
    parser.add_argument("-o", "--output", type=Path, default=Path("out/controller.json"),
                        help="controller artifact to write (default out/controller.json)")
    parser.set_defaults(handler=run)


def run(args: argparse.Namespace) -> int:
    multi = mimo.mimo_payload(args.plant, ("plant",))
    if multi is not None:   # a multi-channel identification: one digital design per joint
        dt = mimo.design_dt(args, multi)
        return mimo.design(args, multi, dt, _design_grid(args.omega, dt), _check_grid(args.omega_check, dt))
    if args.structure is not None:
        raise ConfigError(f"'--structure' applies to a multi-channel plant (ilc identify of r1,r2,... records); "
                          f"'{args.plant}' is single-channel: leave it out")
    inputs = {"plant": args.plant}
    Gn = system_file(args.plant, "NOMINAL.json", kinds=_PLANT_KINDS)
    W1 = weight(args.w1, "--w1", inputs)
    F = low_pass(args.filter, "--filter", inputs) if args.filter else None
    dt = _sample_time(args)
    cover = _cover(args, Gn, dt, inputs)
    W2 = weight(args.w2, "--w2", inputs) if cover is None else cover[0].system
    omega = _design_grid(args.omega, dt)
    check = _check_grid(args.omega_check, dt)
    design = design_rilc(Gn, W1, W2, dt=dt, filter=F, omega=omega, omega_check=check,
                         max_iterations=args.max_iterations, max_reduced_order=args.max_order,
                         reduce_rtol=args.reduce_rtol, callback=_progress)
    payload, arrays = _artifact(design)
    if cover is not None:
        payload["cover"], cover_arrays = _cover_record(*cover, args)
        arrays.update(cover_arrays)
    config = {k: getattr(args, k) for k in ("w1", "w2", "filter", "omega", "omega_check", "max_iterations",
                                            "max_order", "reduce_rtol", "dt", "uncertainty", "cover_order",
                                            "cover_minimum")}
    written = write_artifact(args.output, "controller", payload, arrays=arrays, inputs=inputs, config=config)
    if cover is not None:
        _cover_summary(payload["cover"])
    _summary(design, written)
    if args.require_rp and not design.rp_achieved:
        return EXIT_RP_NOT_ACHIEVED
    return 0


def _sample_time(args):
    if args.dt is None:
        return None
    if not (math.isfinite(args.dt) and args.dt > 0):
        raise ConfigError(f"--dt {args.dt!r}: expected a positive sample time in seconds, e.g. 0.004")
    return float(args.dt)


def _cover(args, Gn, dt, inputs):
    """(cover, plant labels and kinds, thesis W2 shortfall) for --w2 cover; None for a given W2."""
    if args.w2.strip().lower() != _COVER:
        for option in ("uncertainty", "cover_minimum"):
            if getattr(args, option) is not None:
                raise ConfigError(f"--{option.replace('_', '-')} is used with --w2 cover only; got --w2 {args.w2!r}")
        return None
    if args.uncertainty is None:
        raise ConfigError("--w2 cover needs --uncertainty PLANT.json: the plant artifact of `ilc identify` whose "
                          "uncertainty set the weight is to cover")
    if args.cover_order < 0:
        raise ConfigError(f"--cover-order {args.cover_order}: expected an integer >= 0")
    path = Path(args.uncertainty)
    if not path.is_file():
        raise ConfigError(f"--uncertainty '{path}': file not found")
    inputs["uncertainty"] = str(path)
    plants = read_artifact(path, "plant").payload.get("uncertainty", {}).get("plants") or []
    if not plants:
        raise ConfigError(f"--uncertainty '{path}': the plant artifact has no uncertainty set ('uncertainty.plants' "
                          "is empty); identify again with `ilc identify` (it keeps the sweep's and bootstrap plants)")
    systems = [decode_system(p["system"], f"'{path}', field 'uncertainty.plants[{k}].system'")
               for k, p in enumerate(plants)]
    minimum = weight(args.cover_minimum, "--cover-minimum", inputs) if args.cover_minimum else None
    result = ucover(systems, Gn, args.cover_order, dt=dt, minimum=minimum)
    return result, [(p["label"], p["kind"]) for p in plants], result.shortfall(uncertainty_weight(**_THESIS_W2))


def _cover_record(result, plants, thesis, args):
    """The artifact's ``cover`` and its arrays."""
    record = {"order": result.order, "peak_ratio": result.peak_ratio, "overbound": result.overbound,
              "tried": [list(t) for t in result.tried], "dt": result.dt, "uncertainty": str(args.uncertainty),
              "minimum": args.cover_minimum, "plants": [{"label": l, "kind": k} for l, k in plants],
              "thesis_w2": {"spec": ",".join(f"{k}={v:g}" for k, v in _THESIS_W2.items()), **thesis.to_dict()}}
    arrays = {"cover_omega": result.omega, "cover_relative": result.relative, "cover_envelope": result.envelope,
              "cover_weight": result.weight, "cover_thesis_w2": result.envelope / thesis.ratio}
    if result.minimum is not None:
        arrays["cover_minimum"] = result.minimum
    return record, arrays


def _cover_summary(cover) -> None:
    where = "the ZOH models on the unit circle" if cover["dt"] else "the plants"
    floor = f", at least {cover['minimum']}" if cover["minimum"] else ""
    print(f"W2 from the data: the order-{cover['order']} cover of {len(cover['plants'])} plants of "
          f"'{Path(cover['uncertainty']).name}' ({where}{floor}); mean over-bound {cover['overbound']:.3g} dB")
    t = cover["thesis_w2"]
    if t["covers"]:
        print(f"the thesis's W2 (5.10) covers the same data (largest |G/Gn - 1| / |W2| {t['peak']:.3g})")
    else:
        bands = ", ".join(f"{a:.4g}-{b:.4g}" for a, b in t["bands"])
        print(f"the thesis's W2 (5.10) does not cover the data: |G/Gn - 1| / |W2| up to {t['peak']:.3g} at "
              f"{t['frequency']:.4g} rad/s (above 1 in {bands} rad/s)")


def _design_grid(text, dt):
    """The --omega grid; a digital design's lies below the Nyquist frequency, so a given range
    is cut there."""
    if text is None:
        return None
    grid = frequency_grid(text, "--omega", min_points=8)
    if dt is not None:
        grid = grid[grid < math.pi / dt]
        if grid.size < 8:
            raise ConfigError(f"--omega {text!r}: fewer than 8 points below the Nyquist frequency "
                              f"{math.pi / dt:.6g} rad/s of --dt {dt:g}")
    return grid


def _check_grid(text, dt):
    """The --omega-check grid; a digital design's ends at the Nyquist frequency (frequencies above it
    alias onto lower ones), so a given range is cut there and the Nyquist frequency added."""
    if text is None:
        return frequency_grid(_CHECK_DEFAULT, "--omega-check") if dt is None else None
    grid = frequency_grid(text, "--omega-check", min_points=8)
    if dt is None:
        return grid
    nyquist = math.pi / dt
    if grid[0] >= nyquist:
        raise ConfigError(f"--omega-check {text!r}: starts above the Nyquist frequency {nyquist:.6g} rad/s of --dt {dt:g}")
    return np.append(grid[grid < nyquist], nyquist)


def _progress(it) -> None:
    status(f"D-K iteration {it.index}: gamma {it.gamma:.6g}, mu peak {it.mu_peak:.6g} at "
           f"{it.mu_peak_frequency:.4g} rad/s, D orders {list(it.d_orders)}, K order {it.controller_order} "
           f"({it.seconds:.2f} s)")


def _artifact(design):
    synthesis = design.synthesis
    payload = {
        "system": design.controller, "full": design.full, "Q": design.Q, "plant": design.plant,
        "w1": design.W1, "w2": design.W2, "filter": design.filter,
        "mu_peak": design.mu_peak, "mu_peak_frequency": design.performance.peak_frequency,
        "mu_peak_full": design.mu_peak_full, "rp_achieved": design.rp_achieved,
        "violations": design.performance.violations,
        "order": design.controller.nstates, "full_order": design.full.nstates,
        "reduced_order": design.reduced_order, "reductions": [r.to_dict() for r in design.reductions],
        "reduce_rtol": design.reduce_rtol, "noise_weight": design.noise_weight,
        "history": [it.to_dict() for it in synthesis.history], "best_iteration": synthesis.best_iteration,
        "stop_reason": synthesis.stop_reason, "scaled_norm": synthesis.scaled_norm,
        "tf": control.tf(design.controller), "dt": design.dt,
    }
    omega = design.performance.omega
    arrays = {"omega": omega, "rp": design.performance.direct,
              "rp_full": design.performance_full.direct, "omega_design": synthesis.omega,
              "mu_design": synthesis.mu_upper, "controller": freqresp(design.controller, omega)[:, 0, 0],
              "controller_full": freqresp(design.full, omega)[:, 0, 0]}
    return payload, arrays


def _summary(design, path: Path) -> None:
    full = design.performance_full
    if design.dt is not None:
        print(f"digital design at dt = {design.dt:g} s (ZOH plant, Tustin weights): discrete controller, "
              f"peaks on the unit circle up to {math.pi / design.dt:.4g} rad/s")
    print(f"D-K iteration: {len(design.synthesis.history)} iterations ({design.synthesis.stop_reason}), "
          f"best {design.synthesis.best_iteration}")
    print(f"full controller, order {design.full.nstates}: mu peak {design.mu_peak_full:.5g} at "
          f"{full.peak_frequency:.4g} rad/s")
    if design.reduced_order is not None:
        print(f"reduced by BSPA to order {design.reduced_order}: mu peak {design.mu_peak:.5g} at "
              f"{design.performance.peak_frequency:.4g} rad/s (within {100 * design.reduce_rtol:g} %)")
    else:
        print(f"no BSPA reduction up to order {len(design.reductions)} stays within "
              f"{100 * design.reduce_rtol:g} %: the full controller is used")
    if design.rp_achieved:
        print(f"robust performance achieved: mu = {design.mu_peak:.6g} < 1")
    else:
        print(f"robust performance NOT achieved: mu = {design.mu_peak:.6g} > 1")
    status(f"wrote {path}")


