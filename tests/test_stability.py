"""Stability analysis of Choi's scheme against Drake and against simulation."""

import json
import math
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pytest

from coopmanip.diagrams.choi import choi_configuration
from coopmanip.diagrams.scenario import load_scenario
from coopmanip.diagrams.simulate import run
from coopmanip.diagrams.stability import (
    Analyzer,
    analyze,
    lyapunov_condition,
    simulate_perturbed,
    verdict_of,
    write_report,
)
from coopmanip.systems import closed_chain as cc
from coopmanip.systems.choi_controller import control

ROOT = Path(__file__).resolve().parents[1]
UNSTABLE = "{controller: {object_stiffness: [-100.0, 500.0, 5.0]}}"
MARGINAL = "{controller: {object_stiffness: [0, 0, 0], object_damping: [0, 0, 0]}}"


def circle_pose(scenario, phi):
    r0 = np.asarray(scenario.object.initial_pose)
    return r0 + 0.015 * np.array([math.cos(phi) - 1, math.sin(phi), 0.0])


def test_lyapunov_condition_by_hand():
    """SPEC §5: Lambda_2 = lambda_d min(lambda_p, 1) / (2 lambda_3)."""
    K = np.array([[4.0, 0.1], [0.0, 9.0]])
    D = np.array([[3.0, 0.0], [0.05, 5.0]])
    ly = lyapunov_condition(K, D)
    assert ly["lambda_d"] == 3.0 and ly["lambda_p"] == 4.0 and ly["lambda_3"] == 5.0
    assert ly["lambda_2"] == pytest.approx(0.1)
    assert ly["Lambda_2"] == pytest.approx(3.0 * 1.0 / 10.0)
    assert ly["certified"]
    assert not lyapunov_condition(np.array([[4.0, 0.5], [0.0, 9.0]]), D)["certified"]
    assert not lyapunov_condition(-K, D)["certified"]
    assert verdict_of([-1 + 2j, -1 - 2j])[0] == "asymptotically_stable"
    assert verdict_of([-1, 0.0 + 1j, 0.0 - 1j])[0] == "marginally_stable"
    assert verdict_of([-1, 0.02])[0] == "unstable"
    assert verdict_of([-1, 0.005])[0] == "marginally_stable"


def test_analytic_linearization_is_that_of_the_rigid_loop():
    """(b) against central differences of the full nonlinear rigid loop
    x'' = P (u(x, x') - C) - R x' along the manifold (x from the object pose
    by inverse kinematics, x' = N z')."""
    s = load_scenario(name="choi_closed", text="{controller: {object_stiffness: [300, 600, 3]}}")
    a = Analyzer(s)
    layout, plant, context = a.layout, a.chain.plant, a.context
    r0 = np.asarray(s.object.initial_pose)
    x_d = choi_configuration(s, layout, r0)

    def object_acceleration(z, zdot):
        x = choi_configuration(s, layout, r0 + z, check=False)
        cc.set_choi_state(plant, context, layout, x, cc.manifold_basis(layout, x) @ zdot)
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


CASES = [
    ("closed, start", "{}", 0.0, True),
    ("closed, circle 3/8", "{}", 0.75 * math.pi, True),
    ("closed, circle 7/8", "{}", 1.75 * math.pi, True),
    ("closed, unstable K_o", UNSTABLE, 0.0, True),
    ("closed, unstable K_o, circle 1/2", UNSTABLE, math.pi, True),
    ("open, start", "{}", 0.0, False),
]


@pytest.mark.parametrize("label,text,phi,closed", CASES, ids=[c[0] for c in CASES])
def test_drake_eigenvalues_agree_with_the_analysis(label, text, phi, closed):
    """Slow modes of Linearize (discrete SAP plant + controller, log(z)/h)
    within 1 % of the analytic ones, on both sides of the stability boundary
    (object stiffness along x of either sign); the weld modes fast and stable."""
    s = load_scenario(name="choi_closed", text=text)
    r = Analyzer(s).analyze_pose(circle_pose(s, phi), closed, drake=True)
    d = r["eigenvalues_drake"]
    assert d["max_relative_error"] < 0.01, d["relative_error"]
    assert r["verdict"] == r["verdict_drake"]
    assert d["linearize_vs_finite_difference"] < 1e-5
    assert d["separation"] > 10
    assert d["fast_max_real_part"] < 0
    expected = "unstable" if text == UNSTABLE else "asymptotically_stable"
    assert r["verdict"] == expected
    if not closed:
        assert d["fixture_coupling"] == 0.0 and len(d["slow"]) == 12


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
        ("{controller: {arm_damping: [0.03, 0.03, 0.03], arm_stiffness: [0.02, 0.02, 0.02]}}", False),
        ("{controller: {arm_damping: [0.03, 0.03, 0.03], arm_stiffness: [0.05, 0.05, 0.05]}}", False),
        ("{controller: {arm_damping: [0.1, 0.1, 0.1], arm_stiffness: [0.05, 0.05, 0.05]}}", False),
        ("{}", False),
        ("{}", True),
        ("{controller: {object_damping: [10, 10, 0.1], object_stiffness: [5, 5, 0.05]}}", True),
        (UNSTABLE, True),
    ]
    for text, closed in gain_sets:
        s = load_scenario(name="choi_closed", text=text)
        analyzer = Analyzer(s)
        for phi in (0.0, 0.5 * math.pi, 1.5 * math.pi):
            r = analyzer.analyze_pose(circle_pose(s, phi), closed, drake=False)
            if not r["lyapunov"]["certified"]:
                continue
            certified += 1
            assert r["verdict"] == "asymptotically_stable"
            lin = analyzer.analyze_pose(circle_pose(s, phi), closed, drake=True)
            assert lin["verdict_drake"] == "asymptotically_stable"
    assert certified >= 2


