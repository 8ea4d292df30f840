"""Report section of thesis ch. 6: adaptive ILC on the 2-DOF manipulator."""

from __future__ import annotations

import numpy as np

from .document import Figure, Paragraph, Plot, Section, Table
from .figures import iteration_figure, path_figure, time_figure
from .layout import ADAPTIVE_VARIANTS, Case
from .learning import resolve

__all__ = ["adaptive_section"]


def adaptive_section(case: Case) -> list[Section]:
    """Norms per link (cf. figs. 6.3, 6.4), joint positions (6.5, 6.6), end-effector path (6.7)."""
    runs = {name: case.adaptive(name) for name in case.outputs.get("arm/adaptive", [])}
    runs = {name: a for name, a in runs.items() if a is not None}
    if not runs:
        return []
    blocks = [Paragraph(
        "Control law (6.2) with the update (6.3), eta(x) = [x, sgn(x)]: two learned signals for both joints, the "
        "thesis gains KP = diag(0.02, 0.005), KD = diag(0.0002, 0.0001), Gamma = diag(0.0025, 0.0025), on the "
        "actuator-level model of the arm following the circle centred at (0.5, 0) m, radius 0.3 m, T = 20 s, "
        "4 ms control period.")]
    rows = []
    for name, artifact in runs.items():
        a = artifact.payload["adaptive"]
        rms, energy, hf = np.asarray(a["rms"]), np.asarray(a["energy"]), a.get("hf_torque_energy")
        rows.append((ADAPTIVE_VARIANTS[name],
                     *(f"{rms[0, j]:.4g} -> {rms[-1, j]:.4g} ({100 * rms[-1, j] / rms[0, j]:.1f} %)" for j in range(2)),
                     "yes" if np.all(np.diff(energy) <= 0) else "no", "-" if hf is None else f"{hf[-1]:.3g}"))
    blocks.append(Table("Adaptive ILC: RMS error per joint (deg), trial 1 -> last", (
        "variant", "joint 1", "joint 2", "energy (6.4) non-increasing", "HF command energy, last trial (V^2 s)"),
        tuple(rows), key="adaptive-table"))
    main_name, main = next(iter(runs.items()))
    a = main.payload["adaptive"]
    sup = np.asarray(a["sup"])
    rms_series = {f"{v}, joint {j + 1}": np.asarray(r.payload["adaptive"]["rms"])[:, j] for v, r in runs.items()
                  for j in range(2)}
    blocks.append(Figure("Adaptive ILC: RMS norm of the tracking error per iteration, joints 1 and 2 (cf. thesis fig. 6.3)",
                         Plot(iteration_figure, (rms_series,), {"ylabel": "RMS error (deg)"}), key="fig-adaptive-rms"))
    blocks.append(Figure(f"Adaptive ILC ({main_name}): infinity norm of the tracking error per iteration "
                         "(cf. thesis fig. 6.4)",
                         Plot(iteration_figure, ({f"joint {j + 1}": sup[:, j] for j in range(2)},),
                              {"ylabel": "sup error (deg)"}), key="fig-adaptive-sup"))
    blocks.append(Figure(f"Adaptive ILC ({main_name}): composite energy (6.4) per iteration",
                         Plot(iteration_figure, ({"W_k": a["energy"]},), {"ylabel": "energy", "log": False,
                                                                          "legend": False}),
                         key="fig-adaptive-energy"))
    t, q_ref, joints = resolve(main, a["reference"]["t"]), resolve(main, a["reference"]["q"]), resolve(main, a["joints"])
    for j in range(2):
        series = {"reference": q_ref[:, j], "trial 1": joints[0, :, j], f"trial {joints.shape[0]}": joints[-1, :, j]}
        blocks.append(Figure(f"Adaptive ILC: joint {j + 1} positions, {ADAPTIVE_VARIANTS[main_name]} "
                             f"(cf. thesis fig. 6.{5 + j})",
                             Plot(time_figure, (t, series), {"ylabel": "angle (deg)", "reference": "reference"}),
                             key=f"fig-adaptive-joint{j + 1}"))
    ee = resolve(main, a["end_effector"])
    paths = {}
    if "reference_path" in main.payload:
        xy = resolve(main, main.payload["reference_path"])
        paths["reference circle"] = (xy[:, 0], xy[:, 1])
    paths.update({"trial 1": (ee[0, :, 0], ee[0, :, 1]), f"trial {ee.shape[0]}": (ee[-1, :, 0], ee[-1, :, 1])})
    blocks.append(Figure("Adaptive ILC: end-effector positions (cf. thesis fig. 6.7)",
                         Plot(path_figure, (paths,), {"reference": "reference circle"}), key="fig-adaptive-path"))
    return [Section("Adaptive ILC on the 2-DOF arm", tuple(blocks), key="adaptive")]
