"""Report sections "Digital implementation", one per exported link (issue 9): the controller as it runs.

The rig runs the controller at its sample time T: each section gives T, how the controller
became discrete (designed for the digital loop, or Tustin of a continuous design), the
sampled-data loop with the nominal and, on a virtual rig, the true plant (largest closed-loop
|z|, gain, phase and modulus margins: ``ilc export``'s checks), the robust performance curve
|W1 S| + |W2 T| on the unit circle beside the continuous one, and the ILC trials of the export
(``ilc simulate EXPORT.json``) with and without the rig's effects. In the thesis case the
thesis controller exported at 4 ms (stage ``thesis/export``) is set beside link 2's.
"""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np

from .document import Figure, Paragraph, Plot, Section, Table
from .figures import magnitude_figure
from .layout import Case
from .learning import trial_caption

__all__ = ["digital_sections", "loop_cells", "THESIS_DIGITAL_LINK"]

# The thesis designs (and its controller is) for link 2.
THESIS_DIGITAL_LINK = 2
_LOOP_HEADER = ("loop", "stable", "largest |z|", "gain margin", "phase margin", "min |1 + L|",
                "|W1 S| + |W2 T| peak")


def digital_sections(case: Case) -> list[Section]:
    sections = []
    for name in case.linked("export"):
        export = case.artifact(name, "export")
        if export is not None:
            sections.append(_link_digital(case, name, export))
    return sections


def loop_cells(figures: dict) -> tuple[str, ...]:
    """The sampled-data figures of one checked loop (an export's ``sampled.<check>``) as table cells."""
    gm = "none" if figures["gain_margin_frequency"] is None else \
        f"{figures['gain_margin']:.4g} at {figures['gain_margin_frequency']:.4g} rad/s"
    pm = "no crossover" if figures["phase_margin"] is None else \
        f"{figures['phase_margin']:.4g} deg at {figures['phase_margin_frequency']:.4g} rad/s"
    rp = "-" if figures.get("rp_peak") is None else \
        f"{figures['rp_peak']:.4g} at {figures['rp_peak_frequency']:.4g} rad/s"
    return ("yes" if figures["stable"] else "NO", f"{figures['max_pole']:.6f}", gm, pm,
            f"{figures['modulus_margin']:.4g} at {figures['modulus_margin_frequency']:.4g} rad/s", rp)


def _thesis_beside(case: Case, name: str):
    """The thesis controller's 4 ms export, beside link 2 in the thesis case; else None."""
    if case.thesis and case.link(name).get("thesis_link") == THESIS_DIGITAL_LINK:
        return case.artifact("thesis", "export")
    return None


def _link_digital(case: Case, name: str, export) -> Section:
    p = export.payload
    link = case.link(name)
    truth = Path(link["truth"]).name if link.get("truth") else "the true plant"
    thesis = _thesis_beside(case, name)
    blocks = [Paragraph(_implementation_text(name, p, link)), _loops_table(name, p, truth, thesis)]
    blocks.append(_rp_figure(case, name, export, thesis))
    trials = _trials_table(case, name)
    if trials is not None:
        blocks += trials
    return Section(f"Digital implementation: {name}", tuple(blocks), key=f"digital-{name}")


def _implementation_text(name, p, link) -> str:
    sos = np.asarray(p["sos"]["data"]).reshape(p["sos"]["shape"])
    text = (f"{name}: the controller runs at T = {1000 * p['dt']:g} ms (Nyquist frequency {math.pi / p['dt']:.4g} "
            f"rad/s) as {sos.shape[0]} second-order sections (difference equation of order {len(p['denominator']) - 1};"
            f" formats {link['export']['formats'].replace(',', ', ')}). ")
    if p["max_deviation_db"] is None:
        text += ("It was designed for this digital loop (ZOH plant, Tustin weights; ilc design --dt) and is exported "
                 "as designed: the figures of the design are those of the exported controller.")
    else:
        warp = "" if p["prewarp"] is None else f", prewarped at {p['prewarp']:g} rad/s"
        text += (f"It was designed in continuous time and discretized by Tustin{warp}: |C(z)| is within "
                 f"{p['max_deviation_db']:.3g} dB of |C(s)| up to {p['band']:.4g} rad/s.")
    if p.get("filter_included"):
        text += " The design's filter runs in series with it and is part of the export."
    text += (" The export stage checked the sampled-data loop (plant by ZOH: the DAC holds the command, the encoder "
             "samples the output) before writing: closed-loop poles, margins, and (5.1) on the unit circle.")
    if p.get("forced"):
        text += " A checked loop is UNSTABLE; the export was written only because export.force was set."
    return text


