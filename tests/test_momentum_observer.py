"""The generalized-momentum observer of one arm (systems/hardware/momentum_observer.py,
docs/identification.md): the discrete law, the model terms against the
arm's dynamics, and a single UR5 on a discrete plant with a known external
wrench (recovered with the observer's time constant) and in free motion
(zero residual)."""

import numpy as np
import pytest
from pydrake.common.value import AbstractValue
from pydrake.multibody.math import SpatialForce
from pydrake.multibody.plant import ExternallyAppliedSpatialForce
from pydrake.systems.analysis import Simulator
from pydrake.systems.framework import BasicVector, DiagramBuilder, LeafSystem
from pydrake.systems.primitives import LogVectorOutput

from coopmanip.diagrams.config.scenario import Scenario
from coopmanip.diagrams.run.scenarios import load_scenario
from coopmanip.diagrams.station.arms import MakeArmPlant, arm_kind
from coopmanip.systems.arms.arm_model import SENSOR_BODY
from coopmanip.systems.common.task_space import PLANAR, SPATIAL
from coopmanip.systems.hardware import momentum_observer as mo

H = 1e-3
GAIN = 50.0  # K_I: a 20 ms time constant


def test_the_discrete_observer_is_a_first_order_filter_of_the_external_torque():
    """Momenta that move by h (tau + beta + tau_ext) a step (beta at the
    step's start, tau and tau_ext held over it, as a discrete plant moves
    them): r_k = (1 - K_I h) r_k-1 + K_I h (tau_ext - tau_known) exactly, from
    r_0 = 0 at whatever momentum the first tick sees."""
    rng = np.random.default_rng(0)
    n = 3
    gain = np.array([50.0, 80.0, 200.0])
    state = mo.initial_observer_state(n)
    p = rng.normal(size=n)
    tau = tau_ext = known = np.full(n, np.nan)  # the step before the start: unused
    r_last = None
    for k in range(300):
        beta = rng.normal(size=n)
        step = mo.observer_step(state, momentum=p, beta=beta, applied_torque=tau, known_torque=known, gain=gain,
                                period=H)
        if k == 0:
            np.testing.assert_array_equal(step.residual, 0.0)
        else:
            expected = (1 - gain * H) * r_last + gain * H * (tau_ext - known)
            np.testing.assert_allclose(step.residual, expected, rtol=1e-9, atol=1e-12)
        np.testing.assert_array_equal(mo.last_residual(step.next_state), step.residual)
        r_last, state = step.residual, step.next_state
        # The coming step: its torque, external torque and known part.
        tau = rng.normal(size=n)
        tau_ext = np.sin(0.05 * k) * np.array([1.0, -2.0, 0.5])
        known = 0.3 * tau_ext
        p = p + H * (tau + beta + tau_ext)


def test_a_gain_the_discrete_observer_cannot_take_is_refused():
    with pytest.raises(ValueError, match="K_I h < 1"):
        mo.MomentumObserverGains(gain=1000.0, period=H)
    with pytest.raises(ValueError, match="K_I > 0"):
        mo.MomentumObserverGains(gain=[50.0, 0.0], period=H)
    with pytest.raises(ValueError, match="2 entries; the arm has 6"):
        mo.MomentumObserverGains(gain=[50.0, 60.0], period=H).vector(6)


@pytest.mark.parametrize("arm", ["planar", "ur5"])
def test_beta_is_the_kinetic_energy_gradient_less_gravity_and_damping(arm):
    """C^T q' = d/dq (q'^T H(q) q' / 2) (Lagrange: p' = tau + dT/dq - g - D q'),
    checked by central differences of T; H includes the reflected rotor
    inertia (the planar arms' 0.02 kg m^2) and D the joints' damping."""
    plant = MakeArmPlant(Scenario().arms[0], PLANAR) if arm == "planar" else ur5().make_plant()
    n = plant.num_velocities()
    context = plant.CreateDefaultContext()
    rng = np.random.default_rng(1)
    q, v = rng.uniform(-1.0, 1.0, n), rng.normal(0.0, 1.0, n)
    damping = mo.joint_damping(plant)
    terms = mo.momentum_terms(plant, context, q, v, damping)

    def kinetic(x):
        plant.SetPositions(context, x)
        return 0.5 * v @ plant.CalcMassMatrix(context) @ v

    dT = np.array([(kinetic(q + 1e-6 * e) - kinetic(q - 1e-6 * e)) / 2e-6 for e in np.eye(n)])
    plant.SetPositions(context, q)
    gravity = plant.CalcGravityGeneralizedForces(context)
    np.testing.assert_allclose(terms.beta, dT + gravity - damping * v, rtol=1e-6, atol=1e-8)
    if arm == "planar":
        np.testing.assert_array_equal(damping, 0.005)
        # Each joint's reflected inertia is on H's diagonal beyond the links'.
        assert np.all(np.diag(terms.H) > 0.02)


