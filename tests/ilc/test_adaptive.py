import numpy as np
import pytest

from ilc.actuated_arm import ActuatedArm
from ilc.adaptive import AdaptiveGains, AdaptiveILCResult, adaptive_ilc, model_from_dict, parameter_bound
from ilc.dynamics import coriolis_matrix
from ilc.kinematics import end_effector
from ilc.records import merge_arrays, split_arrays
from ilc.trajectory import JointReference
from ilcbase.errors import ConfigError


@pytest.fixture(scope="module")
def exact_run():
    """Thesis gains, default arm, circle of sec. 6.2, exact velocities, 30 trials."""
    return adaptive_ilc(30)


def test_each_joint_learns_to_20_percent_in_30_trials(exact_run):
    # Acceptance: RMS of each joint at iteration 30 <= 20 % of iteration 1.
    ratio = exact_run.rms[-1] / exact_run.rms[0]
    assert np.all(ratio <= 0.20), ratio


def test_composite_energy_6_4_is_non_increasing(exact_run):
    assert np.all(np.diff(exact_run.energy) <= 0.0)
    assert exact_run.energy_non_increasing and exact_run.energy[-1] > 0


def test_two_learned_signals_that_only_grow(exact_run):
    # (6.3) with diagonal Gamma: both increments Gamma eta^T e' are >= 0 (x.x and sgn(x).x).
    theta = exact_run.theta
    assert theta.shape == (30, exact_run.reference.t.size, 2)
    assert np.all(np.diff(theta, axis=0) >= 0.0) and theta[-1].max() > 0


def test_trajectories_are_consistent(exact_run):
    np.testing.assert_allclose(exact_run.errors, exact_run.reference.q - exact_run.joints)
    np.testing.assert_allclose(exact_run.end_effector[-1], end_effector(exact_run.joints[-1], 0.5, 0.4))
    # the last trial follows the circle within a few millimetres
    radius = np.hypot(exact_run.end_effector[-1, :, 0] - 0.5, exact_run.end_effector[-1, :, 1])
    assert np.max(np.abs(radius - 0.3)) < 0.02


def test_the_bound_of_6_6_holds_along_the_trials(exact_run):
    # q~'^T (M' q_d'' + C'(q, q') q_d' + B' q_d' + G') <= alpha |q~'|^2 + delta |q~'|_1 (volts).
    model = ActuatedArm()
    alpha, delta = parameter_bound(model, exact_run.reference)
    k = np.sqrt(np.prod(model.gains))
    ref = exact_run.reference
    for trial in (0, -1):
        q = np.radians(exact_run.joints[trial])
        e_dot = ref.qd - np.gradient(exact_run.joints[trial], exact_run.dt, axis=0)
        qdot = np.radians(ref.qd - e_dot)
        M = model.inertia(q)
        Y = (M @ np.radians(ref.qdd)[..., None])[..., 0] + (coriolis_matrix(q, qdot, model.arm)
                                                           @ np.radians(ref.qd)[..., None])[..., 0]
        Y = (Y + model.damping * np.radians(ref.qd)) / k  # volts; G = 0 on the default arm
        lhs = np.sum(e_dot * Y, axis=1)
        rhs = alpha * np.sum(e_dot**2, axis=1) + delta * np.sum(np.abs(e_dot), axis=1)
        assert np.all(lhs <= rhs + 1e-12)


def test_filtered_numeric_differentiation_still_learns():
    # sec. 6.2: low-pass filters of 6 and 4 rad/s on the numeric derivative.
    run = adaptive_ilc(30, velocity="filtered")
    ratio = run.rms[-1] / run.rms[0]
    assert np.all(ratio < 0.5), ratio
    assert np.all(np.diff(run.rms, axis=0)[-10:] < 0)  # still decreasing at the end


def test_sat_reduces_high_frequency_torque_energy_under_noise():
    # sec. 6.3 obs. 5: sat instead of sgn reduces chattering. Encoder of 0.01 deg, 0.02 deg noise.
    common = dict(velocity="filtered", noise=0.02, quantization=0.01, seed=1)
    sgn = adaptive_ilc(15, **common)
    sat = adaptive_ilc(15, sat=0.05, **common)
    late_sgn, late_sat = sgn.hf_torque_energy[-5:].mean(), sat.hf_torque_energy[-5:].mean()
    assert late_sat < late_sgn
    assert sgn.hf_torque_energy[-1] > sgn.hf_torque_energy[0]  # the chattering grows with theta


