"""Report section of the arm case (issue 14): the 2-DOF arm as the rig.

Reads the stages ``arm/identify`` (the 2 x 2 plant and its coupling), ``arm/linearize`` (the
arm linearized about the circle's mid-point beside the identified plant, as frequency
responses), ``arm/design`` and ``arm/export`` (the decentralized design, the coupled
sampled-data loop and mu for the coupled plant on the identified plant and the linearization),
``arm/simulate`` (robust ILC with the exported controllers on the nonlinear arm), ``arm/study``
(random arms) and ``arm/adaptive`` (the adaptive ILC of ch. 6 on the same arm and circle), and
the stage times of ``pipeline.json``. Every number is an artifact's; the figures draw the
stored responses (magnitudes and ratios in dB are the only arithmetic done here).
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

from ilcbase.artifacts import decode_array

from .document import Figure, Paragraph, Plot, Section, Table
from .figures import iteration_figure, magnitude_figure
from .layout import ADAPTIVE_VARIANTS, Case

__all__ = ["arm_section"]

# The acceptance of issue 14 for the identified plant, over 0.1-30 rad/s (dB).
_DIAGONAL_DB, _OFF_DIAGONAL_DB = 2.0, 6.0


def arm_section(case: Case) -> list[Section]:
    """Identification and coupling, design and mu, trials, random arms, time of the case."""
    plant = case.artifact("arm", "plant")
    if plant is None:
        return []
    blocks = [*_identification(case, plant), *_design(case), *_trials(case), *_study(case), *_timing(case)]
    return [Section("The 2-DOF arm as the rig", tuple(blocks), key="arm")]


def _db(x):
    with np.errstate(divide="ignore"):
        return 20 * np.log10(np.abs(x))


def _identification(case, plant) -> list:
    p = plant.payload
    row = next(r for r in p["table"] if r["order"] == p["order"])
    fits = " / ".join(f"{f:.2f} %" for f in row["validation_fit"])
    blocks = [Paragraph(
        f"The 2 x 2 plant from the records '{Path(p['records']['estimation']).name}' (estimation) and "
        f"'{Path(p['records']['validation']).name}' (validation), both joints under their digital PD loops at "
        f"{1e3 * p['dt']:g} ms: route {p['route']} (MIMO output error from the commands to the encoder angles, "
        f"integrators {p.get('integrators', 'none')}), order {p['order']} of "
        f"{', '.join(str(r['order']) for r in p['table'])} by mean validation fit (set-point following per "
        f"joint: {fits}).")]
    lin = case.artifact("arm", "linearization")
    if lin is None:
        return blocks
    q, band, errors = lin.payload["q"], lin.payload["band"], lin.payload["error_db"]
    rows = []
    for name, value in errors.items():
        diagonal = name[1] == name[2]
        target = _DIAGONAL_DB if diagonal else _OFF_DIAGONAL_DB
        where = "all of the band" if diagonal else "where above -20 dB of the diagonal"
        rows.append((name, where, "-" if value is None else f"{value:.2f}", f"{target:g}",
                     "below -20 dB everywhere (no target)" if value is None else
                     ("met" if value <= target else "NOT met")))
    blocks.append(Table(
        f"Identified plant against the arm linearized about the circle's mid-point q = ({q[0]:.3f}, {q[1]:.3f}) deg: "
        f"largest |error| over {band[0]:g}-{band[1]:g} rad/s (dB)",
        ("element", "over", "largest |error| (dB)", "target (dB)", "verdict"), tuple(rows), key="arm-fit"))
    omega = lin.array("omega")
    G, L = lin.array("identified"), lin.array("linearization")
    for title, elements, key in (("diagonal", ((0, 0), (1, 1)), "arm-bode-diagonal"),
                                 ("off-diagonal (coupling)", ((0, 1), (1, 0)), "arm-bode-coupling")):
        curves = {}
        for i, j in elements:
            curves[f"G{i + 1}{j + 1} identified"] = _db(G[:, i, j])
            curves[f"G{i + 1}{j + 1} linearization"] = _db(L[:, i, j])
        blocks.append(Figure(f"Arm plant, {title} elements: |G_ij| identified (MIMO OE) and of the linearization "
                             "(deg/V)", Plot(magnitude_figure, (omega, curves), {"ylabel": "magnitude (dB)"}),
                             key=key))
    blocks += _coupling(lin)
    return blocks


def _coupling(lin) -> list:
    """RGA and the off-diagonal-to-diagonal ratio per frequency (sysid.coupling of both plants)."""
    ratio, rga = {}, {}
    omega = np.asarray(lin.payload["coupling"]["omega"])
    for label, key in (("identified", "identified_coupling"), ("linearization", "coupling")):
        c = lin.payload[key]
        r, lam = np.asarray(c["ratio"]), decode_array(c["rga"])
        for i, j in ((0, 1), (1, 0)):
            ratio[f"|G{i + 1}{j + 1}| / |G{i + 1}{i + 1}|, {label}"] = _db(r[:, i, j])
        rga[f"|Lambda_11|, {label}"] = np.abs(lam[:, 0, 0])
        rga[f"RGA number sum|Lambda - I|, {label}"] = np.sum(np.abs(lam - np.eye(lam.shape[1])), axis=(1, 2))
    peak = max((float(np.max(v)), k) for k, v in ratio.items() if "linearization" in k)
    return [
        Paragraph(f"Coupling: the gain from the other joint's drive relative to the joint's own, per frequency, and "
                  f"the relative gain array Lambda = G .* (G^-1)^T (1 on the diagonal and an RGA number of 0 for a "
                  f"decoupled plant). On the linearization the strongest coupling is {peak[1].split(',')[0]} at "
                  f"{peak[0]:.1f} dB."),
        Figure("Arm coupling: off-diagonal-to-diagonal gain ratio per frequency",
               Plot(magnitude_figure, (omega, ratio), {"ylabel": "ratio (dB)"}), key="arm-coupling-ratio"),
        Figure("Arm coupling: relative gain array per frequency",
               Plot(magnitude_figure, (omega, rga), {"ylabel": "|Lambda_11|, RGA number"}), key="arm-coupling-rga"),
    ]


# The designs of the arm case: artifact names (reports.layout) of design, export and trials.
_DESIGNS = {"decentralized": ("controller", "export", "arm-trials"),
            "mimo": ("mimo-controller", "mimo-export", "mimo-trials")}
_NAMES = {"decentralized": "decentralized", "mimo": "MIMO (mu-synthesis)"}
_PLANTS = {"nominal": "identified plant", "truth": "linearization (nonlinear arm at the mid-point)"}


def _designs(case) -> dict:
    """structure -> (controller, export) artifacts of the designs this run configured."""
    found = {}
    for structure, (design, export, _) in _DESIGNS.items():
        controller = case.artifact("arm", design)
        if controller is not None:
            exported = case.artifact("arm", export)
            found[structure] = (controller, exported if exported is not None and exported.payload.get("mimo") else None)
    return found


def _design(case) -> list:
    designs = _designs(case)
    if not designs:
        return []
    blocks = [Paragraph(
        "Designs at the records' sample time: the decentralized design (the thesis's way) is one robust ILC design "
        "(5.3)-(5.8) per joint on the identified diagonal element with the joint's inner PD loop closed, the other "
        "joint's coupling left to the check below; its peaks are each joint's (5.1), decoupled. The MIMO design is "
        "one 2 x 2 controller by mu-synthesis for the coupled plant with its inner loops closed (uncertainty "
        "diag(Delta1, Delta2), W2 per joint, a full 2 x 2 performance block on W1 S); its peak is that mu. "
        + ("" if "mimo" in designs else "No MIMO design is part of this run."))]
    rows = []
    for structure, (controller, _) in designs.items():
        c = controller.payload
        full = c.get("full_order")
        orders = ", ".join(map(str, c["orders"]))
        if full is not None:
            orders += f" (D-K: {full})" if c["orders"][0] != full else " (no reduction qualified)"
        rows.append((_NAMES[structure], orders,
                     ", ".join(f"{p:.4f}" for p in c["peaks"]), f"{1e3 * c['dt']:g} ms"))
    blocks.append(Table("Designs: controller order(s) as exported and the design's own peak(s)",
                        ("design", "controller order", "peak as designed", "sample time"), tuple(rows),
                        key="arm-design"))
    rows, curves = [], {}
    for structure, (_, export) in designs.items():
        if export is None:
            continue
        for k, v in export.payload["checks"].items():
            rows.append((_NAMES[structure], _PLANTS.get(k, k), str(v["poles"]), f"{v['max_pole']:.6f}",
                         "yes" if v["stable"] else "NO", f"{v['mu_peak']:.4f}", f"{v['mu_frequency']:.4g}"))
            curves[f"{_NAMES[structure]}, {_PLANTS.get(k, k).split(' (')[0]}"] = (export.array(f"{k}_mu_omega"),
                                                                                 export.array(f"{k}_mu"))
    if not rows:
        return blocks
    blocks.append(Table(
        "The exported controllers in the coupled sampled-data loop (ZOH plant, inner PD loops, the controllers of "
        "both joints): stability and mu for the coupled plant (diag(Delta1, Delta2) and a full 2 x 2 performance "
        "block, the same figure for both designs; below 1: robust performance)",
        ("design", "plant", "closed-loop poles", "largest |z|", "stable", "mu peak", "at (rad/s)"), tuple(rows),
        key="arm-coupled"))
    for structure, (_, export) in designs.items():
        if export is not None:
            blocks += _mu_where(case, structure, export.payload["checks"])
    blocks.append(Figure("mu (upper bound) for the coupled plant per frequency, each exported design",
                         Plot(magnitude_figure, (None, curves), {"ylabel": "mu", "bound": 1.0}), key="arm-mu"))
    return blocks


def _mu_where(case, structure, checks) -> list:
    """Where mu for the identified plant peaks: the two plants' coupling at that frequency, side by side."""
    lin = case.artifact("arm", "linearization")
    if lin is None or "nominal" not in checks:
        return []
    frequency = checks["nominal"]["mu_frequency"]
    omega = np.asarray(lin.payload["coupling"]["omega"])
    k = int(np.argmin(np.abs(np.log(omega / frequency))))
    ratios = {label: np.asarray(lin.payload[key]["ratio"])[k] for label, key in
              (("identified", "identified_coupling"), ("linearization", "coupling"))}
    text = "; ".join(f"|G{i + 1}{j + 1}| / |G{i + 1}{i + 1}| {_db(ratios['identified'][i, j]):.1f} dB identified, "
                     f"{_db(ratios['linearization'][i, j]):.1f} dB on the linearization" for i, j in ((0, 1), (1, 0)))
    return [Paragraph(f"The {_NAMES[structure]} design: mu for the identified plant peaks at "
                      f"{frequency:.4g} rad/s; there (nearest grid point "
                      f"{omega[k]:.4g} rad/s) {text}.")]


