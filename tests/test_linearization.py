"""Drake's linearization of Choi's loop (diagrams/analysis/linearization.py) against the
analysis, against Drake's own ``Linearize`` and against simulated settling."""

import math

import numpy as np
import pytest
from pydrake.systems.framework import InputPortSelection, OutputPortSelection
from pydrake.systems.primitives import Linearize

from coopmanip.diagrams.analysis import linearization as L
from coopmanip.diagrams.analysis.stability import Analyzer, trajectory_poses
from coopmanip.diagrams.run.scenarios import load_scenario

UNSTABLE = "{controller: {choi: {object_stiffness: [-100.0, 500.0, 5.0]}}}"
ARM_OBJECT = "{controller: {choi: {decoupling: arm_object}}}"


def circle_pose(scenario, phi):
    r0 = np.asarray(scenario.object.initial_pose)
    return r0 + 0.015 * np.array([math.cos(phi) - 1, math.sin(phi), 0.0])


@pytest.fixture(scope="module")
def analyzers():
    """One Analyzer (one linearization diagram) per scenario text, shared."""
    made = {}

    def get(text):
        if text not in made:
            made[text] = Analyzer(load_scenario(name="choi_closed", text=text))
        return made[text]

    return get


CASES = [
    ("closed, start", "{}", 0.0, True),
    ("closed, circle 3/8", "{}", 0.75 * math.pi, True),
    ("closed, circle 7/8", "{}", 1.75 * math.pi, True),
    ("closed, unstable K_o", UNSTABLE, 0.0, True),
    ("closed, unstable K_o, circle 1/2", UNSTABLE, math.pi, True),
    ("open, start", "{}", 0.0, False),
    ("closed, arm_object, start", ARM_OBJECT, 0.0, True),
    ("closed, arm_object, circle 1/4", ARM_OBJECT, 0.5 * math.pi, True),
    ("closed, arm_object, circle 5/8", ARM_OBJECT, 1.25 * math.pi, True),
]


@pytest.mark.parametrize("label,text,phi,closed", CASES, ids=[c[0] for c in CASES])
def test_drake_eigenvalues_agree_with_the_analysis(analyzers, label, text, phi, closed):
    """Slow modes of the discrete SAP plant + controller (log(z)/h) within
    1 % of the analytic ones (README: at most 0.29 % closed, 0.66 % open),
    on both sides of the stability boundary (object stiffness along x of
    either sign) and for both decouplings; the weld modes fast and stable;
    the AutoDiffXd Jacobian equal to central differences of the update."""
    a = analyzers(text)
    s = a.scenario
    r = a.analyze_pose(circle_pose(s, phi), closed, drake=True, finite_difference=True)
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
    if text == ARM_OBJECT:
        # C 12's blocks vanish; the object gains cancel instead and only arm
        # 2's diagonal gains remain (README: slowest mode -0.126 +- 1.29j).
        # Rounding: 1.1e-14 of the scale measured at the start pose (4e-15
        # before J and p came from one pass over the grasp frames).
        assert r["max_relative_residual"] < 1e-13
        if phi == 0.0:
            slowest = r["eigenvalues_analytic"][np.argmax(r["eigenvalues_analytic"].real)]
            assert slowest.real == pytest.approx(-0.126, abs=5e-4)
            assert abs(slowest.imag) == pytest.approx(1.29, abs=5e-3)


def test_results_as_before_the_diagram_was_reused():
    """The slow Drake modes at the start pose, to the 4 decimals printed
    before the linearization diagram was reused and settled to its fixed
    point (then: rebuilt per pose, simulated 0.2 s): -6.4841 +- 6.2172j,
    -4.2533 +- 5.6391j, -2.7776 +- 4.654j. The fixed point and the 0.2 s
    settling differ by up to 2e-5 1/s."""
    s = load_scenario(name="choi_closed")
    r = Analyzer(s).analyze_pose(s.object.initial_pose, True, drake=True)
    before = [-6.4841 - 6.2172j, -6.4841 + 6.2172j, -4.2533 - 5.6391j, -4.2533 + 5.6391j,
              -2.7776 - 4.654j, -2.7776 + 4.654j]
    slow = np.sort(r["eigenvalues_drake"]["slow"])
    np.testing.assert_allclose(slow.real, np.sort_complex(before).real, rtol=0, atol=1e-4)
    np.testing.assert_allclose(slow.imag, np.sort_complex(before).imag, rtol=0, atol=1e-4)


