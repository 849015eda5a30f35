"""Kawasaki et al. on redundant arms, wired (issue 18 phase 2; docs/redundant_arms.md):
the AdaptiveArmController's redundant law (systems/kawasaki/redundancy.py) through its
ports, the self-motion gains of ``controller.kawasaki`` and their per-arm lengths, the
guard's joint-limit stop, and closed-loop runs of two Pandas (``panda_kawasaki``) and of a
UR5 with a Panda (``mixed_ur5_panda_kawasaki``).

The long runs are marked slow and shared (``panda_runs``, module-scoped).
"""

import itertools
import math

import numpy as np
import pytest
from run_cache import RunCache
from test_kawasaki_spatial_systems import random_spatial_motion
from test_spatial_kawasaki import FLOOR_FRACTION, FLOOR_S, lyapunov_growth

from coopmanip.diagrams.config.errors import DivergenceError, ScenarioError
from coopmanip.diagrams.controllers.kawasaki.config import KAWASAKI_VARIANTS
from coopmanip.diagrams.controllers.kawasaki.report import task_space_inertia, true_object_parameters
from coopmanip.diagrams.controllers.kawasaki.self_motion_report import change_per_cycle, joint_space_inertias
from coopmanip.diagrams.run.build import MakeCooperativeDiagram
from coopmanip.diagrams.run.guard import DivergenceGuard
from coopmanip.diagrams.run.scenarios import load_scenario
from coopmanip.diagrams.run.simulate import run
from coopmanip.diagrams.station.arms import arms_of
from coopmanip.diagrams.station.station import SCENES
from coopmanip.systems.arms import null_space as ns
from coopmanip.systems.common.task_space import SPATIAL
from coopmanip.systems.kawasaki.arm_controller import AdaptiveArmController, AdaptiveArmGains
from coopmanip.systems.kawasaki.lyapunov import kawasaki_lyapunov
from coopmanip.systems.kawasaki.redundancy import SelfMotionGains, arm_lyapunov_parts

PANDAS = "panda_kawasaki"
MIXED = "mixed_ur5_panda_kawasaki"
QUIET = "{visualization: {record: false}}"
H = 1e-3
GAINS = AdaptiveArmGains(K=[500.0, 500, 500, 5, 5, 5], rho=100.0, Omega=[1e-4, 1e-4, 1e-4, 5e-3, 5e-3, 5e-3],
                         Psi=[0.02, 0.02, 0.02, 1.0, 1.0, 1.0], Gamma=1e-3, filter_time_constant=0.02)
# The wrist readings are zero until the plant's first step (docs/kawasaki.md,
# Theorem 1): V is judged from here on, as for the UR5 pair.
AFTER_STARTUP_S = 0.05


def load(name, text=""):
    """A shipped scenario, unrecorded, with ``text`` (one overlay or a list) applied."""
    return load_scenario(name=name, text=[QUIET, *([text] if isinstance(text, str) else text)])


def arm_and_start(name, index):
    """(scenario, the arm entry, its ArmKind, its start q) of a shipped scenario."""
    scenario = load(name)
    arm = scenario.arms[index]
    kind = arms_of(scenario)[arm.name]
    X_WO = SPATIAL.world_pose(np.asarray(scenario.object.initial_pose, dtype=float))
    return scenario, arm, kind, kind.start(X_WO @ SCENES["spatial"].grasp_frame(arm))


def controller_for_arm(kind, arm, **options):
    return AdaptiveArmController(kinematics=kind.kinematics, regressor=kind.regressor, grasp_point=arm.grasp.position,
                                 gains=GAINS, period=H, initial_estimate=np.zeros(kind.regressor.num_parameters),
                                 task_space=SPATIAL, **options)


