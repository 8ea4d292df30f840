"""The multi-channel branches of ``ilc identify``, ``design``, ``export`` and ``simulate`` (issue 14).

Each subcommand keeps one name and dispatches on its input: a record with the columns
``t,r1,r2,..,u1,..,y1,..`` (:func:`sysid.read_mimo_record`) is identified by
:func:`sysid.identify_mimo`; a plant artifact marked ``"mimo"`` gets the decentralized design of
:func:`robust.decentralized_rilc` (one digital ``design_rilc`` per joint on the identified
diagonal with the joint's inner PD loop closed, the thesis's way); a controller artifact marked
``"mimo"`` is checked in the coupled sampled-data loop (:func:`robust.coupled_loop_poles`,
:func:`robust.coupled_mu`) with the identified plant and ``--truth`` and exported one joint at a
time through :func:`robust.export_controller`; an export marked ``"mimo"`` is run by
:func:`ilc.robust_ilc_arm` on the nonlinear arm (``--arms N``: :func:`ilc.arm_study` on random
arms). Options that mean something only for a single channel are refused (exit 2), not ignored.

:func:`write_linearization` is the ``arm/linearize`` stage of ``ilc run``: the arm linearized
about the circle's mid-point beside the identified plant, as frequency responses and coupling.
"""

from __future__ import annotations

import math
import sys
from pathlib import Path

import numpy as np

from ilcbase.artifacts import decode_system, encode_system, read_artifact, write_artifact
from ilcbase.errors import ConfigError, DataError

__all__ = ["is_mimo_record", "mimo_payload", "identify", "design", "export", "simulate", "write_linearization",
           "IDENTIFY_SISO_ONLY", "SIMULATE_SISO_ONLY", "MIMO_ROUTE"]

# `ilc identify --route` for a multi-channel record. "auto" is the direct route: the indirect
# route needs T(z) to |S| where |S| << 1 (below ~3 rad/s on the arm, |S11| = 6e-4 at 0.1 rad/s),
# which the ARX closed loop cannot give (notes of sysid.identify_mimo).
MIMO_ROUTE = {"auto": "direct", "direct": "direct", "discrete": "indirect"}
# Options of `ilc identify` / `ilc simulate` for one channel only, with their defaults: given
# with a multi-channel input they are refused rather than silently ignored.
IDENTIFY_SISO_ONLY = {"controller": None, "variables": None, "dt": None, "fits": None, "friction": "auto",
                      "no_decimate": False, "bootstrap": 10, "select": "parsimony", "tolerance": 0.5,
                      "dc_accuracy": 0.03, "discretization": "tustin"}
SIMULATE_SISO_ONLY = {"plant": None, "w2": None, "filter": None, "delta": 0.5, "truth": None, "dt": None,
                      "reference": None, "duration": None, "amplitude": None, "frequency": None, "hold": "zoh",
                      "noise": None, "monte_carlo": None, "uncertainty": None}
# Frequencies of the identification's coupling and of the comparison with the linearization:
# 0.1-30 rad/s is the band of issue 14's acceptance; the grid goes on to the Nyquist frequency.
_LOW, _BAND = 0.1, 30.0


def is_mimo_record(path) -> bool:
    """Whether a record file is multi-channel: a CSV whose header has an ``r1`` column."""
    path = Path(path)
    if path.suffix.lower() != ".csv" or not path.is_file():
        return False
    with open(path, encoding="utf-8") as handle:
        header = [h.strip() for h in handle.readline().split(",")]
    return "r1" in header


def mimo_payload(path, kinds):
    """The payload of an artifact marked ``"mimo"``, or None (a single-channel artifact or a model file)."""
    path = Path(path)
    if path.suffix.lower() != ".json" or not path.is_file():
        return None
    artifact = read_artifact(path)
    if artifact.kind not in kinds or not artifact.payload.get("mimo"):
        return None
    return artifact