def test_reused_diagram_gives_what_linearize_gives(analyzers):
    """One diagram, its context moved from pose to pose and chain to chain:
    the update Jacobian of the AutoDiffXd copy equals Drake's ``Linearize``
    (which converts the diagram afresh) at every one, to the last bits."""
    a = analyzers("{}")
    lin = a.linearization
    s = a.scenario
    for phi, closed in ((0.0, False), (0.5 * math.pi, True), (0.5 * math.pi, False), (1.0 * math.pi, True)):
        x = np.asarray(a.analytic(circle_pose(s, phi), closed)["configuration"])
        A = L.linearize_at(lin, x, closed=closed)["A"]
        reference = Linearize(lin.diagram, lin.context, InputPortSelection.kNoInput,
                              OutputPortSelection.kNoOutput, equilibrium_check_tolerance=math.inf).A()
        np.testing.assert_allclose(A, reference, rtol=1e-14, atol=1e-14 * np.abs(reference).max())
        plant_context = lin.plant.GetMyContextFromRoot(lin.context)
        welds_on = [lin.plant.GetConstraintActiveStatus(plant_context, c)
                    for c in lin.model.weld_constraints.values()]
        assert welds_on == [closed, closed]
        assert lin.controller.is_closed(lin.controller.GetMyContextFromRoot(lin.context)) == closed


@pytest.mark.slow
def test_fixed_point_against_simulated_settling(analyzers):
    """The fixed point of the discrete update (a Newton step or two) is the
    limit of the earlier settling by simulation: after 0.2 s (as before) the
    slow modes agree to 1e-4 1/s, after 3 s to 2e-6 (measured: 2.5e-5 and
    6e-7; the slow modes of the loop itself, -2 to -9 1/s, take seconds to
    die out). The fixed point is one (residual below SETTLE_TOLERANCE),
    about a micrometre from alpha = 0 (the welds' deflection under the
    weights)."""
    a = analyzers("{}")
    lin = a.linearization
    r = a.analytic(circle_pose(a.scenario, 0.25 * math.pi), True)
    x = np.asarray(r["configuration"])
    fixed = L.linearize_at(lin, x, closed=True)
    settle = fixed["settle"]
    assert settle["residual"] < L.SETTLE_TOLERANCE and settle["iterations"] <= 3
    assert 1e-7 < settle["moved"] < 1e-4
    state = lin.context.get_discrete_state_vector().CopyToVector()
    assert np.abs(L.discrete_update(lin) - state).max() < 1e-8

    def slow_modes_after(duration):
        L.set_configuration(lin, x, closed=True)
        if duration > 0:
            L.settle_by_simulation(lin, duration)
        result = {"A": L.update_jacobian(lin)[0], "settle": None, "linearize_s": 0.0}
        return L.drake_eigenvalues(lin, result, r["eigenvalues_analytic"], closed=True)["slow"]

    slow = L.drake_eigenvalues(lin, fixed, r["eigenvalues_analytic"], closed=True)["slow"]
    np.testing.assert_allclose(slow_modes_after(0.2), slow, rtol=0, atol=1e-4)
    np.testing.assert_allclose(slow_modes_after(3.0), slow, rtol=0, atol=2e-6)
    # Linearized without settling, the loop differs by far more (the welds'
    # load-dependent stiffness): the settling is what makes the agreement.
    assert np.abs(slow_modes_after(0.0) - slow).max() > 1e-3


def test_trajectory_of_the_mode_switch_on_both_chains():
    """The carry of choi_mode_switch: one diagram for both chains and every
    pose, each agreeing with its analysis."""
    s = load_scenario(name="choi_mode_switch")
    a = Analyzer(s)
    for closed in (False, True):
        for r in a.analyze_poses(trajectory_poses(s, 3), closed, drake=True):
            assert r["eigenvalues_drake"]["max_relative_error"] < 0.01
            assert r["verdict_drake"] == r["verdict"] == "asymptotically_stable"
