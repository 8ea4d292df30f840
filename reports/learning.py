"""Report sections of thesis sec. 5.5-5.6: robust ILC trials and their robustness."""

from __future__ import annotations

import numpy as np

from .document import Figure, Paragraph, Section, Table
from .figures import iteration_figure, magnitude_figure, time_figure
from .layout import TRIAL_VARIANTS, Case

__all__ = ["learning_section", "monte_carlo_section", "resolve"]

_THESIS_FIGURES = {"thesis": ("5.5", "5.6", "5.7"), "unity": ("5.8", "5.9", "5.10"),
                   "high": ("5.11", "5.12", "5.13"), "filter": ("5.15", "5.16", "5.17")}


def resolve(artifact, value):
    """An array field of a payload: ``{"$array": name}`` points into the artifact's ``.npz``."""
    if isinstance(value, dict) and "$array" in value:
        return artifact.array(value["$array"])
    return np.asarray(value)


def learning_section(case: Case, group: str) -> Section:
    """Norms per iteration, output trajectories and the contraction |W1 S_G| for each W1 of sec. 5.5."""
    runs = {name: case.trials(group, name) for name in TRIAL_VARIANTS}
    runs = {name: a for name, a in runs.items() if a is not None}
    if not runs:
        return Section("Robust ILC simulation", (Paragraph("The simulation stage has not run."),), key="learning")
    first = next(iter(runs.values())).payload
    blocks = [Paragraph(
        f"Trials of the scheme of fig. 5.2, V_(k+1) = W1 (V_k + U_k), V_1 = 0, on the true plant "
        f"(1 + Delta W2) Gn with Delta = {first['delta']}, y_d = 100 sin(0.1571 t) over 20 s, simulated exactly "
        f"at the {1000 * first['trials']['dt']:g} ms samples. The limit (5.2) is computed independently of the "
        f"trials.")]
    rows = []
    for name, artifact in runs.items():
        t = artifact.payload["trials"]
        limit = "-" if t.get("limit_rms") is None else f"{t['limit_rms']:.4g}"
        rows.append((TRIAL_VARIANTS[name], f"{t['rms'][0]:.4g}", f"{t['rms'][-1]:.4g}", limit,
                     f"{t['sup'][-1]:.4g}", f"{t['contraction']['peak']:.3f}",
                     f"{t['contraction']['peak_omega']:.3g}", "yes" if t["monotone"] else "no"))
    blocks.append(Table("Robust ILC trials: RMS and sup norms of the tracking error (deg)",
                        ("learning filter", "RMS, trial 1", f"RMS, trial {len(t['rms'])}", "RMS of limit (5.2)",
                         f"sup, trial {len(t['sup'])}", "max |W1 S_G|", "at rad/s", "monotone"),
                        tuple(rows), key="trials"))
    for name, artifact in runs.items():
        blocks.append(Paragraph(f"{TRIAL_VARIANTS[name]}: {artifact.payload['trials']['diagnosis']}"))
    figures = ", ".join(f"{a}/{b}" for a, b, _ in (_THESIS_FIGURES[n] for n in runs if n in _THESIS_FIGURES))
    blocks.append(Figure(f"RMS norm of the tracking error per iteration (cf. thesis figs. {figures})",
                         iteration_figure({TRIAL_VARIANTS[n]: a.payload["trials"]["rms"] for n, a in runs.items()},
                                          ylabel="RMS error (deg)"), key="fig-rms"))
    blocks.append(Figure("Sup norm of the tracking error per iteration",
                         iteration_figure({TRIAL_VARIANTS[n]: a.payload["trials"]["sup"] for n, a in runs.items()},
                                          ylabel="sup error (deg)"), key="fig-sup"))
    for name, artifact in runs.items():
        blocks.append(_trajectory_figure(name, artifact))
    blocks.append(_contraction_figure(runs))
    return Section("Robust ILC simulation", tuple(blocks), key="learning")


def _trajectory_figure(name, artifact) -> Figure:
    """y_d and the output of trials 1, 2, the best and the last; a last trial that left the
    reference's scale is named in the caption instead of flattening the others."""
    t = artifact.payload["trials"]
    reference = resolve(artifact, t["reference"])
    errors = resolve(artifact, t["errors"])
    time = np.arange(reference.size) * t["dt"]
    last, best = errors.shape[0] - 1, int(np.argmin(t["rms"]))
    scale = np.max(np.abs(reference))
    shown = sorted({0, min(1, last), best} | ({last} if np.max(np.abs(errors[last])) <= scale else set()))
    series = {"y_d": reference}
    series.update({f"y, trial {k + 1}" + (" (lowest RMS)" if k == best else ""): reference - errors[k] for k in shown})
    caption = f"Output trajectories, {TRIAL_VARIANTS[name]}"
    if name in _THESIS_FIGURES:
        caption += f" (cf. thesis fig. {_THESIS_FIGURES[name][2]})"
    if last not in shown:
        caption += (f"; trial {last + 1} is not drawn: its error reaches {np.max(np.abs(errors[last])):.3g} deg "
                    f"(RMS {t['rms'][-1]:.3g}), see the contraction figure")
    return Figure(caption, time_figure(time, series, ylabel="position (deg)"), key=f"fig-trajectory-{name}")


def _contraction_figure(runs) -> Figure:
    curves = {}
    for name, artifact in runs.items():
        c = artifact.payload["trials"]["contraction"]
        omega = resolve(artifact, c["omega"])
        curves[TRIAL_VARIANTS[name]] = resolve(artifact, c["sampled"])
    return Figure(
        "Per-frequency contraction |W1 S_G(jw)| of the true loop: where it reaches 1 the error does not shrink "
        "(W1 = 1 at high frequency), where it exceeds 1 that frequency grows from trial to trial",
        magnitude_figure(omega, curves, ylabel="|W1 S_G|", bound=1.0), key="fig-contraction")


def monte_carlo_section(case: Case, group: str) -> Section:
    """Robustness beyond the thesis's single Delta = 0.5: random admissible Delta."""
    artifact = case.trials(group, "thesis")
    if artifact is None or "monte_carlo" not in artifact.payload:
        return Section("Monte Carlo robustness", (Paragraph("The Monte Carlo run is not part of this case."),),
                       key="monte-carlo")
    mc = artifact.payload["monte_carlo"]
    s = mc["summary"]
    rms = resolve(artifact, mc["rms"])
    blocks = [
        Paragraph(f"{s['samples']} random stable Delta with ||Delta||_inf <= 1 (scalars and low-order dynamic ones, "
                  f"seed {mc['seed']}), each run for {rms.shape[1]} trials with W1 = 1/(0.09 s + 1)."),
        Table("Monte Carlo summary", ("samples", "converged", "worst final RMS (deg)", "worst sample",
                                      "monotone RMS"),
              ((str(s["samples"]), f"{100 * s['fraction_converged']:.1f} %", f"{s['worst_final_rms']:.4g}",
                str(s["worst_index"]), f"{100 * s['fraction_monotone']:.1f} %"),), key="monte-carlo-table"),
    ]
    series = {f"sample {i}": rms[i] for i in range(min(rms.shape[0], 40))}
    series[f"worst, sample {s['worst_index']}"] = rms[s["worst_index"]]
    figure = iteration_figure(series, ylabel="RMS error (deg)")
    figure.axes[0].get_legend().remove()
    blocks.append(Figure("RMS error per iteration for the first 40 random Delta and the worst one", figure,
                         key="fig-monte-carlo"))
    return Section("Monte Carlo robustness", tuple(blocks), key="monte-carlo")
