"""Stability analysis of Choi's scheme: the reduced loop against numbers made
without the controller's code, the Lyapunov condition, the report, the
command line, and simulation against the verdict. (Drake's linearization:
tests/test_linearization.py.)"""

import json
import math
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest
from pydrake.multibody.tree import JacobianWrtVariable
from pydrake.systems.framework import DiagramBuilder

from coopmanip.diagrams.analysis.stability import Analyzer, analyze, grid_poses
from coopmanip.diagrams.analysis.stability_report import table, write_report
from coopmanip.diagrams.analysis.stability_simulation import simulate_perturbed
from coopmanip.diagrams.config.scenario import scenario_data
from coopmanip.diagrams.controllers.choi.schedule import (
    choi_configuration,
    choi_configurations,
    choi_configurations_batched,
)
from coopmanip.diagrams.run.scenarios import load_scenario
from coopmanip.diagrams.run.simulate import run
from coopmanip.diagrams.station.station import AddPlantWithArmsAndObject
from coopmanip.systems.choi import chain_kinematics as ck
from coopmanip.systems.choi import closed_chain as cc
from coopmanip.systems.choi.decoupling import control
from coopmanip.systems.choi.stability import lyapunov_condition, verdict_of

ROOT = Path(__file__).resolve().parents[1]
UNSTABLE = "{controller: {choi: {object_stiffness: [-100.0, 500.0, 5.0]}}}"
MARGINAL = "{controller: {choi: {object_stiffness: [0, 0, 0], object_damping: [0, 0, 0]}}}"


def circle_pose(scenario, phi):
    r0 = np.asarray(scenario.object.initial_pose)
    return r0 + 0.015 * np.array([math.cos(phi) - 1, math.sin(phi), 0.0])


def test_lyapunov_condition_by_hand():
    """docs/choi.md: Lambda_2 = lambda_d min(lambda_p, 1) / (2 lambda_3)."""
    K = np.array([[4.0, 0.1], [0.0, 9.0]])
    D = np.array([[3.0, 0.0], [0.05, 5.0]])
    ly = lyapunov_condition(K, D)
    assert ly["lambda_d"] == 3.0 and ly["lambda_p"] == 4.0 and ly["lambda_3"] == 5.0
    assert ly["lambda_2"] == pytest.approx(0.1)
    assert ly["Lambda_2"] == pytest.approx(3.0 * 1.0 / 10.0)
    assert ly["certified"]
    assert not lyapunov_condition(np.array([[4.0, 0.5], [0.0, 9.0]]), D)["certified"]
    assert not lyapunov_condition(-K, D)["certified"]
    # Stacks give the same numbers per member.
    stack = lyapunov_condition(np.stack([K, -K]), np.stack([D, D]))
    assert list(stack["certified"]) == [True, False] and stack["lambda_2"][0] == pytest.approx(0.1)
    assert verdict_of([-1 + 2j, -1 - 2j])[0] == "asymptotically_stable"
    assert verdict_of([-1, 0.0 + 1j, 0.0 - 1j])[0] == "marginally_stable"
    assert verdict_of([-1, 0.02])[0] == "unstable"
    assert verdict_of([-1, 0.005])[0] == "marginally_stable"


def test_analytic_linearization_is_that_of_the_rigid_loop():
    """(b) against central differences of the full nonlinear rigid loop
    x'' = P (u(x, x') - C) - R x' along the manifold (x from the object pose
    by inverse kinematics, x' = N z')."""
    s = load_scenario(name="choi_closed", text="{controller: {choi: {object_stiffness: [300, 600, 3]}}}")
    a = Analyzer(s)
    layout, plant, context = a.layout, a.chain.plant, a.context
    r0 = np.asarray(s.object.initial_pose)
    x_d = choi_configuration(s, layout, r0)

    def object_acceleration(z, zdot):
        x = choi_configuration(s, layout, r0 + z, check=False)
        cc.set_choi_state(plant, context, layout, x, ck.manifold_basis(layout, x) @ zdot)
        T = cc.chain_terms(plant, context, layout)
        return T.accelerations(control(T, a.gains, x_d, np.zeros(9)))[6:]

    eps, zero = 1e-6, np.zeros(3)
    K = -np.column_stack([(object_acceleration(eps * e, zero) - object_acceleration(-eps * e, zero)) / (2 * eps)
                          for e in np.eye(3)])
    D = -np.column_stack([(object_acceleration(zero, eps * e) - object_acceleration(zero, -eps * e)) / (2 * eps)
                          for e in np.eye(3)])
    r = a.analytic(r0, True)
    np.testing.assert_allclose(r["K_r"], K, rtol=0, atol=1e-5 * np.abs(K).max())
    np.testing.assert_allclose(r["D_r"], D, rtol=0, atol=1e-5 * np.abs(D).max())
    assert r["manifold_leak"] < 1e-9