def _refuse_siso_options(args, table, what):
    for key, default in table.items():
        if getattr(args, key, default) != default:
            option = "--" + key.replace("_", "-")
            raise ConfigError(f"'{option}' applies to a single-channel {what}; {_described(args)} is multi-channel "
                              f"(the arm's): leave '{option}' out")


def _described(args) -> str:
    return f"'{getattr(args, 'estimation', None) or getattr(args, 'controller', None) or getattr(args, 'plant', '')}'"


# ---- ilc identify ------------------------------------------------------------------------------

def identify(args) -> int:
    """``ilc identify EST.csv --validate VAL.csv`` on multi-channel records."""
    from sysid import coupling, identify_mimo, read_mimo_record

    _refuse_siso_options(args, IDENTIFY_SISO_ONLY, "record")
    if args.route not in MIMO_ROUTE:
        raise ConfigError(f"'--route' {args.route!r} is not available for a multi-channel record; expected one of "
                          f"{', '.join(MIMO_ROUTE)} (auto = direct: MIMO output error from u to y)")
    est, val = read_mimo_record(args.estimation), read_mimo_record(args.validate)
    for record, path in ((est, args.estimation), (val, args.validate)):
        if record.inputs != record.outputs or record.r.shape[1] != record.outputs:
            raise DataError(f"experiment '{path}': {record.r.shape[1]} set-point, {record.inputs} command and "
                            f"{record.outputs} output columns; expected one r, u and y column per channel")
    if val.outputs != est.outputs:
        raise DataError(f"validation record '{args.validate}' has {val.outputs} channel(s), the estimation record "
                        f"'{args.estimation}' {est.outputs}; expected the same columns r1..r{est.outputs}, "
                        f"u1..u{est.outputs}, y1..y{est.outputs}")
    if not math.isclose(val.dt, est.dt, rel_tol=1e-9):
        raise DataError(f"validation record '{args.validate}' is sampled at {val.dt:g} s, the estimation record at "
                        f"{est.dt:g} s; expected one sample time")
    integrators = np.eye(est.outputs, dtype=int) if args.integrators == "diagonal" else 0
    result = identify_mimo(est, val, args.orders, route=MIMO_ROUTE[args.route], integrators=integrators)
    couple = coupling(result.plant, _grid(est.dt))
    payload = {**result.to_dict(), "mimo": True, "channels": est.outputs, "dt": float(est.dt),
               "integrators": args.integrators or "none", "coupling": couple.to_dict()}
    output = args.output or Path("out") / f"plant-{Path(args.estimation).stem}.json"
    config = {"orders": args.orders, "route": args.route, "integrators": args.integrators}
    write_artifact(output, "plant", payload, inputs={"estimation": args.estimation, "validation": args.validate},
                   config=config)
    _identify_summary(result, couple, est, val)
    print(f"wrote {output}")
    return 0


def _grid(dt: float) -> np.ndarray:
    return np.logspace(math.log10(_LOW), math.log10(0.999 * math.pi / dt), 300)


def _identify_summary(result, couple, est, val) -> None:
    print(f"{est.outputs}-channel records '{est.name}' (estimation), '{val.name}' (validation, set-point following)")
    print(f"route: {result.route}; order | estimation fit % per output | validation fit % per output")
    for row in result.rows:
        fits = ["-" if f is None else " / ".join(f"{x:.2f}" for x in f) for f in (row.estimation_fit,
                                                                                  row.validation_fit)]
        print(f"  {row.order} | {fits[0]} | {fits[1]}{'  <- selected' if row.order == result.order else ''}")
    print(f"plant G(s): {result.plant.noutputs} x {result.plant.ninputs}, {result.plant.nstates} states")
    summary = couple.summary()
    ratios = ", ".join(f"{k} up to {v['peak_db']:.1f} dB at {v['at_rad_s']:.3g} rad/s"
                       for k, v in summary["ratio"].items())
    print(f"coupling: {ratios}; RGA number up to {summary['rga_number_peak']:.3g}")


