"""Report sections of thesis sec. 5.5-5.6: robust ILC trials and their robustness, per simulated link."""

from __future__ import annotations

from pathlib import Path

import numpy as np

from .document import Figure, Paragraph, Plot, Section, Table
from .figures import iteration_figure, magnitude_figure, time_figure
from .layout import Case

__all__ = ["learning_section", "resolve", "trial_caption", "reference_text"]

# The thesis case's runs and the thesis figures they reproduce (RMS, sup, trajectories).
_THESIS_FIGURES = {"thesis": ("5.5", "5.6", "5.7"), "unity": ("5.8", "5.9", "5.10"),
                   "high": ("5.11", "5.12", "5.13"), "filter": ("5.15", "5.16", "5.17")}


def resolve(artifact, value):
    """An array field of a payload: ``{"$array": name}`` points into the artifact's ``.npz``."""
    if isinstance(value, dict) and "$array" in value:
        return artifact.array(value["$array"])
    return np.asarray(value)


def trial_caption(case: Case, link: str, variant: str) -> str:
    """What a robust ILC run of the configuration is, in words (W1, filter, true plant)."""
    config = case.link(link)
    sim = config["simulate"]
    design_w1 = config["design"]["w1"]

    def w1(spec):
        return f"W1 = {spec}" if spec else f"W1 of the design ({design_w1})"

    first = next(iter(sim["w1"].values()))
    if variant == "filter":
        return f"{w1(first)} with the filter {sim['filter']} in series with C"
    if variant == "truth":
        return f"{w1(first)} on the true plant {Path(config['truth']).name} instead of (1 + Delta W2) Gn"
    if variant == "rig" or variant.startswith("rig-"):
        at = "" if variant == "rig" else f", y_d amplitude {variant[4:]} deg"
        return f"{w1(first)} with the rig's effects{at}"
    return w1(sim["w1"].get(variant, ""))


def reference_text(sim) -> str:
    if sim.get("reference"):
        return f"y_d from the file {Path(sim['reference']).name}"
    return f"y_d = {sim['amplitude']:g} sin({sim['frequency']:g} t) deg over {sim['duration']:g} s"


def learning_section(case: Case) -> list[Section]:
    """Norms per iteration, trajectories and the contraction |W1 S_G| for each configured run, per link."""
    sections = []
    for link in case.linked("simulate"):
        runs = {v: case.trials(link, v) for v in case.variants(link)}
        runs = {v: a for v, a in runs.items() if a is not None}
        if runs:
            sections.append(_link_learning(case, link, runs))
    return sections


def _link_learning(case: Case, link: str, runs) -> Section:
    thesis = case.thesis and case.link(link).get("thesis_link") == 2
    sim = case.link(link)["simulate"]
    first = next(iter(runs.values())).payload
    captions = {v: trial_caption(case, link, v) for v in runs}
    digital = bool(first.get("export"))
    what = ("the exported controller in the digital loop (the continuous plant between a ZOH DAC and the sampler)"
            if digital else "the designed controller")
    blocks = [Paragraph(
        f"{link}: trials of the scheme of fig. 5.2, V_(k+1) = W1 (V_k + U_k), V_1 = 0, with {what}, on the true "
        f"plant (1 + Delta W2) Gn with Delta = {first['delta']:g} (or the true plant where named), "
        f"{reference_text(sim)} (rig-effect runs at the amplitude they name), simulated exactly at the "
        f"{1000 * first['trials']['dt']:g} ms samples. The limit (5.2){' of the digital loop' if digital else ''} is "
        "computed independently of the trials.")]
    rows = []
    for v, artifact in runs.items():
        t = artifact.payload["trials"]
        limit = "-" if t.get("limit_rms") is None else f"{t['limit_rms']:.4g}"
        rows.append((captions[v], f"{t['rms'][0]:.4g}", f"{t['rms'][-1]:.4g}", limit, f"{t['sup'][-1]:.4g}",
                     f"{t['contraction']['peak']:.3f}", f"{t['contraction']['peak_omega']:.3g}",
                     "yes" if t["monotone"] else "no"))
    blocks.append(Table(f"{link}: robust ILC trials, RMS and sup norms of the tracking error (deg)",
                        ("run", "RMS, trial 1", f"RMS, trial {len(t['rms'])}", "RMS of limit (5.2)",
                         f"sup, trial {len(t['sup'])}", "max |W1 S_G|", "at rad/s", "monotone"),
                        tuple(rows), key=f"trials-{link}"))
    for v, artifact in runs.items():
        blocks.append(Paragraph(f"{captions[v]}: {artifact.payload['trials']['diagnosis']}"))
    cf = ""
    if thesis:
        figures = ", ".join(f"{a}/{b}" for a, b, _ in (_THESIS_FIGURES[n] for n in runs if n in _THESIS_FIGURES))
        cf = f" (cf. thesis figs. {figures})" if figures else ""
    blocks.append(Figure(f"{link}: RMS norm of the tracking error per iteration{cf}",
                         Plot(iteration_figure, ({captions[v]: a.payload["trials"]["rms"] for v, a in runs.items()},),
                              {"ylabel": "RMS error (deg)"}), key=f"fig-rms-{link}"))
    blocks.append(Figure(f"{link}: sup norm of the tracking error per iteration",
                         Plot(iteration_figure, ({captions[v]: a.payload["trials"]["sup"] for v, a in runs.items()},),
                              {"ylabel": "sup error (deg)"}), key=f"fig-sup-{link}"))
    for v, artifact in runs.items():
        blocks.append(_trajectory_figure(link, v, captions[v], artifact, thesis))
    blocks.append(_contraction_figure(link, runs, captions))
    blocks += _monte_carlo(link, runs)
    return Section(f"Robust ILC simulation: {link}", tuple(blocks), key=f"learning-{link}")