def effective_object_inertia(scenario, pose):
    """M_eff of the object carried by both arms, made without the chain
    model: M_0 = diag(m, m, I) from the scenario, plus each arm's joint
    inertia H_i (Drake's mass matrix) reflected through q_i' = J_i^{-1} T_i
    r_o', with J_i the wrist frame's Jacobian from Drake (rows x', z',
    phi' = -omega_y) and T_i the rigid grasp's twist map
    [[1, 0, -p_z], [0, 1, p_x], [0, 0, 1]], p = R(theta) p_oci^O."""
    builder = DiagramBuilder()
    model = AddPlantWithArmsAndObject(builder, scenario)
    plant = model.plant
    context = plant.CreateDefaultContext()
    layout = cc.chain_layout(plant, arm_names=scenario.arm_names(), arm_instances=model.arm_instances,
                             object_instance=model.object_instance, kinematics=model.arm_kinematics,
                             grasp_frames=model.grasp_frames, task_space=model.task_space)
    x = choi_configuration(scenario, layout, pose)
    for i, arm in enumerate(scenario.arms):
        plant.SetPositions(context, model.arm_instances[arm.name], x[3 * i : 3 * i + 3])
    plant.SetPositions(context, model.object_instance, np.asarray(pose))
    M = plant.CalcMassMatrix(context)
    o = scenario.object
    M_eff = np.diag([o.mass, o.mass, o.inertia_tensor()[1, 1]])
    theta = pose[2]
    for arm, v in zip(scenario.arms, layout.arm_v):
        frame = plant.GetFrameByName("wrist_sensor", model.arm_instances[arm.name])
        Jw = plant.CalcJacobianSpatialVelocity(context, JacobianWrtVariable.kV, frame, np.zeros(3),
                                               plant.world_frame(), plant.world_frame())
        J = np.vstack([Jw[3], Jw[5], -Jw[1]])[:, v]
        px, pz = arm.grasp.position
        p = (math.cos(theta) * px - math.sin(theta) * pz, math.sin(theta) * px + math.cos(theta) * pz)
        T = np.array([[1.0, 0.0, -p[1]], [0.0, 1.0, p[0]], [0.0, 0.0, 1.0]])
        G = np.linalg.solve(J, T)
        M_eff = M_eff + G.T @ M[np.ix_(v, v)] @ G
    return M_eff


def test_reduced_loop_is_the_object_spring_damper():
    """README: with the arm-arm decoupling the arms' own gains cancel on the
    manifold, leaving M_eff z'' + D_o z' + K_o z = 0. K_r, D_r and the
    eigenvalues of the analysis against that loop made from the scenario's
    K_o, D_o, object mass and inertia and Drake's arm dynamics alone (so a
    wrong gain block or a wrong object inertia in the chain model fails).
    Gains and object chosen unlike the defaults, each entry distinct."""
    K_o, D_o = [300.0, 700.0, 4.0], [60.0, 90.0, 0.8]
    s = load_scenario(name="choi_closed", text=(
        f"{{object: {{mass: 0.08, inertia: 1.5e-5}}, controller: {{choi: {{object_stiffness: {K_o}, "
        f"object_damping: {D_o}, arm_stiffness: [7.0, 0.5, 3.0], arm_damping: [0.2, 0.9, 0.4]}}}}}}"))
    a = Analyzer(s)
    r0 = np.asarray(s.object.initial_pose)
    poses = [r0, circle_pose(s, 0.75 * math.pi), circle_pose(s, 1.6 * math.pi), r0 + [0.01, -0.02, 0.15]]
    for pose, r in zip(poses, a.analytic_batch(poses, True)):
        M_eff = effective_object_inertia(s, pose)
        K, D = np.linalg.solve(M_eff, np.diag(K_o)), np.linalg.solve(M_eff, np.diag(D_o))
        # Rounding: P has ~1e-10 of its largest entry (test_closed_chain).
        np.testing.assert_allclose(r["K_r"], K, rtol=0, atol=1e-8 * np.abs(K).max())
        np.testing.assert_allclose(r["D_r"], D, rtol=0, atol=1e-8 * np.abs(D).max())
        A = np.block([[np.zeros((3, 3)), np.eye(3)], [-K, -D]])
        expected = np.sort(np.linalg.eigvals(A))
        np.testing.assert_allclose(r["eigenvalues_analytic"], expected, rtol=1e-8)