# ---- ilc design --------------------------------------------------------------------------------

def design_dt(args, artifact) -> float:
    """The decentralized design is digital: --dt, or the records' sample time."""
    if getattr(args, "continuous", False):
        raise ConfigError(f"'--continuous': the decentralized design of the multi-channel plant '{args.plant}' is "
                          "made for the digital loop; give --dt (default: the records' sample time)")
    dt = args.dt if args.dt is not None else artifact.payload.get("dt")
    if not (isinstance(dt, (int, float)) and math.isfinite(dt) and dt > 0):
        raise ConfigError(f"--dt {dt!r}: expected a positive sample time in seconds, e.g. 0.004")
    return float(dt)


def design(args, artifact, dt, omega, check) -> int:
    """``ilc design MIMO_PLANT.json``: the decentralized design (one digital robust ILC design per
    joint, the thesis's way) or, with ``--structure mimo``, one n x n controller by mu-synthesis
    for the coupled plant (:func:`robust.mimo_rilc`); either is then judged on the coupled plant."""
    from ilcbase.progress import status
    from robust import coupled_loop_poles, coupled_mu, inner_closed
    from sysid import controller_system
    from sysid.controller import PDController

    from .options import weight

    for option, value in (("filter", args.filter), ("uncertainty", args.uncertainty),
                          ("cover_minimum", args.cover_minimum)):
        if value is not None:
            raise ConfigError(f"'--{option.replace('_', '-')}' applies to a single-channel design; '{args.plant}' is "
                              "a multi-channel plant: leave it out")
    if args.w2.strip().lower() == "cover":
        raise ConfigError(f"'--w2 cover' applies to a single-channel design; '{args.plant}' is a multi-channel plant: "
                          "give W2 as 'tau=..,r0=..,rinf=..' or a transfer function")
    structure = args.structure or "decentralized"
    payload, inputs = artifact.payload, {"plant": args.plant}
    G = decode_system(payload["system"], f"'{args.plant}', field 'system'")
    inner = _inner_controllers(payload, args.plant, PDController)
    W1, W2 = weight(args.w1, "--w1", inputs), weight(args.w2, "--w2", inputs)
    P = controller_system(inner, dt)
    options = {"omega": omega, "omega_check": check, "max_iterations": args.max_iterations,
               "max_reduced_order": args.max_order, "reduce_rtol": args.reduce_rtol}
    if structure == "mimo":
        # without --omega-check, robust.mimo_rilc's own grid: that of robust.coupled_mu, so its
        # peak and the decentralized design's mu for the coupled plant are on one grid
        options["omega_check"] = check if args.omega_check else None
        record, K = _mimo_design(inner_closed(G, P, dt), W1, W2, dt, options)
    else:
        record, K = _decentralized_design(payload, args.plant, inner, W1, W2, dt, options)
    poles = coupled_loop_poles(G, P, K, dt)
    mu = coupled_mu(G, P, K, W1, W2, dt)
    document = {"mimo": True, "structure": structure, **record, "system": encode_system(K),
                "plant": encode_system(G), "inner": encode_system(P), "inner_controllers": [c.to_dict() for c in inner],
                "w1": encode_system(W1), "w2": encode_system(W2), "dt": dt,
                "coupled": {"plant": "identified", "max_pole": float(np.abs(poles).max()),
                            "mu_peak": float(mu.peak), "mu_frequency": float(mu.peak_frequency)}}
    config = {k: getattr(args, k) for k in ("w1", "w2", "omega", "omega_check", "max_iterations", "max_order",
                                            "reduce_rtol", "dt", "structure")}
    written = write_artifact(args.output, "controller", document, inputs=inputs, config=config,
                             arrays={"coupled_mu_omega": mu.omega, "coupled_mu": mu.upper})
    print(f"coupled loop on the identified plant: largest |z| = {document['coupled']['max_pole']:.6f}; mu for the "
          f"coupled plant (diag(Delta1, Delta2), full performance block) {mu.peak:.4f} at "
          f"{mu.peak_frequency:.4g} rad/s")
    status(f"wrote {written}")
    return 0