# --- a single UR5 on a discrete plant --------------------------------------------------


def ur5():
    """The arm kind of spatial_kawasaki's arm_a: a UR5 from example-robot-data,
    its massless wrist sensor body at tool0, its base turned +90 deg about z."""
    return arm_kind(load_scenario(name="spatial_kawasaki").arms[0], SPATIAL)


# Joint-space PD about a pose with gravity from the arm's own model, each
# joint's gains scaled by its inertia at the pose (a 20 rad/s, critically
# damped loop: the wrist's 1e-3 kg m^2 takes no more at 1 ms).
OMEGA = 20.0
Q0 = np.array([0.0, -1.0, 1.5, -0.5, 1.2, 0.3])
F_EXT = np.array([0.3, -0.2, 0.1, 5.0, -3.0, 8.0])  # (torque, force) at the sensor body, world
STEP_S = 0.3


class GravityPD(LeafSystem):
    """tau = diag(H(Q0)) (w^2 (q_d(t) - q) + 2 w (q'_d - q')) - tau_g(q), from
    the state of this tick: the actuation a Kawasaki arm controller gives
    (a feedthrough of its estimated_state and of time)."""

    def __init__(self, plant, motion):
        super().__init__()
        self._plant, self._motion = plant, motion
        n = plant.num_velocities()
        self._n = n
        context = plant.CreateDefaultContext()
        plant.SetPositions(context, Q0)
        self._inertia = np.diag(plant.CalcMassMatrix(context)).copy()
        self._x = self.DeclareVectorInputPort("estimated_state", 2 * n)
        self.DeclareVectorOutputPort("actuation", BasicVector(n), self._calc)

    def _calc(self, context, output):
        x = self._x.Eval(context)
        q_d, v_d = self._motion(context.get_time())
        model = self._plant.CreateDefaultContext()
        self._plant.SetPositions(model, x[: self._n])
        tau = self._inertia * (OMEGA**2 * (q_d - x[: self._n]) + 2 * OMEGA * (v_d - x[self._n:]))
        output.SetFromVector(tau - self._plant.CalcGravityGeneralizedForces(model))


# The wrist check: the UR5-class sensor's noise (SPATIAL wrench entries, N and N m)
# as if it had reliability_noise's 0.02 N and 2e-4 N m, 8 sigmas of it after
# the observer's filter, tared over [0.1, 0.2) s.
CHECK = mo.BiasCheck.from_noise(noise_std=np.array([0.02] * 3 + [2e-4] * 3), gain=GAIN, period=H, sigmas=8.0,
                                tare_start=0.1, tare_end=0.2)


