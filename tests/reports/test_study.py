"""The study's report section from a study artifact's payload: the maps of a 2 x 2 grid, the
table, and no map where a map would have to invent values."""

import numpy as np
import pytest

from reports.document import Figure, Paragraph, Table
from reports.study import grid_figure, study_section


def _grid_payload():
    xs, ys = [0.05, 0.09], [1.5, 2.5]
    table = []
    for x in xs:
        for y in ys:
            table.append({"w1_tau": x, "w2_rinf": y, "mu": x * 10 + y / 10, "order": 3, "rp": True,
                          "rms": 0.1 * y, "converged": y < 2.0, "monotone": True})
    return {"name": "small", "kind": "grid", "parameters": {"w1_tau": xs, "w2_rinf": ys}, "seed": 0,
            "settings": {"nominal": "ilcdata:thesis-g2r.json", "iterations": 2, "rtol": 1e-3},
            "columns": list(table[0]), "table": table,
            "summary": {"points": 4, "converged": 2, "rp_achieved": 4, "mu_min": 0.65, "mu_max": 1.15}}


def test_a_2x2_grid_gets_the_mu_map_the_convergence_map_and_the_table():
    payload = _grid_payload()
    section = study_section(payload)
    mu, converged = section.figures
    assert [f.key for f in section.figures] == ["study-mu", "study-converged"]
    xs, ys, values = mu.plot.args
    # cell (i, j) is the point with w2_rinf = ys[i], w1_tau = xs[j]
    for row in payload["table"]:
        assert values[ys.index(row["w2_rinf"])][xs.index(row["w1_tau"])] == row["mu"]
    flags = np.array(converged.plot.args[2])
    np.testing.assert_array_equal(flags, [[1.0, 1.0], [0.0, 0.0]])   # converged where w2_rinf = 1.5
    (table,) = section.tables
    assert len(table.rows) == 4 and table.header[:3] == ("W1 time constant (s)", "W2 high-frequency gain", "mu")
    assert table.rows[0][2] == f"{payload['table'][0]['mu']:.4g}" and table.rows[1][6] == "no"


def test_the_maps_draw_every_cell_and_the_mu_1_boundary():
    payload = _grid_payload()
    figure = study_section(payload).figures[0].plot.draw()
    ax = figure.axes[0]
    labels = sorted(t.get_text() for t in ax.texts)
    assert labels == sorted(f"{row['mu']:.3g}" for row in payload["table"])
    assert any(type(c).__name__ == "QuadContourSet" for c in ax.collections)   # mu = 1 lies inside 0.65..1.15
    flags = grid_figure([1, 2], [3], [[0.0, 1.0]], xlabel="a", ylabel="b", label="c", categories=("no", "yes"))
    assert [t.get_text() for t in flags.axes[0].texts] == ["no", "yes"] and len(flags.axes) == 1   # no colour bar


@pytest.mark.parametrize("kind, parameters", [("random", {"w1_tau": [0.05, 0.2]}),
                                              ("grid", {"w1_tau": [0.05, 0.09], "w2_rinf": [1.5, 2.5],
                                                        "delta": [0.1, 0.5]})])
def test_no_map_without_a_two_parameter_grid(kind, parameters):
    payload = {**_grid_payload(), "kind": kind, "parameters": parameters}
    section = study_section(payload)
    assert not section.figures and len(section.tables) == 1
    assert any(isinstance(b, Paragraph) and b.text.startswith("No map") for b in section.blocks)


def test_a_monte_carlo_study_section_states_the_converged_fraction():
    table = [{"chunk": 0, "samples": 3, "seed": 7, "converged": 3, "stable": 3, "monotone": 2, "worst_rms": 0.5},
             {"chunk": 1, "samples": 2, "seed": 8, "converged": 1, "stable": 2, "monotone": 1, "worst_rms": 0.7}]
    payload = {"name": "mc", "kind": "monte_carlo", "parameters": {}, "seed": 7,
               "settings": {"controller": "export.json"}, "columns": list(table[0]), "table": table,
               "summary": {"samples": 5, "converged": 4, "fraction_converged": 0.8}}
    section = study_section(payload)
    assert "4 of 5 perturbations converged (80.00 %)" in section.blocks[0].text
    assert isinstance(section.blocks[-1], Table) and len(section.blocks[-1].rows) == 2
    assert not any(isinstance(b, Figure) for b in section.blocks)