def test_lyapunov_condition_certifies_nothing_at_the_reference_gains():
    """README: at the start pose lambda_2 = 101 against Lambda_2 = 0.29
    (closed) and 9.7 against 0.40 (open); none of the 100 grid poses nor of
    the 24 circle poses is certified on either chain; in the paper's 3n form
    lambda_p = 0 on the closed chain (the decoupling zeroes the arm
    diagonal), so it never certifies there."""
    s = load_scenario(name="choi_closed")
    a = Analyzer(s)
    closed = a.analytic(s.object.initial_pose, True)
    opened = a.analytic(s.object.initial_pose, False)
    assert closed["lyapunov"]["lambda_2"] == pytest.approx(101.4, rel=0.01)
    assert closed["lyapunov"]["Lambda_2"] == pytest.approx(0.289, rel=0.01)
    assert opened["lyapunov"]["lambda_2"] == pytest.approx(9.66, rel=0.01)
    assert opened["lyapunov"]["Lambda_2"] == pytest.approx(0.398, rel=0.01)
    assert not closed["lyapunov"]["certified"] and not opened["lyapunov"]["certified"]
    # Yet both loops are stable: the condition is only sufficient.
    assert closed["verdict"] == opened["verdict"] == "asymptotically_stable"
    for at, kwargs, count in (("grid", {}, 100), ("trajectory", {"samples": 24}, 24)):
        report = analyze(s, at=at, drake=False, chains=["closed", "open"], **kwargs)
        for chain in ("closed", "open"):
            summary = report["summary"][chain]
            assert summary["reachable"] == count
            assert summary["certified"] == 0 and summary["certified_3n"] == 0
            assert summary["verdicts"] == {"asymptotically_stable": count}
        for r in report["results"]:
            if r["chain"] == "closed":
                assert abs(r["lyapunov_3n"]["lambda_p"]) < 1e-9 * r["residuals"]["scale"]


def test_zero_object_gains_leave_the_closed_chain_marginal():
    """The arm-arm decoupling cancels the arm gains on the manifold (see
    test_choi_controller): without object-column gains nothing restores the
    object. Drake's slow modes (compliant welds, settled) stay within 0.01 1/s
    of zero."""
    s = load_scenario(name="choi_closed", text=MARGINAL)
    r = Analyzer(s).analyze_pose(s.object.initial_pose, True, drake=True)
    assert r["verdict"] == "marginally_stable"
    assert r["verdict_drake"] == "marginally_stable"
    assert np.abs(r["eigenvalues_analytic"]).max() < 1e-4
    assert np.abs(r["eigenvalues_drake"]["slow"]).max() < 0.01


def test_certified_implies_stable():
    """Wherever the Lyapunov condition certifies, both eigenvalue sets say
    stable. Sampled over gains (light ones certify the open chain) and poses;
    at least one certified case must occur for the test to mean anything."""
    certified = 0
    gain_sets = [
        ("{controller: {choi: {arm_damping: [0.03, 0.03, 0.03], arm_stiffness: [0.02, 0.02, 0.02]}}}", False),
        ("{controller: {choi: {arm_damping: [0.03, 0.03, 0.03], arm_stiffness: [0.05, 0.05, 0.05]}}}", False),
        ("{controller: {choi: {arm_damping: [0.1, 0.1, 0.1], arm_stiffness: [0.05, 0.05, 0.05]}}}", False),
        ("{}", False),
        ("{}", True),
        ("{controller: {choi: {object_damping: [10, 10, 0.1], object_stiffness: [5, 5, 0.05]}}}", True),
        (UNSTABLE, True),
    ]
    for text, closed in gain_sets:
        s = load_scenario(name="choi_closed", text=text)
        analyzer = Analyzer(s)
        poses = [circle_pose(s, phi) for phi in (0.0, 0.5 * math.pi, 1.5 * math.pi)]
        for r in analyzer.analytic_batch(poses, closed):
            if not r["lyapunov"]["certified"]:
                continue
            certified += 1
            assert r["verdict"] == "asymptotically_stable"
            assert analyzer.add_drake(r)["verdict_drake"] == "asymptotically_stable"
    assert certified >= 2


