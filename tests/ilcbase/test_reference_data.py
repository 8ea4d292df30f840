"""The bundled thesis models are the numbers printed in the thesis."""

import numpy as np
import pytest

import ilcdata
from ilcdata.reference import write_all


def test_reference_models_regenerate_byte_for_byte(tmp_path):
    for written in write_all(tmp_path):
        assert written.read_bytes() == ilcdata.path(written.name).read_bytes()


@pytest.mark.parametrize(
    "name, dc",
    # thesis-numbers.md: DC gains G1: 100.6, G2: 5.4735, preserved by the BSPA models
    [("thesis-g1", 100.6), ("thesis-g1r", 100.6), ("thesis-g2", 5.4735), ("thesis-g2r", 5.4735)],
)
def test_reference_plants_dc_gain(name, dc):
    # coefficients printed to 4 digits -> rtol 1e-3
    assert ilcdata.load_model(name).dcgain() == pytest.approx(dc, rel=1e-3)


def test_reduced_link2_model_has_the_thesis_nonminimum_phase_zeros():
    zeros = ilcdata.load_model("thesis-g2r").zeros()
    rhp = zeros[zeros.real > 0]
    # thesis-numbers.md: zeros at 18.36 +/- 293.0j
    np.testing.assert_allclose(np.sort_complex(rhp), [18.36 - 293.0j, 18.36 + 293.0j], rtol=1e-3)


def test_pd_controller_expands_equation_4_2():
    c = ilcdata.load_model("thesis-pd-link2")  # Kp = 1.5, Kd = 0.1, fc = 30
    s = 2.0j
    assert c(s) == pytest.approx(1.5 + 0.1 * s / (s / 30 + 1), rel=1e-14)
