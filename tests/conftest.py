"""Suite-wide test setup.

BLAS runs one thread in the tests. The toolkit's linear algebra is on small matrices (tens of
states, thousands of frequencies batched), where OpenBLAS threads only contend: on the
project's shared 2-core machine the D-K iteration tests ran 3-5x slower with them. This file
is loaded before numpy is imported, so the limit takes effect; an explicit setting wins.
"""

import os

for _variable in ("OPENBLAS_NUM_THREADS", "OMP_NUM_THREADS", "MKL_NUM_THREADS"):
    os.environ.setdefault(_variable, "1")

import pytest  # noqa: E402  (after the thread limits, before anything imports numpy)


@pytest.fixture(scope="session")
def thesis_design():
    """The thesis design of sec. 5.5 (link 2, Gn = (4.11), W1 = 1/(0.09 s + 1), W2 (5.10)), computed
    once per session for every package that needs it; returns (design, per-iteration history).
    Judged on >= 2,000 points from 1e-3 to 1e5 rad/s (issue 4)."""
    import numpy as np

    import ilcdata
    from robust.rilc import design_rilc

    history = []
    design = design_rilc(ilcdata.load_model("thesis-g2r"), ilcdata.load_model("thesis-w1"),
                         ilcdata.load_model("thesis-w2"), omega_check=np.logspace(-3, 5, 3000),
                         callback=history.append)
    return design, history


@pytest.fixture(scope="session")
def thesis_digital_design():
    """The thesis link-2 problem designed for the digital loop at 4 ms (issue 9): Gn = (4.11), W1, W2
    as in sec. 5.5, ``design_rilc(..., dt=0.004)`` with its default grids; computed once per session
    (about half a minute on the project's machine)."""
    import ilcdata
    from robust.rilc import design_rilc

    return design_rilc(ilcdata.load_model("thesis-g2r"), ilcdata.load_model("thesis-w1"),
                       ilcdata.load_model("thesis-w2"), dt=0.004)