def random_inputs(kind, q0, rng):
    """One instant the controller sees near the arm's start: its state, wrist
    reading, the object's and the desired motion, F^d, sigma^, eta and the filter."""
    n = kind.num_joints
    x_o, x_d, a_d = random_spatial_motion(rng)
    p = kind.regressor.num_parameters
    return {"x": np.concatenate([q0 + rng.uniform(-0.05, 0.05, n), rng.normal(0.0, 0.3, n)]),
            "F": rng.normal(0.0, 3.0, 6), "x_o": x_o, "x_d": x_d, "a_d": a_d, "F_d": rng.normal(0.0, 3.0, 6),
            "sigma": kind.regressor.true_parameters() * rng.uniform(0.5, 1.5, p) + rng.normal(0.0, 0.01, p),
            "eta": rng.normal(0.0, 0.01, 6), "z": rng.normal(0.0, 3.0, 6)}


def evaluate(controller, inputs):
    """{output: value} and the state increments of one update at ``inputs``."""
    context = controller.CreateDefaultContext()
    for port, key in [("estimated_state", "x"), ("wrench_measured", "F"), ("object.estimated_state", "x_o"),
                      ("desired_state", "x_d"), ("desired_acceleration", "a_d"), ("wrench_desired", "F_d")]:
        controller.GetInputPort(port).FixValue(context, inputs[key])
    for group, key in enumerate(["sigma", "eta", "z"]):
        context.get_mutable_discrete_state().get_mutable_vector(group).SetFromVector(inputs[key])
    out = {controller.get_output_port(i).get_name(): controller.get_output_port(i).Eval(context).copy()
           for i in range(controller.num_output_ports())}
    update = controller.EvalUniquePeriodicDiscreteUpdate(context)
    for group, key in enumerate(["sigma", "eta", "z"]):
        out[f"d{key}"] = update.get_vector(group).CopyToVector() - inputs[key]
    return out


# --- the arm kind's own H -------------------------------------------------------------


@pytest.mark.parametrize("name, index", [(PANDAS, 0), (MIXED, 0)], ids=["panda", "ur5"])
def test_the_arm_kind_mass_matrix_is_its_own_plant_s(name, index):
    """ArmKind.mass_matrix (Pinocchio's CRBA on the model built from the own-model plant)
    is that plant's CalcMassMatrix to rounding (entries up to ~3 kg m²)."""
    _, _, kind, q0 = arm_and_start(name, index)
    context = kind.plant.CreateDefaultContext()
    for q in [q0, *np.random.default_rng(1).uniform(-1.5, 1.5, (4, kind.num_joints))]:
        kind.plant.SetPositions(context, q)
        np.testing.assert_allclose(kind.mass_matrix(q), kind.plant.CalcMassMatrix(context), rtol=0, atol=1e-13)


# --- the wired law --------------------------------------------------------------------


def test_the_wired_redundant_law_on_the_ur5_is_the_square_law():
    """n = m through the controller: with self-motion gains (K_n = 30 N m s/rad, a posture
    term, N-bar from the UR5's own H) the redundant branch gives the square branch's
    torque, residual and updates to rounding, clipped or not (torques ~100 N m through J⁻¹,
    cond J ≲ 20), and its joint residual s_q is J⁻¹ s."""
    _, arm, kind, q0 = arm_and_start(MIXED, 0)
    assert kind.num_joints == 6
    self_motion = SelfMotionGains(damping=np.full(6, 30.0), mass_matrix=kind.mass_matrix,
                                  posture=ns.PostureObjective.mid_range(-np.pi * np.ones(6), np.pi * np.ones(6),
                                                                        gain=3.0))
    rng = np.random.default_rng(3)
    clipped = 0
    for limit in (None, np.full(6, 2.0)):
        square = controller_for_arm(kind, arm, torque_limit=limit)
        redundant = controller_for_arm(kind, arm, torque_limit=limit, self_motion=self_motion)
        for _ in range(4):
            inputs = random_inputs(kind, q0, rng)
            a, b = evaluate(square, inputs), evaluate(redundant, inputs)
            scale = np.abs(a["actuation"]).max()
            np.testing.assert_allclose(b["actuation"], a["actuation"], rtol=0, atol=1e-11 * scale)
            np.testing.assert_allclose(b["residual"], a["residual"], rtol=0, atol=1e-12)
            for key in ("dsigma", "deta", "dz"):
                np.testing.assert_allclose(b[key], a[key], rtol=0, atol=1e-11 * np.abs(a[key]).max(), err_msg=key)
            J = kind.kinematics.jacobian(inputs["x"][:6])
            np.testing.assert_allclose(b["joint_residual"], np.linalg.solve(J, a["residual"]), rtol=0, atol=1e-11)
            clipped += limit is not None and bool(np.any(np.abs(a["actuation"]) > 2.0))
    assert clipped > 0  # the back-calculation was exercised
    assert "joint_residual" not in a