def _trials(case) -> list:
    runs = {structure: case.artifact("arm", names[2]) for structure, names in _DESIGNS.items()}
    runs = {k: v for k, v in runs.items() if v is not None}
    if not runs:
        return []
    rows, series, tool = [], {}, {}
    for structure, trials in runs.items():
        a = trials.payload["arm"]
        rms, sup = np.asarray(a["rms"]), np.asarray(a["sup"])
        tool_rms, tool_sup = 1e3 * np.asarray(a["cartesian_rms"]), 1e3 * np.asarray(a["cartesian_sup"])
        name = f"robust ILC, {_NAMES[structure]}"
        rows += [(f"{name}, joint {j + 1}", f"{rms[0, j]:.4g}", f"{rms[-1, j]:.4g}",
                  f"{100 * rms[-1, j] / rms[0, j]:.2f} %", f"{sup[0, j]:.4g} -> {sup[-1, j]:.4g}") for j in range(2)]
        rows.append((f"{name}, tool point (mm)", f"{tool_rms[0]:.4g}", f"{tool_rms[-1]:.4g}",
                     f"{100 * tool_rms[-1] / tool_rms[0]:.2f} %", f"{tool_sup[0]:.4g} -> {tool_sup[-1]:.4g}"))
        series.update({f"{_NAMES[structure]}, joint {j + 1}": rms[:, j] for j in range(2)})
        tool.update({f"{_NAMES[structure]}, RMS": tool_rms, f"{_NAMES[structure]}, sup": tool_sup})
    for variant in case.outputs.get("arm/adaptive", []):
        adaptive = case.adaptive(variant)
        if adaptive is None:
            continue
        r, s = np.asarray(adaptive.payload["adaptive"]["rms"]), np.asarray(adaptive.payload["adaptive"]["sup"])
        rows += [(f"adaptive ILC ({ADAPTIVE_VARIANTS[variant]}), joint {j + 1}", f"{r[0, j]:.4g}", f"{r[-1, j]:.4g}",
                  f"{100 * r[-1, j] / r[0, j]:.2f} %", f"{s[0, j]:.4g} -> {s[-1, j]:.4g}") for j in range(2)]
        series.update({f"adaptive {variant}, joint {j + 1}": r[:, j] for j in range(2)})
    t = next(iter(runs.values())).payload
    effects = ", ".join(filter(None, (t.get("quantization") and f"encoder {t['quantization']:g} deg",
                                      t.get("voltage_limit") and f"DAC +-{t['voltage_limit']:g} V"))) or "ideal sensors"
    saturated = "; ".join(f"{_NAMES[k]}: {100 * v.payload['arm']['saturated_last']:.1f} %" for k, v in runs.items()
                          if v.payload["arm"].get("saturated_last") is not None)
    K = np.asarray(t["arm"]["rms"]).shape[0]
    return [
        Paragraph(f"Robust ILC V_(k+1) = W1 (V_k + U_k) per joint with the exported controllers in the loop of the "
                  f"nonlinear arm (RK4 under the ZOH), tracking the circle of sec. 6.2 in joint space, {K} trials, "
                  f"{effects}; beside it the adaptive ILC of ch. 6 on the same arm and circle."
                  + (f" Samples at a rail in the last trial: {saturated}." if saturated else "")),
        Table("Trials on the nonlinear arm: RMS error per joint (deg) and of the tool point (mm), first and last "
              "trial", ("run", "RMS trial 1", "RMS last trial", "last / first", "sup first -> last"), tuple(rows),
              key="arm-trials"),
        Figure("Arm: RMS joint error per trial, robust ILC with the exported controllers and adaptive ILC",
               Plot(iteration_figure, (series,), {"ylabel": "RMS error (deg)"}), key="fig-arm-rms"),
        Figure("Arm: Cartesian error of the tool point per trial, robust ILC",
               Plot(iteration_figure, (tool,), {"ylabel": "tool error (mm)"}), key="fig-arm-tool"),
    ]


