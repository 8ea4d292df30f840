"""The rig trial (ilc.rig): the compiled kernel is the Python reference loop to the last bit, and
without quantization both are the loop's recursion; the effects' validation."""

import numpy as np
import pytest

from ilc.rig import RigEffects, rig_trial
from ilc.sampled import digital_loop
from ilcbase.errors import ConfigError

DT = 0.004


_RIG_CASES = [RigEffects(), RigEffects(saturation=3.0), RigEffects(quantization=0.01, noise=0.02, saturation=3.0),
              RigEffects(quantization=0.05, saturation=1e9)]


@pytest.mark.parametrize("plant_key", ["G", "G_half"])   # strictly proper; biproper (the loop equation)
@pytest.mark.parametrize("effects", _RIG_CASES, ids=["none", "saturation", "all", "quantization"])
def test_compiled_rig_trial_is_the_python_loop(thesis, exported, thesis_reference, plant_key, effects):
    # The kernel and the reference do the same floating-point operations in the same order, so
    # the samples are identical, quantized readings included (a reading on the edge of a count
    # is rounded the same way by both): exact equality, not a tolerance.
    discrete, _ = exported
    yd = thesis_reference(DT)[:700]
    loop = digital_loop(thesis[plant_key], discrete.implementation, DT, yd.size)
    rng = np.random.default_rng(7)
    V = 2.0 * rng.standard_normal(yd.size)   # volts: saturation at 3 V binds on some samples
    noise = None if effects.noise is None else effects.noise * rng.standard_normal(yd.size)
    compiled = rig_trial(loop, yd, V, effects, noise)
    python = rig_trial(loop, yd, V, effects, noise, kernel="python")
    np.testing.assert_array_equal(compiled[0], python[0])
    np.testing.assert_array_equal(compiled[1], python[1])
    if effects.saturation == 3.0:
        assert np.any(np.abs(compiled[1]) == 3.0)


def _rig_by_matrix_products(loop, yd, V, noise, limit):
    """The rig loop without quantization by numpy matrix products of the plant and the controller
    (another summation order than the kernel's row sums): an independent check of the recursion."""
    Gd, K = loop.parts
    A, B, C, D = (np.asarray(M, float) for M in (Gd.A, Gd.B, Gd.C, Gd.D))
    Ak, Bk, Ck, Dk = (np.asarray(M, float) for M in (K.A, K.B, K.C, K.D))
    x, xk, e, u = np.zeros(A.shape[0]), np.zeros(Ak.shape[0]), np.empty(yd.size), np.empty(yd.size)
    for i in range(yd.size):
        y, free = (C @ x)[0], (Ck @ xk)[0]
        # u = sat(free + Dk (yd - y - noise - D u) + V): solved for the unsaturated u, then clipped
        u[i] = np.clip((free + Dk[0, 0] * (yd[i] - y - noise[i]) + V[i]) / (1 + Dk[0, 0] * D[0, 0]), -limit, limit)
        seen = yd[i] - (y + noise[i] + D[0, 0] * u[i])
        e[i] = yd[i] - (y + D[0, 0] * u[i])
        x, xk = A @ x + B[:, 0] * u[i], Ak @ xk + Bk[:, 0] * seen
    return e, u


def test_compiled_rig_trial_without_quantization_is_the_loop_recursion(thesis, exported, thesis_reference):
    # Without rounding the trial is a continuous function of the arithmetic: another summation
    # order changes the samples by rounding only (1e-12 of the signals' scale leaves room for
    # the 700-step recursion's accumulation; the loop's slowest pole is |z| ~ 0.997).
    discrete, _ = exported
    yd = thesis_reference(DT)[:700]
    loop = digital_loop(thesis["G_half"], discrete.implementation, DT, yd.size)
    rng = np.random.default_rng(8)
    V, noise = 2.0 * rng.standard_normal(yd.size), 0.02 * rng.standard_normal(yd.size)
    e, u = rig_trial(loop, yd, V, RigEffects(noise=0.02, saturation=3.0), noise)
    e_ref, u_ref = _rig_by_matrix_products(loop, yd, V, noise, 3.0)
    assert np.any(np.abs(u_ref) == 3.0) and np.any(np.abs(u_ref) < 3.0)
    np.testing.assert_allclose(e, e_ref, rtol=0, atol=1e-12 * np.abs(e_ref).max())
    np.testing.assert_allclose(u, u_ref, rtol=0, atol=1e-12 * np.abs(u_ref).max())
    with pytest.raises(ConfigError, match="'kernel' = 'numba': expected one of 'compiled', 'python'"):
        rig_trial(loop, yd, V, RigEffects(), kernel="numba")


@pytest.mark.parametrize("field, value", [("quantization", 0.0), ("noise", -1.0), ("saturation", float("inf")),
                                          ("quantization", True)])
def test_effects_are_positive_numbers_or_none(field, value):
    with pytest.raises(ConfigError, match=f"'{field}' = {value!r}: expected a positive number or None"):
        RigEffects(**{field: value})
    with pytest.raises(ConfigError, match="'seed' = -1: expected a nonnegative integer"):
        RigEffects(seed=-1)
    assert not RigEffects().active and RigEffects(noise=0.01).active
    assert RigEffects.from_dict(RigEffects(quantization=0.01, seed=3).to_dict()) == RigEffects(quantization=0.01, seed=3)
