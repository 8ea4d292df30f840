import shutil
import subprocess

import control
import numpy as np
import pytest
import scipy.io
import scipy.signal

import ilcdata
from ilcbase.errors import ArtifactError, ConfigError, ModelError
from ilcbase.lti import freqresp
from robust.ccode import c_sources
from robust.export import DiscreteController, c2d, discretize, export_controller, read_export, read_mat

DT = 0.004  # thesis sec. 5.6: the rig samples at 4 ms


@pytest.fixture(scope="module")
def thesis_controller():
    return ilcdata.load_model("thesis-controller")


def test_tustin_of_a_first_order_lag_has_the_textbook_coefficients():
    # a/(s + a) with s = (2/T)(z - 1)/(z + 1): aT (z + 1) / ((2 + aT) z - (2 - aT))
    a = 30.0
    d = discretize(control.tf([a], [1, a]), DT)
    k = a * DT / (2 + a * DT)
    np.testing.assert_allclose(d.numerator, [k, k], rtol=1e-13)
    np.testing.assert_allclose(d.denominator, [1, -(2 - a * DT) / (2 + a * DT)], rtol=1e-13)


def test_prewarp_makes_the_response_exact_at_that_frequency(thesis_controller):
    w0 = 8.1  # the thesis controller's robust-performance peak frequency
    d = c2d(thesis_controller, DT, prewarp=w0)
    exact = freqresp(thesis_controller, [w0])[0, 0, 0]
    assert abs(freqresp(d.system, [w0])[0, 0, 0] / exact - 1) < 1e-12
    plain = discretize(thesis_controller, DT)
    assert abs(freqresp(plain.system, [w0])[0, 0, 0] / exact - 1) > 1e-6


def test_discrete_response_within_1_db_below_a_tenth_of_nyquist(thesis_controller):
    d = discretize(thesis_controller, DT)
    w = np.logspace(-3, np.log10(0.1 * np.pi / DT), 500)
    db = 20 * np.log10(np.abs(freqresp(d.system, w)[:, 0, 0]) / np.abs(freqresp(thesis_controller, w)[:, 0, 0]))
    assert np.max(np.abs(db)) < 1.0
    assert d.max_deviation_db == pytest.approx(np.max(np.abs(db)), rel=0.05)
    assert d.band == pytest.approx(0.1 * np.pi / DT)


def test_sections_and_difference_equation_are_the_state_space_controller(thesis_controller):
    d = discretize(thesis_controller, DT)
    assert d.sos.shape == (2, 6) and d.sos_mismatch < 1e-12
    w = np.linspace(0.01, 0.999, 400) * np.pi / DT
    ref = freqresp(d.system, w)[:, 0, 0]
    _, h = scipy.signal.freqz(d.numerator, d.denominator, worN=w * DT)
    np.testing.assert_allclose(h, ref, rtol=1e-9)
    u = np.random.default_rng(0).standard_normal(800)
    y_ss = control.forced_response(d.system, U=u).outputs
    np.testing.assert_allclose(d.simulate(u), y_ss, rtol=0, atol=1e-9 * np.max(np.abs(y_ss)))


def test_export_then_import_reproduces_the_frequency_response(tmp_path, thesis_controller):
    d = discretize(thesis_controller, DT, prewarp=8.1)
    paths = export_controller(d, tmp_path / "link2", ("json", "mat"))
    w = np.logspace(-2, np.log10(np.pi / DT), 200)
    back = read_export(paths["json"])
    Cc, Cd, sos = read_mat(paths["mat"])
    for cont, disc in ((back.continuous, back.system), (Cc, Cd)):
        np.testing.assert_allclose(freqresp(cont, w), freqresp(d.continuous, w), rtol=1e-10)
        np.testing.assert_allclose(freqresp(disc, w), freqresp(d.system, w), rtol=1e-10)
    np.testing.assert_array_equal(sos, d.sos)
    assert back.prewarp == 8.1 and back.max_deviation_db == d.max_deviation_db
    np.testing.assert_array_equal(back.numerator, d.numerator)


