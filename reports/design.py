"""Report sections of thesis sec. 5.3-5.5: the D-K design and the exported controller."""

from __future__ import annotations

import numpy as np

from .document import Figure, Paragraph, Section, Table
from .figures import bode_figure, iteration_figure, magnitude_figure
from .layout import Case
from .thesis_numbers import CONTROLLER_ORDER, RP_LOWER_BOUND, RP_PEAK

__all__ = ["design_section", "export_section"]


def design_section(case: Case, links: list[int]) -> Section:
    """D-K history, controller full vs reduced (figs. 5.3, 5.4), robust performance of both."""
    blocks = [Paragraph(
        "Q is found by mu-synthesis on M_Q (5.8): D-K iteration with H-infinity K-steps through SLICOT SB10AD, "
        "the D-scalings of the mu upper bound, and stable minimum-phase fits of them. C follows from (5.3) and "
        "is reduced by BSPA to the lowest order whose peak stays within the tolerance of the full controller. "
        f"The thesis's controller has order {CONTROLLER_ORDER[0]} and peak {RP_PEAK[0]}; "
        f"{RP_LOWER_BOUND[1]}.")]
    for link in links:
        artifact = case.artifact(f"link{link}", "controller")
        if artifact is None:
            blocks.append(Paragraph(f"Link {link}: the design stage has not run."))
            continue
        p, arrays = artifact.payload, artifact.arrays
        verdict = ("achieved" if p["rp_achieved"] else "NOT achieved")
        gain = np.abs(arrays["controller"])
        blocks.append(Paragraph(
            f"Link {link}: robust performance {verdict}: full controller of order {p['full_order']}, peak "
            f"{p['mu_peak_full']:.5f}; reduced to order {p['order']}, peak {p['mu_peak']:.5f} at "
            f"{p['mu_peak_frequency']:.4g} rad/s. D-K stopped: {p['stop_reason']} (best iteration "
            f"{p['best_iteration']}). The controller's gain peaks at {gain.max():.4g} V/deg at "
            f"{arrays['omega'][gain.argmax()]:.4g} rad/s and is {gain[-1]:.4g} V/deg at {arrays['omega'][-1]:.3g} rad/s: "
            "the thesis problem has no control-effort weight, so nothing limits the gain where the plant's "
            "non-minimum-phase zeros sit; a rig with noisy sensors may want one (it raises the peak mu)."))
        rows = tuple((str(h["index"]), f"{h['gamma']:.5f}", f"{h['mu_peak']:.5f}",
                      ", ".join(map(str, h["d_orders"])), str(h["controller_order"]), f"{h['seconds']:.2f}")
                     for h in p["history"])
        blocks.append(Table(f"Link {link}: D-K iterations", ("iteration", "gamma", "mu peak", "D orders",
                                                              "Q order", "seconds"), rows, key=f"dk-link{link}"))
        rows = tuple((str(r["order"]), "yes" if r["stabilizing"] else "no",
                      "-" if r.get("peak") is None else f"{r['peak']:.5f}") for r in p["reductions"])
        blocks.append(Table(f"Link {link}: BSPA reductions of the controller tried",
                            ("order", "stabilizing", "mu peak"), rows, key=f"reductions-link{link}"))
        blocks.append(Figure(f"Link {link}: mu of the scaled problem per D-K iteration",
                             iteration_figure({"mu peak": [h["mu_peak"] for h in p["history"]],
                                               "gamma": [h["gamma"] for h in p["history"]]},
                                              ylabel="peak", log=False), key=f"fig-dk-link{link}"))
        blocks.append(Figure(
            f"Link {link}: designed and BSPA-reduced controller (cf. thesis figs. 5.3, 5.4)",
            bode_figure(arrays["omega"], {f"full, order {p['full_order']}": arrays["controller_full"],
                                          f"used, order {p['order']}": arrays["controller"]}),
            key=f"fig-controller-link{link}"))
        blocks.append(Figure(
            f"Link {link}: |W1 S| + |W2 T| of the full and the reduced controller",
            magnitude_figure(arrays["omega"], {"full": arrays["rp_full"], "reduced": arrays["rp"]},
                             ylabel="|W1 S| + |W2 T|", bound=1.0), key=f"fig-design-rp-link{link}"))
    return Section("Robust ILC design by mu-synthesis", tuple(blocks), key="design")


def export_section(case: Case, links: list[int]) -> Section:
    """The discrete controller for the real-time target."""
    blocks = [Paragraph("The reduced controller is discretized by Tustin at the rig's sample time and written as "
                        "JSON, a MATLAB .mat file and C99 code (fixed-size state, no allocation).")]
    rows = []
    for link in links:
        artifact = case.artifact(f"link{link}", "export")
        if artifact is None:
            continue
        p = artifact.payload
        sos = np.asarray(p["sos"]["data"]).reshape(p["sos"]["shape"])
        rows.append((f"link {link}", f"{1000 * p['dt']:g} ms", "none" if p["prewarp"] is None else f"{p['prewarp']:g}",
                     str(sos.shape[0]), f"{p['max_deviation_db']:.3f} dB up to {p['band']:.4g} rad/s",
                     f"{p['sos_mismatch']:.1e}"))
    if rows:
        blocks.append(Table("Exported controllers", ("link", "sample time", "prewarp (rad/s)", "sections",
                                                     "deviation from continuous", "sections vs ss"),
                            tuple(rows), key="export-table"))
    else:
        blocks.append(Paragraph("The export stage has not run."))
    return Section("Controller export", tuple(blocks), key="export")