def _study(case) -> list:
    study = case.artifact("arm", "arm-study")
    if study is None:
        return []
    s = study.payload["study"]
    ratios = decode_array(s["ratios"])
    converged = np.all(ratios <= s["threshold"], axis=1)
    worst = ratios.max(axis=0)
    return [Paragraph(
        f"Random arms: {ratios.shape[0]} arms (bar masses and inertias +-20 %, motor constants +-10 %, joint "
        f"friction 0-0.05 N m s/rad, seed {s['seed']}), each with the same exported controllers of the "
        f"{_NAMES.get(case.config.get('arm', {}).get('designs', ['decentralized'])[0], '')} design and {s['iterations']} "
        f"trials: {int(converged.sum())} of {ratios.shape[0]} ({100 * converged.mean():.1f} %) reach an RMS error of "
        f"at most {100 * s['threshold']:g} % of trial 1 on both joints; worst last/first ratio "
        f"{100 * worst[0]:.2f} % / {100 * worst[1]:.2f} %.")]


def _timing(case) -> list:
    pipeline = case.document("pipeline")
    stages = [s for s in pipeline.payload["stages"] if s["name"].startswith("arm/")]
    if not stages:
        return []
    rows = tuple((s["name"], s["status"], f"{s['ran_seconds']:.1f}") for s in stages)
    total = sum(s["ran_seconds"] for s in stages)
    cached = [s["name"] for s in stages if s["status"] == "cached"]
    note = f" ({len(cached)} of them cached in this run, with the time of the run that made them)" if cached else ""
    return [Table(f"Time of the arm's stages (pipeline.json; the report is not included): {total:.1f} s in all, "
                  f"one after the other{note}", ("stage", "status", "seconds when it ran"), rows, key="arm-time")]
