import numpy as np
import pytest

from ilc.norms import rms, sup


def test_norms_of_sec_5_5_skip_the_sample_at_t0():
    e = np.array([[100.0, 3.0, -4.0], [0.0, 1.0, 1.0]])
    np.testing.assert_allclose(rms(e), [np.sqrt(12.5), 1.0])
    np.testing.assert_allclose(sup(e), [4.0, 1.0])
    assert rms(np.array([0.0, 2.0])) == pytest.approx(2.0)