def _loops_table(name, p, truth, thesis) -> Table:
    label = {"nominal": f"{name} export with the nominal Gn", "truth": f"{name} export with {truth}"}
    rows = [(label[check], *loop_cells(p["sampled"][check])) for check in ("nominal", "truth")
            if check in p["sampled"]]
    if thesis is not None:
        t = thesis.payload["sampled"]
        rows += [(f"thesis controller at {1000 * thesis.payload['dt']:g} ms with {plant}", *loop_cells(t[check]))
                 for check, plant in (("nominal", "(4.11)"), ("truth", "(4.5)")) if check in t]
    caption = f"{name}: the sampled-data loop at {1000 * p['dt']:g} ms"
    if thesis is not None:
        caption += " beside the thesis controller exported the same way (W2 (5.10) in its peak)"
    return Table(caption, _LOOP_HEADER, tuple(rows), key=f"sampled-{name}")


def _rp_figure(case: Case, name, export, thesis) -> Figure:
    curves = {f"{name}, {1000 * export.payload['dt']:g} ms, unit circle": (export.arrays["nominal_omega"],
                                                                           export.arrays["nominal_rp"])}
    analysis = case.artifact(name, "analysis")
    if analysis is not None and analysis.payload.get("dt") is None:
        curves[f"{name}, continuous design, continuous loop"] = (analysis.arrays["omega"], analysis.arrays["direct"])
    if thesis is not None:
        curves[f"thesis controller, {1000 * thesis.payload['dt']:g} ms, unit circle"] = (
            thesis.arrays["nominal_omega"], thesis.arrays["nominal_rp"])
        reference = case.artifact("thesis", "analysis")
        if reference is not None:
            curves["thesis controller, continuous loop"] = (reference.arrays["omega"], reference.arrays["direct"])
    caption = (f"{name}: robust performance |W1 S| + |W2 T| of the exported controller on the unit circle (up to the "
               f"Nyquist frequency) with the nominal Gn and the design's weights")
    if len(curves) > 1:
        caption += ", beside the continuous loop" + (" and the thesis controller (its own W2 (5.10), on (4.11))"
                                                   if thesis is not None else "")
    return Figure(caption, Plot(magnitude_figure, (None, curves), {"ylabel": "|W1 S| + |W2 T|", "bound": 1.0}),
                  key=f"fig-digital-rp-{name}")


def _trials_table(case: Case, name):
    """The export's trials: each configured run, its plant, rig effects, amplitude and result."""
    runs = {v: case.trials(name, v) for v in case.variants(name)}
    runs = {v: a for v, a in runs.items() if a is not None and a.payload.get("export")}
    if not runs:
        return None
    rows = []
    for variant, artifact in runs.items():
        t = artifact.payload["trials"]
        rig = t.get("rig")
        effects = "none" if not rig else ", ".join(
            f"{k} {v:g}" + {"quantization": " deg", "noise": " deg", "saturation": " V"}[k]
            for k, v in rig.items() if v is not None and k != "seed")
        saturated = "-" if not t.get("saturated") else f"{100 * t['saturated'][-1]:.3g} %"
        amplitude = artifact.provenance.get("config", {}).get("amplitude")
        rows.append((trial_caption(case, name, variant), "-" if amplitude is None else f"{amplitude:g}", effects,
                     f"{t['rms'][0]:.4g}", f"{t['rms'][-1]:.4g}",
                     "-" if t.get("limit_rms") is None else f"{t['limit_rms']:.4g}", saturated))
    n = len(next(iter(runs.values())).payload["trials"]["rms"])
    return [Paragraph(f"{name}: the ILC trials of fig. 5.2 run the exported controller as its C code runs it "
                      "(second-order sections) with the exported learning law, in the digital loop: the continuous "
                      "plant between a ZOH DAC and the sampler, exact at the samples. The limit is that of this "
                      "digital loop. Rig effects: encoder quantization, measurement noise and saturation of the "
                      "command at the rails (the learning law learns from the command applied)."),
            Table(f"{name}: ILC trials of the exported controller (RMS error, deg)",
                  ("run", "amplitude (deg)", "rig effects", "RMS, trial 1", f"RMS, trial {n}", "limit of the digital loop",
                   f"saturated samples, trial {n}"), tuple(rows), key=f"export-trials-{name}")]