def test_fixed_step_kernel_matches_solve_ivp():
    # Same errors to 1e-4 relative against scipy's RK45 per control period (the baseline of
    # benchmarks/bench_ilc.py), on the first 2 s of the circle.
    full = adaptive_ilc(1).reference
    short = JointReference(full.t[:501], full.q[:501], full.qd[:501], full.qdd[:501])
    ours = adaptive_ilc(2, reference=short)
    ref = adaptive_ilc(2, reference=short, integrator="solve_ivp")
    np.testing.assert_allclose(ours.rms, ref.rms, rtol=1e-4)
    assert np.max(np.abs(ours.errors - ref.errors)) <= 1e-4 * np.max(np.abs(ref.errors))


@pytest.mark.parametrize("options", [
    {},
    {"velocity": "filtered", "noise": 0.02, "quantization": 0.01, "sat": 0.05, "voltage_limit": 0.05, "seed": 4},
], ids=["exact-sgn", "filtered-noise-sat-clipped"])
def test_compiled_kernel_equals_the_python_loop(options):
    # Issue 13: the compiled trial reproduces the reference loop to 1e-9 (it does the same
    # floating-point operations in the same order, so in practice to the last bit). The
    # second case exercises every option of the kernel at once; 0.05 V clips the command.
    full = adaptive_ilc(1).reference
    short = JointReference(full.t[:301], full.q[:301], full.qd[:301], full.qdd[:301])
    ref = adaptive_ilc(3, reference=short, kernel="python", **options)
    ours = adaptive_ilc(3, reference=short, **options)
    assert (ref.config.pop("kernel"), ours.config.pop("kernel")) == ("python", "compiled")
    assert ours.config == ref.config
    np.testing.assert_allclose(ours.rms, ref.rms, rtol=1e-9)
    for name in ("joints", "torques", "theta"):
        a, b = getattr(ours, name), getattr(ref, name)
        assert np.max(np.abs(a - b)) <= 1e-9 * np.max(np.abs(b)), name
    if "voltage_limit" in options:
        assert np.max(np.abs(ours.torques)) == 0.05


def test_result_round_trips_exactly():
    full = adaptive_ilc(1).reference
    short = JointReference(full.t[:50], full.q[:50], full.qd[:50], full.qdd[:50])
    run = adaptive_ilc(2, reference=short, sat=0.1)
    payload, arrays = split_arrays(run.to_dict())
    back = AdaptiveILCResult.from_dict(merge_arrays(payload, arrays))
    for name in ("joints", "errors", "torques", "theta", "rms", "energy"):
        np.testing.assert_array_equal(getattr(back, name), getattr(run, name))
    assert back.config == run.config and model_from_dict(back.model) == ActuatedArm()


def test_bad_gains_and_options():
    with pytest.raises(ConfigError, match="'KP' is not positive definite \\(smallest eigenvalue -0.01"):
        AdaptiveGains(kp=np.diag([0.02, -0.01]))
    with pytest.raises(ConfigError, match="'Gamma': expected a 2 x 2 matrix"):
        AdaptiveGains(gamma=np.eye(3))
    with pytest.raises(ConfigError, match="'KD': expected a finite symmetric matrix"):
        AdaptiveGains(kd=[[1.0, 0.5], [0.0, 1.0]])
    with pytest.raises(ConfigError, match="'substeps' = 2"):
        adaptive_ilc(1, substeps=2)
    with pytest.raises(ConfigError, match="'sat' = -0.05"):
        adaptive_ilc(1, sat=-0.05)
    with pytest.raises(ConfigError, match="'velocity' = 'measured'"):
        adaptive_ilc(1, velocity="measured")
    with pytest.raises(ConfigError, match="'integrator' = 'euler'"):
        adaptive_ilc(1, integrator="euler")
    with pytest.raises(ConfigError, match="'cutoffs' = \\(6.0, 0.0\\)"):
        adaptive_ilc(1, cutoffs=(6, 0))
    with pytest.raises(ConfigError, match="'voltage_limit' = 0"):
        adaptive_ilc(1, voltage_limit=0)
    with pytest.raises(ConfigError, match="'kernel' = 'fortran': expected one of 'auto', 'compiled', 'python'"):
        adaptive_ilc(1, kernel="fortran")
    with pytest.raises(ConfigError, match="'kernel' = 'compiled' with 'integrator' = 'solve_ivp'"):
        adaptive_ilc(1, integrator="solve_ivp", kernel="compiled")