def ur5_run(*, moving, wrench_bias=None, duration=0.8, drift=None):
    """The UR5 (``ur5()``, a discrete plant at 1 ms) under GravityPD,
    holding Q0 or moving about it; F_EXT from STEP_S when not moving. The
    observer reads the arm's state and the torque the plant applied, with
    a second observer that also reads a wrist reading of the wrench (the
    arm applies -F_EXT, plus ``wrench_bias``, plus ``drift`` = (start s,
    rate per s, 6 entries) growing from its start) and checks it (CHECK).
    Returns the logs."""
    builder = DiagramBuilder()
    kind = ur5()
    plant = builder.AddSystem(kind.make_plant(time_step=H))
    model = kind.make_plant()
    body = plant.GetBodyByName(SENSOR_BODY)

    def motion(t):
        if not moving:
            return Q0, np.zeros(6)
        w = 2 * np.pi * np.array([0.7, 0.5, 0.9, 1.1, 0.8, 1.3])
        return Q0 + 0.3 * np.sin(w * t), 0.3 * w * np.cos(w * t)

    controller = builder.AddSystem(GravityPD(model, motion))
    builder.Connect(plant.get_state_output_port(), controller.get_input_port(0))
    builder.Connect(controller.get_output_port(0), plant.get_actuation_input_port())

    class Push(LeafSystem):
        def __init__(self):
            super().__init__()
            self.DeclareAbstractOutputPort(
                "forces", lambda: AbstractValue.Make([ExternallyAppliedSpatialForce()]), self._calc)

        def _calc(self, context, output):
            force = ExternallyAppliedSpatialForce()
            force.body_index = body.index()
            on = not moving and context.get_time() >= STEP_S - 1e-9
            force.F_Bq_W = SpatialForce(F_EXT if on else np.zeros(6))
            output.set_value([force])

    push = builder.AddSystem(Push())
    builder.Connect(push.get_output_port(0), plant.get_applied_spatial_force_input_port())
    kinematics = kind.kinematics
    gains = mo.MomentumObserverGains(gain=GAIN, period=H)
    observer = builder.AddSystem(mo.MomentumObserver(plant=model, gains=gains))
    checked = builder.AddSystem(mo.MomentumObserver(plant=model, gains=gains, kinematics=kinematics, wrench_size=6,
                                                    check=CHECK))
    bias = np.zeros(6) if wrench_bias is None else np.asarray(wrench_bias)

    class Wrist(LeafSystem):
        """F_i = -F_EXT in the task layout (f, n), plus the bias: the reading
        of the step that ends at the state the same update reads."""

        def __init__(self):
            super().__init__()
            self.DeclareVectorOutputPort("wrench_measured", BasicVector(6), self._calc)

        def _calc(self, context, output):
            on = not moving and context.get_time() >= STEP_S - 1e-9
            F = -np.concatenate([F_EXT[3:], F_EXT[:3]]) if on else np.zeros(6)
            if drift is not None and context.get_time() > drift[0]:
                F = F + (context.get_time() - drift[0]) * np.asarray(drift[1])
            output.SetFromVector(F + bias)

    wrist = builder.AddSystem(Wrist())
    for system in (observer, checked):
        builder.Connect(plant.get_state_output_port(), system.GetInputPort("estimated_state"))
        builder.Connect(plant.get_net_actuation_output_port(), system.GetInputPort("actuation_applied"))
    builder.Connect(wrist.get_output_port(0), checked.GetInputPort("wrench_measured"))
    logs = {name: LogVectorOutput(port, builder, H) for name, port in (
        ("residual", observer.GetOutputPort("residual")), ("disagreement", checked.GetOutputPort("residual")),
        ("bias", checked.GetOutputPort("wrench_bias")), ("alarm", checked.GetOutputPort("bias_alarm")),
        ("state", plant.get_state_output_port()), ("actuation", controller.get_output_port(0)))}
    diagram = builder.Build()
    simulator = Simulator(diagram)
    context = simulator.get_mutable_context()
    plant.SetPositions(plant.GetMyMutableContextFromRoot(context), Q0)
    simulator.AdvanceTo(duration)
    out = {name: log.FindLog(context).data().T for name, log in logs.items()}
    out["time"] = logs["state"].FindLog(context).sample_times()
    out["J"] = kinematics.jacobian(out["state"][-1][:6])
    return out


@pytest.fixture(scope="module")
def pushed():
    return ur5_run(moving=False)


def test_a_known_wrench_on_a_ur5_is_recovered_with_the_observer_time_constant(pushed):
    """A wrench steps onto the sensor body at 0.3 s: the residual rises to
    J^T F (K 29's map; J of the grasp frame, task layout) as 1 - (1 - K_I
    h)^k: K_I h = 5 % at the first tick, 64 % after 1/K_I = 20 ms (61-64 %
    measured: the arm deflects under it), and it holds there within 0.1 %
    (1e-5 measured)."""
    t, r = pushed["time"], pushed["residual"]
    J = pushed["J"]
    tau_ext = J.T @ np.concatenate([F_EXT[3:], F_EXT[:3]])
    before = t < STEP_S
    assert np.abs(r[before]).max() < 1e-3 * np.abs(tau_ext).max()
    end = t > STEP_S + 10 / GAIN
    np.testing.assert_allclose(r[end][-1], tau_ext, rtol=0, atol=1e-3 * np.abs(tau_ext).max())
    first = np.searchsorted(t, STEP_S + H - 1e-9)
    np.testing.assert_allclose(r[first], GAIN * H * tau_ext, rtol=0.06)
    k = np.searchsorted(t, STEP_S + 1.0 / GAIN)
    ticks = round((t[k] - STEP_S) / H)
    expected = 1.0 - (1.0 - GAIN * H) ** ticks  # 0.64 at 20 ticks
    np.testing.assert_allclose(r[k], expected * tau_ext, rtol=0, atol=0.02 * np.abs(tau_ext).max())