def test_batch_equals_one_pose_at_a_time():
    """The grid in one pass gives what each pose alone gives, to rounding."""
    s = load_scenario(name="choi_closed", text="{controller: {choi: {decoupling: arm_object}}}")
    a = Analyzer(s)
    _, _, poses = grid_poses(s, (4, 3), (0.3, 0.3))  # wide enough that some are out of reach
    batch = a.analytic_batch(poses, True)
    assert 0 < sum(r["reachable"] for r in batch) < len(poses)
    for pose, r in zip(poses, batch):
        (alone,) = a.analytic_batch([pose], True)
        assert alone["reachable"] == r["reachable"]
        if not r["reachable"]:
            assert "out of reach" in r["why"] or "singular" in r["why"]
            continue
        for key in ("K_r", "D_r", "eigenvalues_analytic"):
            np.testing.assert_allclose(r[key], alone[key], rtol=1e-12, atol=1e-12)
        assert r["lyapunov"] == pytest.approx(alone["lyapunov"], rel=1e-12)
        assert r["verdict"] == alone["verdict"]


def test_batched_configurations_are_the_pose_by_pose_ones():
    """The grid's configurations in one pass of numpy per arm
    (``choi_configurations_batched``, what ``analytic_batch`` uses) are the
    pose-by-pose solve's to rounding (measured: below 2e-15 rad), with the
    same refusals and the same messages, on a grid wide enough that some
    poses are out of reach and at perturbed poses past limits and
    singularities."""
    s = load_scenario(name="choi_closed")
    a = Analyzer(s)
    _, _, grid = grid_poses(s, (6, 5), (0.3, 0.3))
    rng = np.random.default_rng(3)
    perturbed = np.asarray(s.object.initial_pose) + rng.normal(size=(200, 3)) * [0.1, 0.1, 1.5]
    for poses in (np.asarray(grid).reshape(-1, 3), perturbed):
        X, errors = choi_configurations(s, a.layout, poses)
        Xb, errors_b = choi_configurations_batched(s, a.layout, poses)
        refused = [e is not None for e in errors]
        assert 0 < sum(refused) < len(poses)
        assert [e is not None for e in errors_b] == refused
        assert [str(e) for e in errors_b] == [str(e) for e in errors]
        np.testing.assert_array_equal(np.isnan(Xb), np.isnan(X))
        np.testing.assert_allclose(Xb, X, rtol=0, atol=1e-13)


def test_grid_of_100_poses():
    # Its speed is the bench's (coop bench, benchmarks/stability_grid.py), not a test's.
    s = load_scenario(name="choi_closed")
    report = analyze(s, at="grid", grid=(10, 10), extent=(0.04, 0.04))
    results = report["results"]
    assert len(results) == 100
    reachable = [r for r in results if r["reachable"]]
    assert len(reachable) >= 90
    assert all(r["verdict"] == "asymptotically_stable" for r in reachable)
    g = report["grid"]["closed"]
    assert np.array(g["max_real_part"], dtype=object).shape == (10, 10)
    assert np.array(g["certified"], dtype=object).shape == (10, 10)
    # The arm Jacobians change over the grid and so does M_eff: the slowest
    # mode's rate is not one number (README: -3.75 to -1.29 1/s).
    lo, hi = report["summary"]["closed"]["max_real_part_range"]
    assert lo == pytest.approx(-3.75, abs=0.01) and hi == pytest.approx(-1.29, abs=0.01)


