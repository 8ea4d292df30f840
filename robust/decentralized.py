"""Decentralized robust ILC design for a multi-joint machine, and its check on the coupled plant.

The thesis designs one SISO controller per link and assumes the links do not interact. Here
that design is made the way a rig runs it and then judged on the coupled plant:

1. Each joint keeps its inner digital position loop (the PD loop of the experiments), and the
   robust design of ch. 5 is made for the joint with that loop closed,
   T_i = G_ii C_pd,i / (1 + G_ii C_pd,i) at the loop's sample time: a plant with an integrator
   has no coprime factorization with a finite multiplicative uncertainty (5.10), the joint with
   its position loop closed has (:func:`robust.design_rilc` says so). One
   :func:`robust.design_rilc` per joint on the diagonal element, at ``dt``.
2. Sampled-data stability of the whole loop: the coupled continuous plant (e.g. the arm's
   linearization) by ZOH at ``dt``, the inner PD loops and the block-diagonal robust
   controller; the closed loop's poles and the largest |z|.
3. mu of the decentralized design for the coupled plant: with T the coupled plant with its
   inner loops closed, uncertainty T (I + W2 Delta), Delta = diag(Delta_1, Delta_2) (one
   multiplicative complex scalar per joint, thesis (5.10)) and a full 2x2 performance block on
   W1 S, the interconnection (Skogestad & Postlethwaite, *Multivariable Feedback Control*,
   sec. 8.10)::

       [z_Delta]   [-W2 (I + C T)^-1 C T    W2 (I + C T)^-1 C] [w_Delta]
       [z_perf ] = [-W1 (I + T C)^-1 T      W1 (I + T C)^-1  ] [  r    ]

   whose structured singular value for blocks [[1, 1], [1, 1], [2, 2]] is below 1 for robust
   performance; for one joint it is |W1 S| + |W2 T| of (5.1), the decoupled design's own
   figure, so the gap between the two is what the coupling costs.
"""

from __future__ import annotations

from dataclasses import dataclass

import control
import numpy as np

from ilcbase.artifacts import decode_system, encode_system
from ilcbase.errors import ModelError
from ilcbase.lti import as_statespace, freqresp, is_continuous, sample_time

from .bilinear import tustin
from .mussv import MussvResult, mussv
from .rilc import RilcDesign, design_rilc

__all__ = ["DecentralizedDesign", "decentralized_rilc", "inner_closed", "coupled_loop_poles", "coupled_mu"]


@dataclass(frozen=True, eq=False)
class DecentralizedDesign:
    """One :class:`RilcDesign` per joint (module notes, step 1).

    Attributes
    ----------
    designs : tuple of RilcDesign
    plants : tuple of StateSpace
        The plants designed for, T_i (inner loop closed, discrete).
    """

    designs: tuple
    plants: tuple

    @property
    def controller(self) -> control.StateSpace:
        """diag(C_1, C_2), discrete."""
        return control.append(*[as_statespace(d.controller, "controller") for d in self.designs])

    @property
    def peaks(self) -> list[float]:
        """Each joint's robust performance peak (5.1) as designed (decoupled)."""
        return [float(d.performance.peak) for d in self.designs]

    def to_dict(self) -> dict:
        return {"designs": [d.to_dict() for d in self.designs], "plants": [encode_system(p) for p in self.plants]}

    @classmethod
    def from_dict(cls, data) -> "DecentralizedDesign":
        return cls(tuple(RilcDesign.from_dict(d) for d in data["designs"]),
                   tuple(decode_system(p, "decentralized 'plants'") for p in data["plants"]))


def inner_closed(G, inner, dt: float) -> control.StateSpace:
    """The plant with its inner digital loops closed, T = G_d C_pd (I + G_d C_pd)^-1, discrete.

    Parameters
    ----------
    G : StateSpace or TransferFunction
        Square plant, continuous (sampled by ZOH at ``dt``) or discrete at ``dt``.
    inner : StateSpace or TransferFunction
        The inner controllers (discrete at ``dt``, square, e.g. block-diagonal PD loops).
    dt : float
    """
    Gd = as_statespace(G, "G")
    # robust.zoh is SISO; python-control's ZOH is the same matrix exponential for any size
    Gd = control.c2d(Gd, dt, "zoh") if is_continuous(Gd) else Gd
    P = as_statespace(inner, "inner")
    if Gd.ninputs != Gd.noutputs or P.ninputs != Gd.noutputs or P.noutputs != Gd.ninputs:
        raise ModelError(f"'G' {Gd.noutputs} x {Gd.ninputs} and 'inner' {P.noutputs} x {P.ninputs}; expected "
                         "square systems of one size")
    _check_dt(P, dt, "inner")
    return control.feedback(Gd * P, np.eye(Gd.noutputs))


