"""Shared thesis systems and the expensive references, computed once per session."""

import control
import numpy as np
import pytest
import scipy.linalg

import ilcdata

DT = 0.004
DURATION = 20.0  # thesis sec. 5.5: t in [0, 20 s]


def _thesis_reference(dt):
    """y_d = 100 sin(0.1571 t), thesis sec. 5.5."""
    t = np.arange(int(round(DURATION / dt)) + 1) * dt
    return 100.0 * np.sin(0.1571 * t)


@pytest.fixture(scope="session")
def thesis_reference():
    """The reference of sec. 5.5 sampled at a given dt: ``thesis_reference(0.004)``."""
    return _thesis_reference


@pytest.fixture(scope="session")
def thesis():
    """Gn (4.11), the ch. 5 controller, W2 (5.10), the three W1 of sec. 5.5 and the filter of 5.6."""
    names = {"Gn": "thesis-g2r", "G": "thesis-g2", "C": "thesis-controller", "W2": "thesis-w2",
             "W1": "thesis-w1", "W1_unity": "thesis-w1-unity", "W1_high": "thesis-w1-high",
             "F": "thesis-filter"}
    systems = {key: ilcdata.load_model(name) for key, name in names.items()}
    # (1 + Delta W2) Gn with the thesis's Delta = 0.5, by python-control arithmetic so that
    # the simulator tests do not depend on the analysis stage.
    systems["G_half"] = (1 + 0.5 * systems["W2"]) * systems["Gn"]
    return systems


@pytest.fixture(scope="session")
def exported(thesis):
    """The thesis controller exported at 4 ms, as the rig runs it (sections), and its learning law."""
    from robust import discretize, learning_law

    return discretize(thesis["C"], DT), learning_law(thesis["W1"], DT)


def _markov(sys, n):
    """Markov parameters by python-control's own discrete simulation of a unit pulse."""
    pulse = np.zeros(n)
    pulse[0] = 1.0
    return np.asarray(control.forced_response(sys, np.arange(n) * sys.dt, pulse).outputs).reshape(-1)


@pytest.fixture(scope="session")
def lifted_fixed_point(thesis):
    """Sampled-data fixed point of the thesis run (Delta = 0.5, W1 = 1/(0.09 s + 1), 4 ms),
    solved as the lifted N x N linear system V = T_w (T_uv V + T_ur y_d), N = 5001.

    Independent of ilc.sampled: python-control closed loops, c2d and discrete simulation
    build the lower-triangular Toeplitz matrices; numpy solves the system.
    """
    G, C, W1 = thesis["G_half"], thesis["C"], thesis["W1"]
    yd = _thesis_reference(DT)
    n = yd.size
    S = control.feedback(control.ss([], [], [], [[1.0]]), control.ss(C) * control.ss(G))
    e_from_r, u_from_r = control.c2d(S, DT, "foh"), control.c2d(control.ss(C) * S, DT, "foh")
    e_from_v, u_from_v = control.c2d(-control.ss(G) * S, DT, "zoh"), control.c2d(S, DT, "zoh")
    w = control.c2d(control.ss(W1), DT, "zoh")

    def toeplitz(sys):
        return scipy.linalg.toeplitz(_markov(sys, n), np.zeros(n))

    T_w = toeplitz(w)
    lhs = np.eye(n) - T_w @ toeplitz(u_from_v)
    rhs = T_w @ (toeplitz(u_from_r) @ yd)
    V = np.linalg.solve(lhs, rhs)
    del lhs, T_w
    return toeplitz(e_from_r) @ yd + toeplitz(e_from_v) @ V