def test_the_self_motion_torque_of_the_wired_controller_makes_no_task_space_force():
    """A Panda's controller with K_n = 5 against the same with K_n = 0 (same posture term,
    so the same q'_r): the difference of their torques is -N_W^T K_n s_n. With N-bar (H of
    the arm's own model) it gives no task-space acceleration, J H⁻¹ Δτ = 0, so the wrench
    of the held grasp, Λ (J H⁻¹ (τ - h) + J' q'), does not change; the Moore-Penrose N has
    no static wrench (J⁺ᵀ Δτ = 0) but does accelerate the grasp frame. Residuals and
    updates are the same in all four."""
    _, arm, kind, q0 = arm_and_start(PANDAS, 0)
    posture = kind.nominal_posture(gain=20.0)
    controllers = {
        (K_n, weight): controller_for_arm(kind, arm, self_motion=SelfMotionGains(
            damping=np.full(7, K_n), posture=posture, mass_matrix=kind.mass_matrix if weight else None))
        for K_n, weight in itertools.product((0.0, 5.0), (True, False))}
    rng = np.random.default_rng(5)
    for _ in range(4):
        inputs = random_inputs(kind, q0, rng)
        out = {key: evaluate(c, inputs) for key, c in controllers.items()}
        q = inputs["x"][:7]
        J, M = kind.kinematics.jacobian(q), kind.mass_matrix(q)
        Lambda = ns.task_space_inertia(J, M)
        for weight in (True, False):
            d_tau = out[5.0, weight]["actuation"] - out[0.0, weight]["actuation"]
            grasp_wrench = Lambda @ J @ np.linalg.solve(M, d_tau)
            scale = np.abs(Lambda @ J @ np.linalg.solve(M, out[0.0, weight]["actuation"])).max()
            assert np.abs(d_tau).max() > 1e-2  # N m: the damping acts (|s_n| ~ 0.1 rad/s here)
            if weight:
                assert np.abs(grasp_wrench).max() < 1e-12 * scale
            else:
                np.testing.assert_allclose(ns.pseudo_inverse(J).T @ d_tau, 0, atol=1e-12 * np.abs(d_tau).max())
                assert np.abs(grasp_wrench).max() > 1e-2 * np.abs(d_tau).max()
        for key in ("residual", "joint_residual", "dsigma", "deta", "dz"):
            for other in list(out.values())[1:]:
                np.testing.assert_allclose(other[key], out[0.0, True][key], rtol=0, atol=1e-12, err_msg=key)


def test_a_redundant_arm_needs_its_self_motion_gains():
    _, arm, kind, _ = arm_and_start(PANDAS, 0)
    with pytest.raises(ValueError, match="self_motion gains, not 7 joints"):
        controller_for_arm(kind, arm)
    with pytest.raises(ValueError, match="for 6 joints; the arm has 7"):
        controller_for_arm(kind, arm, self_motion=SelfMotionGains(damping=np.zeros(6)))


# --- the scenario's fields, checked against each arm --------------------------------------


