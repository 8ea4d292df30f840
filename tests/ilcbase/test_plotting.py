"""The frame of the results' plot() methods (ilcbase._plotting) and the lazy matplotlib import."""

import ast
from pathlib import Path

import control
import numpy as np
import pytest

from ilcbase._plotting import Canvas, check_grid, check_trials, frd
from ilcbase.errors import ConfigError
from ilcbase.lti import freqresp

ROOT = Path(__file__).resolve().parents[2]
PACKAGES = ("ilcbase", "sysid", "robust", "ilc")


@pytest.fixture(autouse=True)
def _close_figures():
    yield
    import matplotlib.pyplot as plt

    plt.close("all")


def _module_level_imports(tree: ast.Module):
    """Import statements executed when the module is imported (not inside a def or class body's def)."""
    pending = list(tree.body)
    while pending:
        node = pending.pop()
        if isinstance(node, (ast.Import, ast.ImportFrom)):
            yield node
        elif not isinstance(node, (ast.FunctionDef, ast.AsyncFunctionDef, ast.Lambda)):
            pending.extend(ast.iter_child_nodes(node))


def _names(node) -> list[str]:
    return [node.module or ""] if isinstance(node, ast.ImportFrom) else [alias.name for alias in node.names]


def test_no_result_module_imports_matplotlib_when_it_is_imported():
    # python-control 0.10.2 imports matplotlib.pyplot itself on `import control`, so a process test
    # of sys.modules cannot tell; the toolkit's own modules are checked statement by statement
    at_import, inside = [], 0
    for package in PACKAGES:
        for path in sorted((ROOT / package).rglob("*.py")):
            tree = ast.parse(path.read_text(encoding="utf-8"))
            top = {id(n) for n in _module_level_imports(tree)}
            for node in ast.walk(tree):
                if isinstance(node, (ast.Import, ast.ImportFrom)) and any(
                        n.split(".")[0] == "matplotlib" for n in _names(node)):
                    if id(node) in top:
                        at_import.append(f"{path.relative_to(ROOT)}:{node.lineno}")
                    else:
                        inside += 1
    assert at_import == []
    assert inside >= 3   # the scan sees the imports the plot functions make


def test_a_canvas_returns_python_controls_plot_object_with_only_the_lines_it_drew():
    import matplotlib.pyplot as plt

    _, ax = plt.subplots()
    ax.plot([0, 1], [0, 1], label="before")
    canvas = Canvas(ax)
    canvas[0, 0].plot([0, 1], [2, 3], label="drawn")
    out = canvas.finish(title="t")
    assert isinstance(out, control.ControlPlot)
    assert out.axes.shape == (1, 1) and out.axes[0, 0] is ax and out.figure is ax.figure
    assert [line.get_label() for line in out.lines[0, 0]] == ["drawn"]
    assert ax.get_title() == "t" and out.legend[0, 0] is not None


def test_a_canvas_takes_an_array_of_axes_of_its_shape_and_refuses_others():
    import matplotlib.pyplot as plt

    _, axes = plt.subplots(2, 1)
    assert Canvas(axes, (2, 1)).axes[1, 0] is axes[1]
    with pytest.raises(ConfigError, match=r"'ax': 2 object\(s\) of type Axes; expected one matplotlib Axes"):
        Canvas(axes, (1, 1))
    with pytest.raises(ConfigError, match="'ax': 1 object.*of type str; expected an array of 2 x 1 matplotlib Axes"):
        Canvas("axes", (2, 1))


def test_a_new_figure_is_made_without_ax():
    out = Canvas(None, (3, 1)).finish()
    assert out.axes.shape == (3, 1) and len(out.figure.axes) == 3


def test_frd_orders_outputs_inputs_frequencies_as_python_control():
    rng = np.random.default_rng(3)
    G = control.ss(-np.diag([1.0, 2.0, 5.0]), rng.standard_normal((3, 2)), rng.standard_normal((2, 3)),
                   np.zeros((2, 2)))
    omega = np.logspace(-1, 2, 30)
    data = frd(freqresp(G, omega), omega, name="G")
    expected = control.frequency_response(G, omega)
    assert isinstance(data, control.FrequencyResponseData)
    assert data.frdata.shape == (2, 2, 30) and data.dt == 0 and data.name == "G"
    # two evaluations of the same rational function: agreement to rounding of its scale
    assert np.max(np.abs(data.frdata - expected.frdata)) <= 1e-12 * np.max(np.abs(expected.frdata))


def test_trials_and_grids_are_checked():
    assert check_trials(None, 30, (1, 30)) == [1, 30]
    assert check_trials([3, 3, 5], 30, (1, 30)) == [3, 5]
    for bad in (0, 31, [1.5], [], True):
        with pytest.raises(ConfigError, match="'trials'.*expected trial numbers from 1 to 30"):
            check_trials(bad, 30, (1, 30))
    with pytest.raises(ConfigError, match="'omega': expected a non-empty 1-D array of finite, increasing"):
        check_grid([1.0, 0.5])
    assert check_grid([0.0, 1.0]).tolist() == [0.0, 1.0]