def test_grid_of_100_poses():
    s = load_scenario(name="choi_closed")
    start = time.perf_counter()
    report = analyze(s, at="grid", grid=(10, 10), extent=(0.04, 0.04))
    elapsed = time.perf_counter() - start
    assert elapsed < 20.0  # seconds (benchmarks/stability_grid.py times it)
    results = report["results"]
    assert len(results) == 100
    reachable = [r for r in results if r["reachable"]]
    assert len(reachable) >= 90
    assert all(r["verdict"] == "asymptotically_stable" for r in reachable)
    g = report["grid"]["closed"]
    assert np.array(g["max_real_part"], dtype=object).shape == (10, 10)
    assert np.array(g["certified"], dtype=object).shape == (10, 10)
    # The arm Jacobians change over the grid and so does M_eff: the slowest
    # mode's rate is not one number.
    lo, hi = report["summary"]["closed"]["max_real_part_range"]
    assert hi - lo > 0.1


def test_report_files(tmp_path):
    s = load_scenario(name="choi_mode_switch")
    report = analyze(s, at="pose")
    assert report["chains"] == ["open", "closed"]
    out = write_report(report, tmp_path / "st")
    data = json.loads((out / "stability.json").read_text())
    assert (out / "stability.png").stat().st_size > 10_000
    for r in data["results"]:
        assert {"residuals", "eigenvalues_analytic", "eigenvalues_drake", "lyapunov", "verdict",
                "max_real_part"} <= set(r)
        assert {"lambda_d", "lambda_p", "lambda_3", "lambda_2", "Lambda_2", "certified"} <= set(r["lyapunov"])
        assert len(r["eigenvalues_drake"]["fast"]) + len(r["eigenvalues_drake"]["slow"]) == (
            18 if r["chain"] == "closed" else 12)


def _coop(*args):
    return subprocess.run([sys.executable, "-m", "coopmanip.diagrams.cli", *args], cwd=ROOT, check=False,
                          capture_output=True, text=True, timeout=120)


def test_cli(tmp_path):
    out = tmp_path / "st"
    p = _coop("stability", "--scenario", "choi_closed", "--trajectory", "3", "--out", str(out))
    assert p.returncode == 0, p.stderr
    assert "asymptotically_stable" in p.stdout
    data = json.loads((out / "stability.json").read_text())
    assert data["at"] == "trajectory" and len(data["results"]) == 3
    p = _coop("stability", "--scenario", "choi_closed", "--pose", "0.5", "0.5", "0", "--out", str(tmp_path / "bad"))
    assert p.returncode == 2 and "out of reach" in p.stderr
    assert not (tmp_path / "bad").exists()
    p = _coop("stability", "--scenario", "kawasaki_experiment", "--out", str(tmp_path / "bad"))
    assert p.returncode == 2 and "controller.type" in p.stderr


PERTURBATION = [0.004, -0.003, 0.05]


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


def test_mode_switch_run():
    """Item 4, shortened: free arms to the grasp with the block in its fixture,
    grasp, carry to the goal."""
    s = load_scenario(name="choi_mode_switch", text=(
        "{duration: 2.3, controller: {schedule: {approach_time: 0.6, grasp_time: 1.0, "
        "carry_start: 1.1, carry_time: 0.8}}}"))
    log, summary, _ = run(s)
    t = log["time"]
    r_o = log["object.state_estimated"][:, :3]
    assert np.abs(r_o[t < 1.0] - r_o[0]).max() == 0.0  # the fixture held it
    assert summary["open_chain_final_joint_error_rad"] < 5e-3
    assert summary["closed_chain_max_grasp_violation_m"] < 3e-4
    assert summary["final_goal_error_m"] < 1e-3
    assert summary["final_goal_angle_error_rad"] < 0.02
    assert np.linalg.norm(r_o[-1, :2] - r_o[0, :2]) > 0.02  # it was carried