def _decentralized_design(payload, path, inner, W1, W2, dt, options):
    from robust import decentralized_rilc, inner_closed
    from sysid import controller_system

    plants = [inner_closed(element, controller_system([inner[i]], dt), dt)
              for i, element in enumerate(_diagonal(payload, path, dt))]
    result = decentralized_rilc(plants, W1, W2, dt=dt, **options)
    orders = [int(d.controller.nstates) for d in result.designs]
    print(f"decentralized design at dt = {dt:g} s: joint controllers of order {', '.join(map(str, orders))}, robust "
          f"performance peaks (5.1) {', '.join(f'{p:.4f}' for p in result.peaks)} (each joint decoupled)")
    return {"decentralized": result.to_dict(), "peaks": result.peaks, "orders": orders}, result.controller


def _mimo_design(T, W1, W2, dt, options):
    from robust import mimo_rilc

    result = mimo_rilc(T, W1, W2, dt=dt, **options)
    print(f"MIMO design at dt = {dt:g} s (mu-synthesis for the coupled plant): controller of order {result.order} "
          f"({result.full.nstates} before reduction), mu peak {result.mu_peak:.4f} ({result.mu_peak_full:.4f} full); "
          f"closed loop on the plant designed for: largest |z| = {result.loop_radius:.6f}")
    return {"mimo_design": result.to_dict(), "peaks": [result.mu_peak], "orders": [result.order],
            "full_order": int(result.full.nstates)}, result.controller


def _diagonal(payload, path, dt):
    """Each joint's own element G_ii(z) of the OE fit: a sub-block of the 2 x 2 realization is not
    minimal (it keeps the other joint's integrator at z = 1, which no inner loop can move)."""
    from sysid.mimo_pem import MimoOEModel

    if payload.get("route") != "direct":
        raise ConfigError(f"'{path}': route {payload.get('route')!r}; the decentralized design needs the direct "
                          "route's per-element model (ilc identify --route direct, the default for the arm)")
    model = MimoOEModel.from_dict(payload["oe"])
    if not math.isclose(model.dt, dt, rel_tol=1e-9):
        raise ConfigError(f"--dt {dt:g}: '{path}' was identified at {model.dt:g} s, and the joints' elements are "
                          f"discrete at that rate; design at --dt {model.dt:g}")
    return [model.element(i, i) for i in range(len(model.rows))]


def _inner_controllers(payload, path, PDController):
    records = payload.get("controller")
    if not isinstance(records, list) or not records or not all(isinstance(r, dict) for r in records):
        raise ConfigError(f"'{path}', field 'controller': expected the PD controller of each joint's inner loop "
                          f"(a list, as the arm records' sidecars give), got {records!r}")
    return tuple(PDController.from_dict(c, where=f"'{path}', field 'controller[{j}]'") for j, c in enumerate(records))


# ---- ilc export --------------------------------------------------------------------------------