@pytest.mark.skipif(shutil.which("cc") is None, reason="no C compiler on this machine")
def test_c_code_compiles_and_matches_the_python_simulation(tmp_path, thesis_controller):
    d = discretize(thesis_controller, DT)
    paths = export_controller(d, tmp_path / "ctrl", ("c",), c_name="link2_ctrl")
    (tmp_path / "main.c").write_text(
        '#include <stdio.h>\n#include "ctrl.h"\n'
        "int main(void) {\n  link2_ctrl_state s; double e;\n  link2_ctrl_reset(&s);\n"
        '  while (scanf("%lf", &e) == 1) printf("%.17g\\n", link2_ctrl_step(&s, e));\n  return 0;\n}\n'
    )
    exe = tmp_path / "ctrl_test"
    subprocess.run(["cc", "-std=c99", "-O2", "-Wall", "-Wextra", "-pedantic", "-Werror",
                    str(tmp_path / "main.c"), str(paths["c"]), "-o", str(exe)], check=True, capture_output=True)
    rng = np.random.default_rng(42)
    u = np.concatenate([np.ones(50), rng.standard_normal(950)])
    run = subprocess.run([str(exe)], input="\n".join(f"{x:.17g}" for x in u), capture_output=True, text=True, check=True)
    y_c = np.array(run.stdout.split(), dtype=float)
    y_py = d.simulate(u)
    assert y_c.shape == y_py.shape
    np.testing.assert_allclose(y_c, y_py, rtol=0, atol=1e-9 * np.max(np.abs(y_py)))


def test_round_trip_of_the_result(thesis_controller):
    d = discretize(thesis_controller, DT)
    back = DiscreteController.from_dict(d.to_dict())
    np.testing.assert_array_equal(back.sos, d.sos)
    np.testing.assert_array_equal(back.system.A, d.system.A)
    assert back.dt == d.dt and back.prewarp is None


def test_bad_arguments(tmp_path, thesis_controller):
    with pytest.raises(ConfigError, match="'dt': expected a positive sample time in seconds, got 0"):
        discretize(thesis_controller, 0)
    with pytest.raises(ConfigError, match=r"'prewarp': expected a frequency in \(0, 785.398\) rad/s"):
        discretize(thesis_controller, DT, prewarp=900.0)
    with pytest.raises(ModelError, match="'controller': expected a SISO system, got 1 outputs x 2 inputs"):
        discretize(control.tf([[[1], [1]]], [[[1, 1], [1, 2]]]), DT)
    with pytest.raises(ModelError, match="'controller' was designed discrete for dt=0.01 s and is refused at "
                                         r"dt=0.004 s: .* \(ilc design --dt 0.004\)"):
        discretize(control.tf([1], [1, 0.5], 0.01), DT)
    with pytest.raises(ConfigError, match="'prewarp': the controller is already discrete"):
        discretize(control.tf([1], [1, 0.5], DT), DT, prewarp=10.0)
    d = discretize(thesis_controller, DT)
    with pytest.raises(ConfigError, match="'format': unknown \\['pdf'\\]; expected a comma list of json, mat, c"):
        export_controller(d, tmp_path / "x", "json,pdf")
    with pytest.raises(ConfigError, match="'c_name': expected a C identifier"):
        c_sources(d.sos, DT, name="2fast")
    with pytest.raises(ArtifactError, match="no variable 'Ad' in the .mat file"):
        import scipy.io
        scipy.io.savemat(tmp_path / "other.mat", {"x": 1.0, "dt": 1.0, "Ac": 1.0, "Bc": 1.0, "Cc": 1.0, "Dc": 1.0})
        read_mat(tmp_path / "other.mat")
    assert not list(tmp_path.glob("x.*"))