def test_report_files(tmp_path):
    s = load_scenario(name="choi_mode_switch")
    report = analyze(s, at="pose")
    assert report["chains"] == ["open", "closed"]
    out = write_report(report, tmp_path / "st")
    data = json.loads((out / "stability.json").read_text())
    assert (out / "stability.png").stat().st_size > 10_000
    for r in data["results"]:
        assert {"residuals", "eigenvalues_analytic", "eigenvalues_drake", "lyapunov", "verdict",
                "max_real_part", "max_relative_residual", "max_absolute_residual", "mode_labels"} <= set(r)
        assert r["max_absolute_residual"] == pytest.approx(r["max_relative_residual"] * r["residuals"]["scale"])
        assert {"lambda_d", "lambda_p", "lambda_3", "lambda_2", "Lambda_2", "certified"} <= set(r["lyapunov"])
        assert len(r["eigenvalues_drake"]["fast"]) + len(r["eigenvalues_drake"]["slow"]) == (
            18 if r["chain"] == "closed" else 12)
    assert data["pose_names"] == ["x", "z", "theta"]
    assert "resid  abs.res" in table(report).splitlines()[0]


def _coop(*args):
    return subprocess.run([sys.executable, "-m", "coopmanip.diagrams.cli.main", *args], cwd=ROOT, check=False,
                          capture_output=True, text=True, timeout=120)


@pytest.mark.slow
def test_cli(tmp_path):
    out = tmp_path / "st"
    p = _coop("stability", "--scenario", "choi_closed", "--trajectory", "3", "--out", str(out))
    assert p.returncode == 0, p.stderr
    assert "asymptotically_stable" in p.stdout
    data = json.loads((out / "stability.json").read_text())
    assert data["at"] == "trajectory" and len(data["results"]) == 3
    # The scenario it analysed, resolved, and what ran it.
    assert scenario_data(load_scenario(filename=out / "scenario.yaml")) == scenario_data(
        load_scenario(name="choi_closed"))
    assert "stability" in json.loads((out / "provenance.json").read_text())["argv"]
    p = _coop("stability", "--scenario", "choi_closed", "--pose", "0.5", "0.5", "0", "--out", str(tmp_path / "bad"))
    assert p.returncode == 2 and "out of reach" in p.stderr
    assert not (tmp_path / "bad").exists()
    p = _coop("stability", "--scenario", "kawasaki_experiment", "--out", str(tmp_path / "bad"))
    assert p.returncode == 2 and "controller.type" in p.stderr


PERTURBATION = [0.004, -0.003, 0.05]


@pytest.mark.slow
def test_simulation_agrees_with_the_verdict():
    """Item 5: from a perturbed start (object 5 mm and 0.05 rad off, arms by
    inverse kinematics) the error decays where the verdict is stable and
    does not where it is marginal or unstable."""
    stable = simulate_perturbed(load_scenario(name="choi_closed"), PERTURBATION, duration=1.2)
    assert stable["ratio"] < 0.1 and stable["max_grasp_violation_m"] < 2e-4
    marginal = simulate_perturbed(load_scenario(name="choi_closed", text=MARGINAL), PERTURBATION,
                                  duration=0.6)
    assert marginal["ratio"] > 0.5
    unstable = simulate_perturbed(load_scenario(name="choi_closed", text=UNSTABLE), PERTURBATION,
                                  duration=0.6)
    # The analysis gives a real eigenvalue of +1.13 1/s at the start pose.
    assert unstable["ratio"] > 1.2


@pytest.mark.slow
def test_mode_switch_run():
    """Item 4, shortened: free arms to the grasp with the block in its fixture,
    grasp, carry to the goal."""
    s = load_scenario(name="choi_mode_switch", text=(
        "{duration: 2.3, controller: {choi: {schedule: {approach_time: 0.6, grasp_time: 1.0, "
        "carry_start: 1.1, carry_time: 0.8}}}}"))
    log, summary, _ = run(s)
    t = log["time"]
    r_o = log["object.state_estimated"][:, :3]
    assert np.abs(r_o[t < 1.0] - r_o[0]).max() == 0.0  # the fixture held it
    assert summary["open_chain_final_joint_error_rad"] < 5e-3
    assert summary["closed_chain_max_grasp_violation_m"] < 3e-4
    # The welds are off before the grasp: the generic angle entries say nothing.
    assert summary["max_grasp_angle_violation_rad"] is None
    assert summary["max_grasp_violation_m"] == summary["closed_chain_max_grasp_violation_m"]
    assert summary["final_goal_error_m"] < 1e-3
    assert summary["final_goal_angle_error_rad"] < 0.02
    assert np.linalg.norm(r_o[-1, :2] - r_o[0, :2]) > 0.02  # it was carried
