"""Report section of thesis ch. 6: adaptive ILC on the 2-DOF manipulator."""

from __future__ import annotations

import numpy as np

from .document import Figure, Paragraph, Section, Table
from .figures import iteration_figure, path_figure, time_figure
from .layout import ADAPTIVE_VARIANTS, Case
from .learning import resolve

__all__ = ["adaptive_section"]


def adaptive_section(case: Case) -> Section:
    """Norms per link (figs. 6.3, 6.4), joint positions (6.5, 6.6), end-effector path (6.7)."""
    runs = {name: case.adaptive(name) for name in ADAPTIVE_VARIANTS}
    runs = {name: a for name, a in runs.items() if a is not None}
    if not runs:
        return Section("Adaptive ILC", (Paragraph("The adaptive ILC stage has not run."),), key="adaptive")
    blocks = [Paragraph(
        "Control law (6.2) with the update (6.3), eta(x) = [x, sgn(x)]: two learned signals for both joints, the "
        "thesis gains KP = diag(0.02, 0.005), KD = diag(0.0002, 0.0001), Gamma = diag(0.0025, 0.0025), on the "
        "actuator-level model of the arm following the circle centred at (0.5, 0) m, radius 0.3 m, T = 20 s, "
        "4 ms control period.")]
    rows = []
    for name, artifact in runs.items():
        a = artifact.payload["adaptive"]
        rms = np.asarray(a["rms"])
        energy = np.asarray(a["energy"])
        hf = a.get("hf_torque_energy")
        rows.append((ADAPTIVE_VARIANTS[name], f"{rms[0, 0]:.4g} -> {rms[-1, 0]:.4g} ({100 * rms[-1, 0] / rms[0, 0]:.1f} %)",
                     f"{rms[0, 1]:.4g} -> {rms[-1, 1]:.4g} ({100 * rms[-1, 1] / rms[0, 1]:.1f} %)",
                     "yes" if np.all(np.diff(energy) <= 0) else "no",
                     "-" if hf is None else f"{hf[-1]:.3g}"))
    blocks.append(Table("Adaptive ILC: RMS error per joint (deg), trial 1 -> last", (
        "variant", "joint 1", "joint 2", "energy (6.4) non-increasing", "HF command energy, last trial (V^2 s)"),
        tuple(rows), key="adaptive-table"))
    main_name, main = next(iter(runs.items()))
    a = main.payload["adaptive"]
    rms, sup = np.asarray(a["rms"]), np.asarray(a["sup"])
    blocks.append(Figure("RMS norm of the tracking error per iteration, link 1 and link 2 (cf. thesis fig. 6.3)",
                         iteration_figure({f"{v}, link {j + 1}": np.asarray(r.payload["adaptive"]["rms"])[:, j]
                                           for v, r in runs.items() for j in range(2)}, ylabel="RMS error (deg)"),
                         key="fig-adaptive-rms"))
    blocks.append(Figure("Infinity norm of the tracking error per iteration (cf. thesis fig. 6.4)",
                         iteration_figure({f"link {j + 1}": sup[:, j] for j in range(2)}, ylabel="sup error (deg)"),
                         key="fig-adaptive-sup"))
    blocks.append(Figure("Composite energy (6.4) per iteration",
                         iteration_figure({"W_k": a["energy"]}, ylabel="energy", log=False), key="fig-adaptive-energy"))
    reference = a["reference"]
    t = resolve(main, reference["t"])
    q_ref = resolve(main, reference["q"])
    joints = resolve(main, a["joints"])
    for j in range(2):
        blocks.append(Figure(f"Joint {j + 1} positions, {ADAPTIVE_VARIANTS[main_name]} (cf. thesis fig. 6.{5 + j})",
                             time_figure(t, {"reference": q_ref[:, j], "trial 1": joints[0, :, j],
                                             f"trial {joints.shape[0]}": joints[-1, :, j]}, ylabel="angle (deg)"),
                             key=f"fig-adaptive-joint{j + 1}"))
    ee = resolve(main, a["end_effector"])
    paths = {}
    if "reference_path" in main.payload:
        xy = resolve(main, main.payload["reference_path"])
        paths["reference circle"] = (xy[:, 0], xy[:, 1])
    paths.update({"trial 1": (ee[0, :, 0], ee[0, :, 1]), f"trial {ee.shape[0]}": (ee[-1, :, 0], ee[-1, :, 1])})
    blocks.append(Figure("End-effector positions (cf. thesis fig. 6.7)", path_figure(paths), key="fig-adaptive-path"))
    return Section("Adaptive ILC", tuple(blocks), key="adaptive")