def test_the_sections_state_space_is_the_c_recursion(thesis_controller):
    # sos_statespace realizes the DF2T cascade; its recursion equals scipy's sosfilt (the C code's)
    from robust.export import sos_statespace

    d = discretize(thesis_controller, DT)
    u = np.random.default_rng(7).standard_normal(600)
    y_ss = control.forced_response(sos_statespace(d.sos, DT), U=u).outputs
    np.testing.assert_allclose(y_ss, d.simulate(u), rtol=0, atol=1e-10 * np.abs(y_ss).max())
    assert d.implementation.nstates == 2 * d.sos.shape[0]


def test_a_discrete_design_is_exported_as_designed(tmp_path, thesis_controller):
    designed = control.ss(control.c2d(thesis_controller, DT, "zoh"))   # any discrete controller at 4 ms
    d = discretize(designed, DT)
    assert d.source == "discrete design" and d.continuous is None and d.max_deviation_db is None
    w = np.linspace(0.01, 1.0, 300) * np.pi / DT
    np.testing.assert_allclose(freqresp(d.system, w), freqresp(designed, w), rtol=1e-12)
    paths = export_controller(d, tmp_path / "digital", ("json", "mat", "c"))
    back = read_export(paths["json"])
    assert back.source == "discrete design" and back.continuous is None
    Cc, Cd, _ = read_mat(paths["mat"])
    assert Cc is None and Cd.dt == DT
    assert "exported as designed" in paths["h"].read_text()


def test_learning_law_is_tustin_w1_and_round_trips(tmp_path, thesis_controller):
    from robust import learning_law, read_learning

    W1 = ilcdata.load_model("thesis-w1")
    law = learning_law(W1, DT)
    w = np.linspace(0.01, 0.999, 200) * np.pi / DT
    np.testing.assert_allclose(freqresp(law.system, w), freqresp(control.c2d(W1, DT, "tustin"), w), rtol=1e-10)
    v, u = np.random.default_rng(1).standard_normal((2, 400))
    expected = control.forced_response(control.c2d(W1, DT, "tustin"), U=v + u).outputs
    np.testing.assert_allclose(law.update(v, u), expected, rtol=0, atol=1e-12 * np.abs(expected).max())
    paths = export_controller(discretize(thesis_controller, DT), tmp_path / "p", ("json", "mat", "c"), learning=law)
    back = read_learning(paths["json"])
    np.testing.assert_array_equal(back.sos, law.sos)
    assert scipy.io.loadmat(paths["mat"])["sos_w1"].shape == law.sos.shape
    assert "ilc_controller_learn(const double *v, const double *u, double *v_next, long n)" in \
        paths["h"].read_text()


def test_checks_are_recorded_and_read_back(tmp_path, thesis_controller):
    from robust import read_checks, sampled_loop

    G, W1, W2 = (ilcdata.load_model(n) for n in ("thesis-g2", "thesis-w1", "thesis-w2"))
    check = sampled_loop(thesis_controller, G, DT, W1, W2)
    paths = export_controller(discretize(thesis_controller, DT), tmp_path / "p", ("json",), checks={"truth": check},
                              record={"note": "x"})
    back = read_checks(paths["json"])["truth"]
    assert back.summary() == check.summary()
    np.testing.assert_array_equal(back.rp, check.rp)
    from ilcbase.artifacts import read_artifact
    payload = read_artifact(paths["json"]).payload
    assert payload["sampled"]["truth"]["stable"] is True and payload["forced"] is False and payload["note"] == "x"


def test_an_invalid_c_name_writes_nothing(tmp_path, thesis_controller):
    # issue 12: the name used to be checked after the JSON and .mat files were replaced
    d = discretize(thesis_controller, DT)
    with pytest.raises(ConfigError, match="'c_name': expected a C identifier"):
        export_controller(d, tmp_path / "p", ("json", "mat", "c"), c_name="bad-name")
    assert not list(tmp_path.iterdir())