def test_the_wiring_gives_each_arm_its_own_self_motion_gains():
    """The mixed pair: the UR5 runs the square law ("all" would skip it), the Panda the
    redundant one with the scenario's K_n, the posture of its own joint limits and H of its
    own model (its arm kind's, not the UR5's)."""
    scenario = load(MIXED, "{duration: 0.1}")
    built = MakeCooperativeDiagram(scenario)
    ur5, panda = (built.controllers[f"{a}.controller"] for a in ("arm_a", "arm_b"))
    assert ur5.self_motion() is None and not ur5.HasOutputPort("joint_residual")
    gains = panda.self_motion()
    np.testing.assert_array_equal(gains.damping, scenario.controller.kawasaki.null_space_damping["arm_b"])
    kind = built.model.arm_kinds["arm_b"]
    assert gains.mass_matrix == kind.mass_matrix and gains.mass_matrix.__self__ is kind
    np.testing.assert_array_equal(gains.posture.nominal, 0.5 * np.add(*kind.position_limits))
    assert gains.posture.gain == scenario.controller.kawasaki.posture_gain
    assert panda.regressor() is kind.regressor and panda.GetOutputPort("joint_residual").size() == 7


@pytest.mark.parametrize("name, text, field, why", [
    (PANDAS, "{controller: {kawasaki: {null_space_damping: {all: [5, 5, 5, 5, 5, 5]}}}}",
     "controller.kawasaki.null_space_damping.all", "7 entries"),
    (MIXED, "{controller: {kawasaki: {null_space_damping: {arm_a: [5, 5, 5, 5, 5, 5]}}}}",
     "controller.kawasaki.null_space_damping.arm_a", "no self-motion"),
    (PANDAS, "{actuators: {torque_limit: {all: [87, 87, 87, 87, 12, 12]}}}", "actuators.torque_limit.arm_a",
     "7 joints"),
    (PANDAS, "{plant_friction: {coulomb: {arm_b: [0.1, 0.1, 0.1, 0.1, 0.1, 0.1]}}}", "plant_friction.coulomb.arm_b",
     "7 joints"),
    (MIXED, "{actuators: {torque_limit: {all: [87, 87, 87, 87, 12, 12, 12]}}}", "actuators.torque_limit.arm_a",
     "6 joints"),
    (PANDAS, "{controller: {kawasaki: {null_space_damping: {all: [-1, 5, 5, 5, 5, 5, 5]}}}}",
     "controller.kawasaki.null_space_damping.all", ">= 0"),
    (PANDAS, "{controller: {kawasaki: {posture_margin: 0}}}", "controller.kawasaki.posture_margin", "> 0"),
    (PANDAS, "{controller: {kawasaki: {null_space_projector: khatib}}}", "controller.kawasaki.null_space_projector",
     "one of"),
])
def test_per_joint_fields_follow_each_arm_s_joints(name, text, field, why):
    """One line naming the field, checked against the arm's own joint count when the
    diagram is built (the loader does not know the models)."""
    with pytest.raises(ScenarioError) as e:
        MakeCooperativeDiagram(load(name, ["{duration: 0.1}", text]))
    assert e.value.field == field and why in str(e.value)


def test_per_joint_fields_of_the_right_lengths_build():
    lengths = ("{actuators: {torque_limit: {arm_a: [150, 150, 150, 28, 28, 28], arm_b: [87, 87, 87, 87, 12, 12, 12]}}, "
               "plant_friction: {coulomb: {arm_b: [0.1, 0.1, 0.1, 0.1, 0.1, 0.1, 0.1]}}}")
    scenario = load(MIXED, ["{duration: 0.1}", lengths])
    built = MakeCooperativeDiagram(scenario)
    assert built.interface.torque_limits["arm_b"] == [87, 87, 87, 87, 12, 12, 12]


