"""MIMO export (robust.export, robust.ccode): the state space in JSON and .mat, the C step function
with m inputs and p outputs against python-control's step response, the learning law beside
it, and the errors. The SISO export's tests (test_export.py) are unchanged."""

import shutil
import subprocess

import control
import numpy as np
import pytest
import scipy.io

from ilcbase.errors import ConfigError, ModelError
from ilcbase.lti import freqresp
from robust import MimoController, export_controller, learning_law, mimo_controller, read_export, read_mat
from robust.export import discretize

DT = 0.004
W1 = control.tf([1.0], [0.09, 1.0])


@pytest.fixture
def controller(random_stable):
    return random_stable(np.random.default_rng(19), 5, 2, 2, dt=DT)


def _static():
    return control.ss([], [], [], np.array([[1.5, -0.25], [0.5, 2.0], [0.0, 1.0]]), DT)


def test_json_and_mat_hold_the_state_space(tmp_path, controller):
    K = mimo_controller(controller, DT)
    paths = export_controller(K, tmp_path / "arm", ("json", "mat"), learning=learning_law(W1, DT),
                              record={"mu_peak": 0.64})
    back = read_export(paths["json"])
    assert isinstance(back, MimoController) and back.dt == DT and back.source == "discrete design"
    for name in ("A", "B", "C", "D"):
        np.testing.assert_array_equal(getattr(back.system, name), getattr(K.system, name))
    _, Kd, sos = read_mat(paths["mat"])
    np.testing.assert_array_equal(Kd.A, K.system.A)
    np.testing.assert_array_equal(Kd.D, K.system.D)
    assert Kd.dt == DT and sos.shape == (0, 6)
    assert scipy.io.loadmat(paths["mat"])["sos_w1"].shape == learning_law(W1, DT).sos.shape
    assert MimoController.from_dict(K.to_dict()).to_dict() == K.to_dict()


def test_simulate_is_the_state_space_recursion(controller):
    K = mimo_controller(controller, DT)
    e = np.random.default_rng(3).standard_normal((300, 2))
    y = control.forced_response(controller, U=e.T).outputs.T
    # two summation orders of the same products: agreement to rounding, relative to the peak
    np.testing.assert_allclose(K.simulate(e), y, rtol=0, atol=1e-12 * np.abs(y).max())


@pytest.mark.skipif(shutil.which("cc") is None, reason="no C compiler on this machine")
@pytest.mark.parametrize("case", ["dynamic", "static"])
def test_c_step_function_has_python_controls_step_response(tmp_path, controller, case):
    system = controller if case == "dynamic" else _static()
    K = mimo_controller(system, DT)
    p, m = system.noutputs, system.ninputs
    paths = export_controller(K, tmp_path / "ctrl", ("c",), c_name="arm_ctrl", learning=learning_law(W1, DT))
    (tmp_path / "main.c").write_text(
        '#include <stdio.h>\n#include "ctrl.h"\n'
        "int main(void) {\n  arm_ctrl_state s; double e[ARM_CTRL_NINPUTS], u[ARM_CTRL_NOUTPUTS]; int i, j, k;\n"
        "  for (j = 0; j < ARM_CTRL_NINPUTS; ++j) {\n    arm_ctrl_reset(&s);\n"
        "    for (k = 0; k < 400; ++k) {\n      for (i = 0; i < ARM_CTRL_NINPUTS; ++i) e[i] = i == j ? 1.0 : 0.0;\n"
        "      arm_ctrl_step(&s, e, u);\n"
        '      for (i = 0; i < ARM_CTRL_NOUTPUTS; ++i) printf("%.17g\\n", u[i]);\n    }\n  }\n  return 0;\n}\n'
    )
    exe = tmp_path / "ctrl_test"
    subprocess.run(["cc", "-std=c99", "-O2", "-Wall", "-Wextra", "-pedantic", "-Werror",
                    str(tmp_path / "main.c"), str(paths["c"]), "-o", str(exe)], check=True, capture_output=True)
    out = np.array(subprocess.run([str(exe)], capture_output=True, text=True, check=True).stdout.split(), float)
    y_c = out.reshape(m, 400, p).transpose(2, 0, 1)          # (output, input, time)
    y_py = control.step_response(system, T=np.arange(400) * DT).outputs.reshape(p, m, 400)
    # the C recursion and python-control's forced response are the same products summed in
    # other orders: equal to rounding relative to each response's peak
    for i in range(p):
        for j in range(m):
            scale = max(np.abs(y_py[i, j]).max(), 1e-300)
            np.testing.assert_allclose(y_c[i, j], y_py[i, j], rtol=0, atol=1e-12 * scale)
    assert "arm_ctrl_learn" in paths["h"].read_text()


def test_bad_controllers_are_named(controller):
    with pytest.raises(ModelError, match="is SISO; export it with robust.discretize"):
        mimo_controller(control.ss(control.tf([1.0], [1.0, -0.5], DT)), DT)
    with pytest.raises(ModelError, match="exported as designed, discrete"):
        mimo_controller(control.ss(-np.eye(2), np.eye(2), np.eye(2), np.zeros((2, 2))), DT)
    with pytest.raises(ModelError, match="designed discrete for dt=0.004 s and is refused at dt=0.01 s"):
        mimo_controller(controller, 0.01)
    with pytest.raises(ModelError, match="A has non-finite value nan"):
        mimo_controller(control.ss(np.array([[np.nan]]), [[1.0, 0.0]], [[1.0], [0.0]], np.zeros((2, 2)), DT), DT)
    with pytest.raises(ConfigError, match="'dt'"):
        mimo_controller(controller, 0.0)
    with pytest.raises(ModelError, match="expected a SISO"):
        discretize(controller, DT)


def test_checks_are_refused_for_a_mimo_loop_and_nothing_is_written(tmp_path, controller):
    with pytest.raises(ConfigError, match="'checks': sampled-data checks"):
        export_controller(mimo_controller(controller, DT), tmp_path / "p", checks={"truth": object()})
    with pytest.raises(ConfigError, match="'c_name'"):
        export_controller(mimo_controller(controller, DT), tmp_path / "p", c_name="1bad")
    assert not list(tmp_path.iterdir())


def test_frequency_response_survives_the_json(tmp_path, controller):
    paths = export_controller(mimo_controller(controller, DT), tmp_path / "k", ("json",))
    w = np.logspace(-1, np.log10(np.pi / DT), 50)
    np.testing.assert_array_equal(freqresp(read_export(paths["json"]).system, w), freqresp(controller, w))