def export(args, artifact, refuse) -> int:
    """``ilc export MIMO_CONTROLLER.json``: the coupled loop checked, then one export per joint.

    ``refuse`` prints the refusal of an unstable loop (exit 3) in the words of ``ilc export``.
    """
    from ilcbase.progress import status
    from robust import coupled_loop_poles, coupled_mu, learning_law

    from .options import system_file, weight

    payload, path, inputs = artifact.payload, args.controller, {"controller": args.controller}
    dt = float(payload["dt"])
    if args.dt is not None and not math.isclose(args.dt, dt, rel_tol=1e-12):
        raise ConfigError(f"'{path}' was designed for the digital loop at dt = {dt:g} s; omit --dt (or give {dt:g})")
    if args.prewarp is not None:
        raise ConfigError(f"'--prewarp': '{path}' is a digital design, exported as designed; leave --prewarp out")

    def field(key):
        return decode_system(payload[key], f"'{path}', field '{key}'")

    systems = {"nominal": system_file(args.plant, "--plant", inputs) if args.plant else field("plant"),
               "truth": system_file(args.truth, "--truth", inputs) if args.truth else None}
    W1 = weight(args.w1, "--w1", inputs) if args.w1 else field("w1")
    W2 = weight(args.w2, "--w2", inputs) if args.w2 else field("w2")
    P, C = field("inner"), field("system")
    for name, G in systems.items():
        if G is not None and (G.noutputs, G.ninputs) != (C.ninputs, C.noutputs):
            raise ConfigError(f"the {name} plant is {G.noutputs} x {G.ninputs}; '{path}' controls "
                              f"{C.ninputs} joints: expected a {C.ninputs} x {C.ninputs} plant")
    checks, arrays = {}, {}
    for name, G in systems.items():
        if G is None:
            continue
        poles = coupled_loop_poles(G, P, C, dt)
        mu = coupled_mu(G, P, C, W1, W2, dt)
        checks[name] = {"max_pole": float(np.abs(poles).max()), "stable": bool(np.abs(poles).max() < 1.0),
                        "poles": int(poles.size), "mu_peak": float(mu.peak), "mu_frequency": float(mu.peak_frequency)}
        arrays.update({f"{name}_mu_omega": mu.omega, f"{name}_mu": mu.upper})
    unstable = [name for name, c in checks.items() if not c["stable"]]
    if unstable and not args.force:
        for name in unstable:
            refuse(f"the controller destabilizes the coupled sampled-data loop with the {name} plant at dt = {dt:g} s: "
                   f"largest closed-loop |z| = {checks[name]['max_pole']:.6g} > 1. Remedies: a W2 that covers the "
                   "coupling, or the MIMO design; --force writes it anyway. Nothing was written.")
        return 3
    learning = learning_law(W1, dt)
    prefix = Path(args.output)
    writer = _export_mimo if payload.get("structure") == "mimo" else _export_joints
    files = writer(payload, C, dt, prefix, args, {"inputs": inputs, "learning": learning, "forced": bool(unstable),
                                                  "w1": encode_system(W1), "w2": encode_system(W2)})
    document = {"mimo": True, "structure": payload.get("structure", "decentralized"), "dt": dt, **files,
                "learning": learning.to_dict(), "w1": encode_system(W1), "w2": encode_system(W2),
                "inner": payload["inner"], "plant": encode_system(systems["nominal"]),
                "truth": None if systems["truth"] is None else encode_system(systems["truth"]),
                "checks": checks, "forced": bool(unstable), "peaks": payload.get("peaks")}
    top = write_artifact(prefix.with_suffix(".json"), "export", document, arrays=arrays, inputs=inputs,
                         config={"format": args.format, "name": args.name, "force": args.force})
    for name, c in checks.items():
        print(f"coupled sampled-data loop with the {name} plant: {'stable' if c['stable'] else 'UNSTABLE'}, largest "
              f"|z| = {c['max_pole']:.6f} ({c['poles']} poles); mu for the coupled plant {c['mu_peak']:.4f} at "
              f"{c['mu_frequency']:.4g} rad/s")
    if unstable:
        print("written with --force although a coupled loop is unstable; the artifact says so")
    status(f"wrote {top}")
    return 0


