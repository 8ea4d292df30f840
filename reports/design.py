"""Report section of thesis sec. 5.3-5.5: the D-K design, and the uncertainty weight W2 a cover drew from the data."""

from __future__ import annotations

import numpy as np

from .document import Figure, Paragraph, Plot, Section, Table
from .figures import bode_figure, cover_figure, iteration_figure, magnitude_figure
from .identification import thesis_response
from .layout import Case
from .thesis_numbers import CONTROLLER_ORDER, RP_LOWER_BOUND, RP_PEAK

__all__ = ["design_section"]


def design_section(case: Case) -> list[Section]:
    """D-K history, controller full vs reduced (cf. figs. 5.3, 5.4), robust performance of both."""
    links = [n for n in case.linked("design") if case.artifact(n, "controller") is not None]
    if not links:
        return []
    text = ("Q is found by mu-synthesis on M_Q (5.8): D-K iteration with H-infinity K-steps through SLICOT SB10AD, "
            "the D-scalings of the mu upper bound, and stable minimum-phase fits of them. C follows from (5.3) and "
            "is reduced by BSPA to the lowest order whose peak stays within the tolerance of the full controller.")
    if case.thesis:
        text += (f" The thesis's controller has order {CONTROLLER_ORDER[0]} and peak {RP_PEAK[0]}; "
                 f"{RP_LOWER_BOUND[1]}.")
    blocks = [Paragraph(text)]
    reference = case.artifact("thesis", "reference")
    for name in links:
        blocks += _link_design(case, name, reference)
    return [Section("Robust ILC design by mu-synthesis", tuple(blocks), key="design")]


def _link_design(case: Case, name: str, reference) -> list:
    artifact = case.artifact(name, "controller")
    p, arrays = artifact.payload, artifact.arrays
    design = case.link(name)["design"]
    verdict = "achieved" if p["rp_achieved"] else "NOT achieved"
    gain = np.abs(arrays["controller"])
    blocks = [Paragraph(
        f"{name}: weights W1 = {design['w1']}, W2 = {design['w2']}. Robust performance {verdict}: full controller "
        f"of order {p['full_order']}, peak {p['mu_peak_full']:.5f}; reduced to order {p['order']}, peak "
        f"{p['mu_peak']:.5f} at {p['mu_peak_frequency']:.4g} rad/s. D-K stopped: {p['stop_reason']} (best iteration "
        f"{p['best_iteration']}). The controller's gain peaks at {gain.max():.4g} V/deg at "
        f"{arrays['omega'][gain.argmax()]:.4g} rad/s and is {gain[-1]:.4g} V/deg at {arrays['omega'][-1]:.3g} rad/s: "
        "without a control-effort weight nothing limits the gain where Gn is small; a rig with noisy sensors may "
        "want one (it raises the peak mu).")]
    if p.get("cover"):
        blocks += _cover_blocks(name, p["cover"], arrays)
    rows = tuple((str(h["index"]), f"{h['gamma']:.5f}", f"{h['mu_peak']:.5f}", ", ".join(map(str, h["d_orders"])),
                  str(h["controller_order"]), f"{h['seconds']:.2f}") for h in p["history"])
    blocks.append(Table(f"{name}: D-K iterations", ("iteration", "gamma", "mu peak", "D orders", "Q order", "seconds"),
                        rows, key=f"dk-{name}"))
    rows = tuple((str(r["order"]), "yes" if r["stabilizing"] else "no",
                  "-" if r.get("peak") is None else f"{r['peak']:.5f}") for r in p["reductions"])
    blocks.append(Table(f"{name}: BSPA reductions of the controller tried", ("order", "stabilizing", "mu peak"), rows,
                        key=f"reductions-{name}"))
    blocks.append(Figure(f"{name}: peak mu of the scaled problem and gamma per D-K iteration",
                         Plot(iteration_figure, ({"mu peak": [h["mu_peak"] for h in p["history"]],
                                                  "gamma": [h["gamma"] for h in p["history"]]},),
                              {"ylabel": "peak", "log": False}), key=f"fig-dk-{name}"))
    curves = {f"full, order {p['full_order']}": arrays["controller_full"], f"used, order {p['order']}": arrays["controller"]}
    cf = ""
    if case.thesis and case.link(name).get("thesis_link") == 2 and reference is not None:
        curves["thesis controller (sec. 5.5)"] = thesis_response(reference, "thesis-controller")
        cf = " (cf. thesis figs. 5.3, 5.4)"
    blocks.append(Figure(f"{name}: designed and BSPA-reduced controller{cf}", Plot(bode_figure, (arrays["omega"], curves)),
                         key=f"fig-controller-{name}"))
    blocks.append(Figure(f"{name}: |W1 S| + |W2 T| of the full and the reduced controller",
                         Plot(magnitude_figure, (arrays["omega"], {"full": arrays["rp_full"], "reduced": arrays["rp"]}),
                              {"ylabel": "|W1 S| + |W2 T|", "bound": 1.0}), key=f"fig-design-rp-{name}"))
    return blocks


def _cover_blocks(name: str, cover: dict, arrays) -> list:
    """W2 from the data: the cover, the uncertainty set's relative errors, the thesis's W2 and where it falls short."""
    kinds = [p["kind"] for p in cover["plants"]]
    counts = ", ".join(f"{kinds.count(k)} {k}" for k in dict.fromkeys(kinds))
    digital = cover["dt"] is not None
    where = (f"as ZOH models at {1000 * cover['dt']:g} ms on the unit circle (W2 compared through its Tustin image, as "
             "the digital design uses it)") if digital else "in continuous time"
    floor = f", kept at least {cover['minimum']}" if cover.get("minimum") else ""
    thesis = cover["thesis_w2"]
    short = ("covers the same data" if thesis["covers"] else
             f"does not cover them: |G_i/Gn - 1| / |W2| reaches {thesis['peak']:.3g} at {thesis['frequency']:.4g} "
             f"rad/s and exceeds 1 in " + ", ".join(f"{a:.4g}-{b:.4g}" for a, b in thesis["bands"]) + " rad/s")
    text = (f"{name}: W2 is the order-{cover['order']} cover (robust.ucover) of the identification's uncertainty set, "
            f"{len(kinds)} plants ({counts}) {where}{floor}; it lies on average {cover['overbound']:.3g} dB above their "
            f"envelope (orders tried: " + ", ".join(f"{o} ({db:.3g} dB)" for o, db in cover["tried"]) + "). "
            f"The thesis's W2 (5.10) {short}.")
    curves = {f"W2, the order-{cover['order']} cover": arrays["cover_weight"],
              "thesis's W2 (5.10)": arrays["cover_thesis_w2"]}
    if "cover_minimum" in arrays:
        curves["minimum kept"] = arrays["cover_minimum"]
    axis = "unit-circle frequency" if digital else "frequency"
    return [Paragraph(text),
            Figure(f"{name}: relative errors |G_i/Gn - 1| of the uncertainty set, the cover W2 and the thesis's W2 (5.10) "
                   f"against {axis} (the thesis's W2 fails to cover where the grey curves rise above it)",
                   Plot(cover_figure, (arrays["cover_omega"], arrays["cover_relative"], curves),
                        {"label": f"|G_i/Gn - 1|, {len(kinds)} plants", "ylabel": "relative error, |W2|"}),
                   key=f"fig-cover-{name}")]