def test_the_drift_change_per_revolution_is_zero_for_a_periodic_signal():
    """max |d(t) - d(t - T)| per revolution: 0 for a T-periodic d, the growth per
    revolution for a periodic d plus a ramp; a revolution not covered whole is left out."""
    t = np.arange(0.0, 12.0 + 1e-9, 1e-3)
    periodic = 0.3 + 0.2 * np.sin(2 * np.pi * t / 4.0)
    np.testing.assert_allclose(change_per_cycle(t, periodic, period=4.0, cycles=3), [0.0, 0.0], atol=1e-12)
    ramp = periodic + 0.05 * t / 4.0
    np.testing.assert_allclose(change_per_cycle(t, ramp, period=4.0, cycles=3), [0.05, 0.05], rtol=1e-9)
    assert change_per_cycle(t[t < 10.0], ramp[t < 10.0], period=4.0, cycles=3) == pytest.approx([0.05])


# --- the guard's joint limits ----------------------------------------------------------------


def test_the_guard_names_the_arm_the_joint_its_value_and_the_limit():
    scenario = load(PANDAS, "{duration: 0.1}")
    built = MakeCooperativeDiagram(scenario)
    root = built.diagram.CreateDefaultContext()
    plant = built.model.plant
    plant_context = plant.GetMyMutableContextFromRoot(root)
    instance = built.model.arm_instances["arm_b"]
    q = plant.GetPositions(plant_context, instance)
    assert DivergenceGuard(scenario, built).check(root) is None
    q[4] = 2.8973 + 1e-6  # joint 5's upper limit in panda.urdf, passed
    plant.SetPositions(plant_context, instance, q)
    assert DivergenceGuard(scenario, built).check(root) == (
        "arm_b.joint_limit", "joint 5 (panda_joint5) at 2.897301 rad is 1e-06 rad past its upper limit 2.897300 rad")
    off = load(PANDAS, ["{duration: 0.1}", "{guard: {joint_limits: false}}"])
    found = DivergenceGuard(off, built).check(root)
    assert found is None or found[0] != "arm_b.joint_limit"


def test_a_run_that_crosses_a_joint_limit_is_stopped_there_with_its_log():
    """No torque (controller none): the Pandas sag under the box, and arm_a's joint 2 reaches
    its upper limit 1.7628 rad at 0.224 s (the plant's limit constraint lets it pass by
    1e-8 rad, measured). The guard stops the run there, one line naming the arm, the
    joint, the value, the limit and the time; the log up to then is kept."""
    scenario = load(PANDAS, "{duration: 1.0, controller: {type: none}}")
    with pytest.raises(DivergenceError) as e:
        run(scenario)
    message = str(e.value)
    assert e.value.signal == "arm_a.joint_limit"
    assert len(message.splitlines()) == 1 and message.startswith(f"run stopped at t = {e.value.time:.4f} s:")
    assert "joint 2 (panda_joint2)" in message and "past its upper limit 1.762800 rad" in message
    assert 0.1 < e.value.time < 0.5
    t = e.value.log["time"]
    assert t[-1] == pytest.approx(e.value.time, abs=2e-3) and e.value.summary["complete"] is False
    q2 = e.value.log["arm_a.state_estimated"][:, 1]
    assert q2.max() > 1.7628 - 1e-6 and q2[0] < 1.7


# --- closed-loop runs (slow, shared) ------------------------------------------------------------


@pytest.fixture(scope="module")
def panda_runs():
    """Runs of the shipped redundant scenarios, each simulated once per module."""
    return RunCache(load)


# The whole of panda_kawasaki (12 s, 3 revolutions), as shipped.
WHOLE_RUN = ""
# One revolution without the null-space term: K_n = 0 and nu = 0 (the plain pseudo-inverse);
# the zeros spelled out, as an overlay merges into the scenario's map ({} keeps "all").
WITHOUT_NULL_SPACE = ("{duration: 4.0, trajectory: {revolutions: 1}, "
                      "controller: {kawasaki: {null_space_damping: {all: [0, 0, 0, 0, 0, 0, 0]}, posture_gain: 0.0}}}")