def _trajectory_figure(link, variant, caption, artifact, thesis) -> Figure:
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
    text = f"{link}: output trajectories, {caption}"
    if thesis and variant in _THESIS_FIGURES:
        text += f" (cf. thesis fig. {_THESIS_FIGURES[variant][2]})"
    if last not in shown:
        text += (f"; trial {last + 1} is not drawn: its error reaches {np.max(np.abs(errors[last])):.3g} deg "
                 f"(RMS {t['rms'][-1]:.3g}), see the contraction figure")
    return Figure(text, Plot(time_figure, (time, series), {"ylabel": "position (deg)", "reference": "y_d"}),
                  key=f"fig-trajectory-{link}-{variant}")


def _contraction_figure(link, runs, captions) -> Figure:
    curves, omega = {}, None
    for v, artifact in runs.items():
        c = artifact.payload["trials"]["contraction"]
        omega = resolve(artifact, c["omega"])
        curves[captions[v]] = resolve(artifact, c["sampled"])
    return Figure(
        f"{link}: per-frequency contraction |W1 S_G(jw)| of the true loop: where it reaches 1 the error does not "
        "shrink, where it exceeds 1 that frequency grows from trial to trial",
        Plot(magnitude_figure, (omega, curves), {"ylabel": "|W1 S_G|", "bound": 1.0}), key=f"fig-contraction-{link}")


_UNCERTAINTY_SETS = {
    "continuous": "on G = (1 + Delta W2) Gn in continuous time between the DAC's hold and the sampler",
    "sampled": "on the set the digital design covers, G(z) = ZOH(Gn)(z) (1 + Delta W2) with Delta and W2 at the "
               "w-plane frequency (2/T) tan(omega T/2), i.e. their Tustin images",
}


def _monte_carlo(link, runs) -> list:
    """Robustness beyond a single Delta: random admissible Delta (on the first run's W1)."""
    artifact = next((a for a in runs.values() if "monte_carlo" in a.payload), None)
    if artifact is None:
        return []
    mc = artifact.payload["monte_carlo"]
    s = mc["summary"]
    rms = resolve(artifact, mc["rms"])
    series = {f"sample {i}": rms[i] for i in range(min(rms.shape[0], 40))}
    series[f"worst, sample {s['worst_index']}"] = rms[s["worst_index"]]
    return [
        Paragraph(f"{link}, Monte Carlo: {s['samples']} random stable Delta with ||Delta||_inf <= 1 (scalars and "
                  f"low-order dynamic ones, seed {mc['seed']}), each run for {rms.shape[1]} trials, "
                  f"{_UNCERTAINTY_SETS[mc.get('uncertainty', 'continuous')]}."),
        Table(f"{link}: Monte Carlo summary", ("samples", "converged", "worst final RMS (deg)", "worst sample",
                                                "monotone RMS"),
              ((str(s["samples"]), f"{100 * s['fraction_converged']:.1f} %", f"{s['worst_final_rms']:.4g}",
                str(s["worst_index"]), f"{100 * s['fraction_monotone']:.1f} %"),), key=f"monte-carlo-{link}"),
        Figure(f"{link}: RMS error per iteration for the first {min(rms.shape[0], 40)} random Delta and the worst one",
               Plot(iteration_figure, (series,), {"ylabel": "RMS error (deg)", "legend": False}),
               key=f"fig-monte-carlo-{link}"),
    ]