def _export_joints(payload, C, dt, prefix, args, common):
    """The decentralized design: each joint's SISO controller through the SISO export (sections)."""
    from ilcbase.progress import status
    from robust import discretize, export_controller

    joints = []
    for i in range(len(payload["decentralized"]["designs"])):
        discrete = discretize(C[i, i], dt)
        record = {"joint": i + 1, "of": prefix.with_suffix(".json").name, "w1": common["w1"], "w2": common["w2"],
                  "plant": payload["decentralized"]["plants"][i], "filter_included": False}
        written = export_controller(discrete, prefix.with_name(f"{prefix.name}-joint{i + 1}"), args.format,
                                    c_name=f"{args.name}_joint{i + 1}", inputs=common["inputs"],
                                    learning=common["learning"], forced=common["forced"], record=record)
        joints.append({"joint": i + 1, "file": Path(written["json"]).name if "json" in written else None,
                       "files": sorted(Path(p).name for p in written.values()),
                       "system": encode_system(discrete.implementation)})
        for file in written.values():
            status(f"wrote {file}")
    return {"joints": joints}


def _export_mimo(payload, C, dt, prefix, args, common):
    """The MIMO design: one n x n state-space controller (robust.mimo_controller; C with an n-in/n-out step)."""
    from ilcbase.progress import status
    from robust import export_controller, mimo_controller

    record = {"of": prefix.with_suffix(".json").name, "w1": common["w1"], "w2": common["w2"]}
    written = export_controller(mimo_controller(C, dt), prefix.with_name(f"{prefix.name}-mimo"), args.format,
                                c_name=args.name, inputs=common["inputs"], learning=common["learning"],
                                forced=common["forced"], record=record)
    for file in written.values():
        status(f"wrote {file}")
    return {"controller": {"file": Path(written["json"]).name if "json" in written else None,
                           "files": sorted(Path(p).name for p in written.values())}}


# ---- ilc simulate ------------------------------------------------------------------------------

def simulate(args, artifact) -> int:
    """``ilc simulate MIMO_EXPORT.json``: robust ILC on the nonlinear arm, or ``--arms N`` random arms."""
    from ilcbase.progress import status
    from ilc import arm_study, robust_ilc_arm

    from .options import weight

    _refuse_siso_options(args, SIMULATE_SISO_ONLY, "controller")
    payload, path, inputs = artifact.payload, Path(args.controller), {"controller": str(args.controller)}
    controllers = _exported_controllers(payload, path, inputs)
    W1 = weight(args.w1, "--w1", inputs) if args.w1 else decode_system(payload["w1"], f"'{path}', field 'w1'")
    options = {"quantization": args.quantization or None, "voltage_limit": args.saturation or None,
               "inner": decode_system(payload["inner"], f"'{path}', field 'inner'"), "dt": float(payload["dt"])}
    config = {"iterations": args.iterations, "arms": args.arms, "seed": args.seed, **_plain(options)}
    if args.arms:
        from .parallel import stage_jobs

        study = arm_study(controllers, W1, args.arms, seed=args.seed, iterations=args.iterations,
                          jobs=args.jobs or stage_jobs(), **options)
        document = {"mimo": True, "study": study.to_dict(), "fraction": study.fraction, "arms": args.arms,
                    **_plain(options)}
        written = write_artifact(args.output, "trials", document, inputs=inputs, config=config)
        worst = study.ratios.max(axis=0)
        print(f"{args.arms} random arms, {args.iterations} trials each: {100 * study.fraction:.1f} % reach <= "
              f"{100 * study.threshold:g} % of trial 1 on both joints; worst {100 * worst[0]:.2f} % / "
              f"{100 * worst[1]:.2f} %")
    else:
        result = robust_ilc_arm(controllers, W1, args.iterations, **options)
        written = write_artifact(args.output, "trials", _trials_document(result, options),
                                 arrays=_trials_arrays(result), inputs=inputs, config=config)
        print(result.summary())
    status(f"wrote {written}")
    return 0