def scenario_lyapunov(log, scenario, built):
    """V of K 39 (adaptive_object) at every sample from the true parameters and the
    *scenario's* gains, each redundant arm's term 1/2 s_q^T H s_q with H from its own
    model plant: independent of what the built systems hold."""
    k = scenario.controller.kawasaki
    assert not KAWASAKI_VARIANTS[k.variant].adapt_arms
    sigma_o = true_object_parameters(scenario)
    arms = []
    for arm in scenario.arms:
        kind = built.model.arm_kinds[arm.name]
        q = log[f"{arm.name}.state_estimated"][:, :kind.num_joints]
        if kind.num_joints > 6:
            s, M = log[f"{arm.name}.controller.joint_residual"], joint_space_inertias(kind.plant, q)
        else:
            s, M = log[f"{arm.name}.controller.residual"], task_space_inertia(kind.plant, kind.kinematics, q)
        arms.append({"s": s, "M": M, "dsigma": None, "Gamma": k.arm_adaptation_gain,
                     "eta": log[f"{arm.name}.controller.force_integral"], "Psi": np.asarray(k.force_integral_gain)})
    return kawasaki_lyapunov(
        s_o=log["object.reference_model.residual"],
        M_o=SPATIAL.object_mass_matrices(sigma_o, SPATIAL.poses(log["object.state_estimated"])),
        dsigma_o=log["object.reference_model.parameter_estimate"] - sigma_o,
        Gamma_o=np.asarray(k.object_adaptation_gain), arms=arms)


@pytest.mark.slow
def test_the_lyapunov_function_does_not_grow_along_a_panda_run(panda_runs):
    """V of K 39 with the arms' 1/2 s_q^T H s_q (docs/redundant_arms.md), over the whole
    12 s, judged as the UR5 pair's (test_spatial_kawasaki): after the start-up it never
    grows while it is far above its floor, by more than sampling a non-increasing function
    explains (measured: it does not grow at all until 6.157 s); past that it sits at the
    floor, swinging with the circle (up to 12 times the sampling bound a sample), below a
    hundredth of V(0) (measured 0.44 %, the UR5 pair's 0.43 %). The run's monitor is the
    same V; its null-space part (1/2 s_n^T H s_n, reported apart) is a sliver of it."""
    scenario, log, summary, built = panda_runs.get(PANDAS, WHOLE_RUN)
    assert summary["complete"] and summary["duration_s"] == 12.0
    t = log["time"]
    V = scenario_lyapunov(log, scenario, built)
    np.testing.assert_allclose(log["lyapunov.V"], V, rtol=1e-12, atol=1e-15)
    above_floor = t <= FLOOR_S
    growth, explained = lyapunov_growth(t[above_floor], V[above_floor], after=AFTER_STARTUP_S)
    assert growth <= explained, (growth, explained)
    assert V[~above_floor].max() < FLOOR_FRACTION * V[0]
    assert V[-1] < 0.01 * V[np.searchsorted(t, AFTER_STARTUP_S)]  # 3.99 to 0.0065
    # The null-space part, recomputed from H, J and s_q of the log.
    kind = built.model.arm_kinds["arm_a"]
    q, s_q = log["arm_a.state_estimated"][:, :7], log["arm_a.controller.joint_residual"]
    for j in range(0, len(t), 500):
        task, null = arm_lyapunov_parts(kind.mass_matrix(q[j]), kind.kinematics.jacobian(q[j]), s_q[j])
        assert task + null == pytest.approx(0.5 * s_q[j] @ kind.mass_matrix(q[j]) @ s_q[j], rel=1e-10)
    null_space = log["lyapunov.V_null_space"]
    assert 0 < null_space.max() < 1e-2 * V.max()
    assert summary["lyapunov_null_space"]["max"] == pytest.approx(null_space.max())