def test_with_its_wrist_reading_the_residual_is_the_sensor_disagreement(pushed):
    """The same push, with the sensor reading it exactly: the disagreement
    stays below 1e-3 of the push's torque through the step (4e-5
    measured); a bias b on the reading shows as J^T b."""
    d = pushed["disagreement"]
    J = pushed["J"]
    tau_ext = J.T @ np.concatenate([F_EXT[3:], F_EXT[:3]])
    assert np.abs(d).max() < 1e-3 * np.abs(tau_ext).max()
    bias = np.array([0.5, 0.0, -0.3, 0.0, 0.05, 0.0])
    biased = ur5_run(moving=False, wrench_bias=bias, duration=0.25)
    np.testing.assert_allclose(biased["disagreement"][-1], biased["J"].T @ bias, rtol=1e-3, atol=1e-6)


def test_in_free_motion_the_residual_stays_at_zero():
    """Every joint moving (0.3 rad at 0.5-1.3 Hz, up to 2.8 rad/s, torques up
    to 120 N m): the residual stays below 1e-3 of the torques (4e-4
    measured: the explicit beta over a step), where a residual fed the
    controller's command instead of the applied torque reads 1.1 %."""
    free = ur5_run(moving=True)
    scale = np.abs(free["actuation"]).max()
    assert scale > 100.0
    assert np.abs(free["residual"]).max() < 1e-3 * scale


def test_the_bias_check_tares_then_flags_a_drift_not_a_constant_bias():
    """The arm held, pushed at 0.3 s and read exactly but for the bias:
    b^ = J^-T r is the bias itself (within 1e-3 of 0.5 N); a constant bias is
    tared and never flagged, through the push; a drift of 1 N/s on f_x from
    0.4 s is flagged when the observer's first-order filter of the ramp
    crosses the threshold (8 sigmas of the filtered noise at K_I h = 0.05,
    25.6 mN: 43 ms by the discrete filter), within 2 ticks. (In fast motion b^ lags J^T b's
    turning: 4 % of a 0.5 N bias with every UR5 joint at up to 2.8 rad/s.)"""
    np.testing.assert_allclose(CHECK.threshold[:3], 8 * 0.02 * np.sqrt(GAIN * H / (2 - GAIN * H)), rtol=1e-12)
    bias = np.array([0.5, 0.0, -0.3, 0.0, 0.05, 0.0])
    constant = ur5_run(moving=False, wrench_bias=bias, duration=0.6)
    np.testing.assert_allclose(constant["bias"][-1], bias, rtol=0, atol=1e-3)
    assert constant["alarm"][-1].tolist() == [0.0, 0.0, -1.0]
    rate = np.array([1.0, 0, 0, 0, 0, 0])
    drifting = ur5_run(moving=False, duration=0.6, drift=(0.4, rate))
    alarm, ticks, first = drifting["alarm"][-1]
    assert alarm == 1.0 and ticks > 0
    # The discrete filter r_k = (1 - K h) r_k-1 + K h b_k of the ramp b_k.
    b_hat, k = 0.0, 0
    while b_hat <= CHECK.threshold[0]:
        k += 1
        b_hat = (1 - GAIN * H) * b_hat + GAIN * H * (k * H * rate[0])
    assert abs(first * H - (0.4 + k * H)) <= 2 * H, (first * H, 0.4 + k * H)
    assert 0.041 < k * H < 0.045


def test_the_bias_check_refuses_what_it_cannot_check():
    with pytest.raises(ValueError, match="thresholds > 0"):
        mo.BiasCheck(threshold=(0.1, 0.0), tare_start_ticks=0, tare_end_ticks=10)
    with pytest.raises(ValueError, match="tare window"):
        mo.BiasCheck(threshold=(0.1,), tare_start_ticks=10, tare_end_ticks=10)