def _exported_controllers(payload, path, inputs):
    """The controllers as the target runs them, read from the export's files (as a SISO export is)."""
    from robust import read_export

    if payload.get("structure") == "mimo":
        parts = [{"label": "the MIMO controller", "key": "controller", **payload["controller"]}]
    else:
        parts = [{"label": f"joint {j['joint']}", "key": f"joint{j['joint']}", **j} for j in payload["joints"]]
    controllers = []
    for part in parts:
        if not part.get("file"):
            raise ConfigError(f"'{path}': {part['label']} was exported without JSON; export with --format json,... "
                              "so its controller can be run")
        file = path.with_name(part["file"])
        if not file.is_file():
            raise ConfigError(f"'{path}': the export of {part['label']}, '{file}', is missing")
        inputs[part["key"]] = str(file)
        controllers.append(read_export(file).implementation)
    return controllers if len(controllers) > 1 else controllers[0]


def _trials_document(result, options) -> dict:
    saturated = None
    if options["voltage_limit"]:
        saturated = float(np.mean(np.abs(result.volts[-1]) >= 0.999 * options["voltage_limit"]))
    return {"mimo": True, "arm": {"rms": result.rms.tolist(), "sup": result.sup.tolist(),
                                  "ratio": result.ratio.tolist(), "cartesian_rms": result.cartesian_rms.tolist(),
                                  "cartesian_sup": result.cartesian_sup.tolist(), "iterations": int(result.rms.shape[0]),
                                  "saturated_last": saturated, "summary": result.summary()},
            **_plain(options)}


def _plain(options) -> dict:
    """The JSON-able options (the inner loop is in the export the artifact names)."""
    return {k: v for k, v in options.items() if k != "inner"}


def _trials_arrays(result) -> dict:
    """The first and last trials' signals (the whole set is 30 x 5,000 x 2 x 4 doubles; the report needs two)."""
    return {"t": result.t, "reference": result.reference, "error_first": result.errors[0],
            "error_last": result.errors[-1], "volts_last": result.volts[-1]}


# ---- ilc run: arm/linearize --------------------------------------------------------------------

def write_linearization(plant_path, path) -> Path:
    """The arm linearized about the circle's mid-point beside the identified plant (``arm/linearize``).

    Payload: ``system`` (the linearization, volts to deg), ``q`` (deg), both plants' coupling
    (:func:`sysid.coupling`), and the largest |error| in dB of the identified elements over
    0.1-30 rad/s (the diagonal; the off-diagonal where it is above -20 dB of the diagonal, issue
    14's acceptance); arrays ``omega``, ``identified``, ``linearization`` (k x 2 x 2, complex).
    """
    from ilc import circle_midpoint, linearize
    from ilcbase.lti import freqresp
    from sysid import coupling

    plant = read_artifact(plant_path, "plant")
    G = decode_system(plant.payload["system"], f"'{plant_path}', field 'system'")
    q = circle_midpoint()
    L = linearize(q=q)
    omega = _grid(float(plant.payload["dt"]))
    identified, truth = freqresp(G, omega), freqresp(L, omega)
    band = omega <= _BAND
    error = np.abs(20 * np.log10(np.abs(identified[band]) / np.abs(truth[band])))
    ratio = 20 * np.log10(np.abs(truth[band]) / np.abs(np.diagonal(truth[band], axis1=1, axis2=2))[:, :, None])
    errors = {}
    for i in range(G.noutputs):
        for j in range(G.ninputs):
            strong = np.ones(band.sum(), bool) if i == j else ratio[:, i, j] > -20
            errors[f"G{i + 1}{j + 1}"] = float(error[strong, i, j].max()) if strong.any() else None
    payload = {"system": encode_system(L), "q": [float(x) for x in q], "band": [_LOW, _BAND], "error_db": errors,
               # the identified plant's coupling on this grid is the one `ilc identify` stored
               "coupling": coupling(L, omega).to_dict(), "identified_coupling": plant.payload["coupling"]}
    return write_artifact(path, "model", payload, arrays={"omega": omega, "identified": identified,
                                                          "linearization": truth}, inputs={"plant": plant_path})