@pytest.mark.slow
def test_two_pandas_carry_the_box_with_their_joints_inside_the_limits(panda_runs):
    _, log, summary, built = panda_runs.get(PANDAS, WHOLE_RUN)
    assert summary["max_grasp_violation_m"] < 0.5e-3
    assert summary["object_position_error_rms_per_cycle_m"][0] < 2e-3
    for arm in ("arm_a", "arm_b"):
        lower, upper = built.model.arm_kinds[arm].position_limits
        q = log[f"{arm}.state_estimated"][:, :7]
        assert np.all(q > lower) and np.all(q < upper)
        assert summary["self_motion"][arm]["least_joint_margin_rad"] == pytest.approx(
            np.minimum(q - lower, upper - q).min())


@pytest.mark.slow
def test_the_null_space_term_bounds_the_self_motion_drift(panda_runs):
    """The first revolution with and without the null-space term (K_n = 0, nu = 0: the plain
    pseudo-inverse). With it both joint paths return to within 0.04 rad of their start
    (measured 0.013 and 0.035 rad; 0.017 and 0.035 at most over the 12 s); without it arm
    A's does not (0.109 rad: Klein and
    Huang's non-cyclicity, 0.11 rad more each revolution over 12 s, examples/
    redundant_arms.py; arm B drifts 0.06 rad per revolution, which its first return,
    0.028 rad, does not yet show). Undamped, the self-motion residual keeps its energy:
    in this revolution V's null-space part reaches 5.9e-5 of V, against 2.5e-6 with
    K_n = 5 N m s/rad (1.1 % and 5.5e-5 over the 12 s run). The task does not notice:
    the same grasp and tracking."""
    _, log, with_term, _ = panda_runs.get(PANDAS, WHOLE_RUN)
    _, _, without, _ = panda_runs.get(PANDAS, WITHOUT_NULL_SPACE)
    assert without["complete"] and without["max_grasp_violation_m"] < 0.5e-3
    returns = {arm: (with_term["self_motion"][arm]["return_per_cycle_rad"][0],
                     without["self_motion"][arm]["return_per_cycle_rad"][0]) for arm in ("arm_a", "arm_b")}
    assert all(back < 0.04 for back, _ in returns.values()), returns
    assert all(back < 0.04 for arm in returns for back in with_term["self_motion"][arm]["return_per_cycle_rad"])
    assert returns["arm_a"][1] > 0.08 and returns["arm_a"][1] > 4 * returns["arm_a"][0], returns
    first = log["time"] <= 4.0
    share = ((log["lyapunov.V_null_space"][first] / log["lyapunov.V"][first]).max(),
             without["lyapunov_null_space"]["max_share_of_V"])
    assert share[1] > 2e-5 and share[1] > 10 * share[0], share
    assert without["object_position_error_rms_per_cycle_m"][0] == pytest.approx(
        with_term["object_position_error_rms_per_cycle_m"][0], rel=0.05)


@pytest.mark.slow
def test_a_ur5_and_a_panda_carry_the_box(panda_runs):
    """The mixed pair, 1 s: the grasp holds, the box follows, V does not grow after the
    start-up beyond the sampling bound, and the Panda's joints stay inside their limits."""
    scenario, log, summary, built = panda_runs.get(MIXED, "{duration: 1.0}")
    assert summary["complete"]
    assert summary["max_grasp_violation_m"] < 0.5e-3
    assert summary["object_position_error_rms_m"] < 2e-3
    V = scenario_lyapunov(log, scenario, built)
    np.testing.assert_allclose(log["lyapunov.V"], V, rtol=1e-12, atol=1e-15)
    growth, explained = lyapunov_growth(log["time"], V, after=AFTER_STARTUP_S)
    assert growth <= explained, (growth, explained)
    assert set(summary["self_motion"]) == {"arm_b"}
    assert summary["self_motion"]["arm_b"]["least_joint_margin_rad"] > 0.1
    assert not math.isnan(summary["lyapunov_null_space"]["max"])