def decentralized_rilc(plants, W1, W2, *, dt: float, **options) -> DecentralizedDesign:
    """One :func:`robust.design_rilc` per joint on the SISO plants ``plants`` (module notes).

    Parameters
    ----------
    plants : sequence of SISO systems
        The joints' plants with their inner loops closed (discrete at ``dt``), e.g. the
        diagonal of :func:`inner_closed` of the identified plant's diagonal elements.
    W1, W2 : weights, one pair for all joints, or sequences with one per joint
    dt : float
    **options
        Passed to :func:`robust.design_rilc`.
    """
    plants = tuple(as_statespace(p, f"plants[{i}]") for i, p in enumerate(plants))
    n = len(plants)
    W1s, W2s = (_per_joint(W, n, name) for W, name in ((W1, "W1"), (W2, "W2")))
    designs = tuple(design_rilc(p, w1, w2, dt=dt, **options) for p, w1, w2 in zip(plants, W1s, W2s))
    return DecentralizedDesign(designs, plants)


def _per_joint(W, n, name):
    if isinstance(W, (list, tuple)):
        if len(W) != n:
            raise ModelError(f"'{name}': {len(W)} weights for {n} joints; expected one, or one per joint")
        return tuple(W)
    return (W,) * n


def coupled_loop_poles(G, inner, controller, dt: float) -> np.ndarray:
    """Poles of the sampled-data loop: ZOH plant, inner loops and the outer controller at ``dt``.

    The command is C_pd (C (r - y) - y): the loop closes y through K = C_pd (C + I).
    """
    T = inner_closed(G, inner, dt)
    C = as_statespace(controller, "controller")
    _check_dt(C, dt, "controller")
    loop = control.feedback(T * C, np.eye(T.noutputs))
    return np.linalg.eigvals(np.asarray(loop.A, float))


def coupled_mu(G, inner, controller, W1, W2, dt: float, omega=None) -> MussvResult:
    """mu of the decentralized (or any) controller for the coupled plant (module notes, step 3).

    Parameters
    ----------
    G : square plant, continuous (ZOH at ``dt``) or discrete
    inner, controller : discrete at ``dt``
    W1, W2 : continuous SISO weights, one for every joint or one per joint (Tustin at ``dt``)
    omega : array_like, optional
        Default: 400 points from 1e-2 rad/s to 0.999 x the Nyquist frequency.
    """
    T = inner_closed(G, inner, dt)
    C = as_statespace(controller, "controller")
    _check_dt(C, dt, "controller")
    if omega is None:
        omega = _default_check_grid(dt)
    omega = np.asarray(omega, float)
    return mussv(_interconnection(T, C, W1, W2, dt, omega), _coupled_blocks(T.noutputs), omega)


def _default_check_grid(dt: float) -> np.ndarray:
    """400 points from 1e-2 rad/s to 0.999 x the Nyquist frequency pi/dt."""
    return np.logspace(-2, np.log10(0.999 * np.pi / dt), 400)


def _coupled_blocks(n: int) -> list:
    """diag(Delta_1, ..., Delta_n) (complex scalars) and the full n x n performance block."""
    return [[1, 1]] * n + [[n, n]]


def _interconnection(T, C, W1, W2, dt, omega) -> np.ndarray:
    """The frequency response (n_freq, 2n, 2n) of the interconnection of the module notes.

    W1, W2: continuous SISO weights, one for every joint or a sequence with one per joint
    (Tustin at ``dt``); T and C discrete at ``dt``.
    """
    n = T.noutputs
    Tf, Cf = freqresp(T, omega), freqresp(C, omega)
    w1, w2 = (np.stack([freqresp(tustin(W, dt, name=name), omega)[:, 0, 0] for W in _per_joint(Ws, n, name)], axis=1)
              for Ws, name in ((W1, "W1"), (W2, "W2")))
    eye = np.eye(n)[None]
    CT, TC = Cf @ Tf, Tf @ Cf
    inv_i, inv_o = np.linalg.inv(eye + CT), np.linalg.inv(eye + TC)
    M = np.empty((omega.size, 2 * n, 2 * n), complex)
    # diag(w) X scales the rows of X: z_Delta,i = W2_i u_i and z_perf,i = W1_i e_i
    M[:, :n, :n] = -w2[:, :, None] * (inv_i @ CT)
    M[:, :n, n:] = w2[:, :, None] * (inv_i @ Cf)
    M[:, n:, :n] = -w1[:, :, None] * (inv_o @ Tf)
    M[:, n:, n:] = w1[:, :, None] * inv_o
    return M


def _check_dt(sys, dt, name):
    if sys.nstates and (is_continuous(sys) or not np.isclose(sample_time(sys), dt, rtol=1e-9)):
        raise ModelError(f"'{name}': expected a discrete system at dt = {dt} s, got dt = {sys.dt}")
