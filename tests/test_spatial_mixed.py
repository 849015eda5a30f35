"""Arms as data, proved by scenarios that are YAML only (issue 17): different arm models of
example-robot-data in one station.

- ``spatial_mixed_kawasaki``: a UR10 and a UR3 carry the 2 kg box around the spatial reference
  path under Kawasaki et al. (adaptive_object), each arm's controller with its own arm's model
  only. The wiring and the path check are quick; the 12 s run is slow: tracking falls
  revolution by revolution, the mass estimate ends within 5 %, the grasp holds to micrometres.
- ``spatial_mixed_hold``: a UR10, a UR3 and a UR5 hold the box with the hold controller: the
  grasp holds, the box stays, the three wrist wrenches sum to its weight.
"""

import itertools

import numpy as np
import pytest
from test_decentralization import OBJECT_STATE, foreign_reads, station_reads

from coopmanip.diagrams.controllers.kawasaki.wiring import check_desired_path
from coopmanip.diagrams.run.build import MakeCooperativeDiagram
from coopmanip.diagrams.run.scenarios import load_scenario
from coopmanip.diagrams.run.simulate import run
from coopmanip.diagrams.station.desired_motion import make_reference, sample_times
from coopmanip.systems.arms.pinocchio_regressor import PinocchioArmRegressor
from coopmanip.systems.common.task_space import SPATIAL

KAWASAKI = "spatial_mixed_kawasaki"
HOLD = "spatial_mixed_hold"
ROBOTS = "package://example-robot-data/robots/ur_description/urdf/"
G = 9.81


@pytest.fixture(scope="module")
def built():
    scenario = load_scenario(name=KAWASAKI)
    return scenario, MakeCooperativeDiagram(scenario)


def test_each_arm_is_its_own_model_and_its_controller_knows_only_that(built):
    """arm_a is the UR10, arm_b the UR3: each controller holds its own arm
    kind's kinematics and Pinocchio regressor (different parameters: the UR10
    is 4.3 times the UR3's mass), and reads only its own arm's ports."""
    scenario, diagram = built
    model = diagram.model
    assert [a.model for a in scenario.arms] == [ROBOTS + "ur10_robot.urdf", ROBOTS + "ur3_robot.urdf"]
    sigmas = {}
    for arm in scenario.arms:
        kind = model.arm_kinds[arm.name]
        controller = diagram.controllers[f"{arm.name}.controller"]
        assert kind.model.url == arm.model
        assert controller.regressor() is kind.regressor
        assert isinstance(kind.regressor, PinocchioArmRegressor)
        assert kind.kinematics is model.arm_kinematics[arm.name]
        sigmas[arm.name] = kind.regressor.true_parameters()
        reads = station_reads(diagram.diagram, controller)
        assert set(reads["estimated_state"]) == {f"{arm.name}.state_estimated"}
        assert set(reads["wrench_measured"]) == {f"{arm.name}.wrench_measured"}
        assert set(reads["object.estimated_state"]) == {OBJECT_STATE}
    assert foreign_reads(diagram.diagram, scenario.arm_names()) == []
    masses = {name: kind.plant.CalcTotalMass(kind.plant.CreateDefaultContext())
              for name, kind in model.arm_kinds.items()}
    assert masses["arm_a"] / masses["arm_b"] == pytest.approx((4.0 + 7.778 + 12.93 + 3.87 + 1.96 * 2 + 0.202)
                                                              / (2.0 + 2.0 + 3.42 + 1.26 + 0.8 * 2 + 0.35), rel=1e-12)
    assert not np.allclose(sigmas["arm_a"], sigmas["arm_b"])


def test_the_bases_keep_both_arms_conditioned_and_inside_their_limits_along_the_path(built):
    """The path check passes; along it (every 10 ms, the check's own samples)
    the least singular value of J stays at or above 0.33 (UR10) and 0.12
    (UR3), and every joint at least 1 rad inside its limits (measured 0.33,
    0.12 and 1.2, 1.1 rad: tolerances of a few percent)."""
    scenario, diagram = built
    model = diagram.model
    check_desired_path(scenario, model)
    reference = make_reference(scenario)
    q = dict(model.initial_positions)
    least_sigma = {name: np.inf for name in q}
    margin = dict(least_sigma)
    for t in sample_times(scenario, 0.01):
        X_WO = SPATIAL.world_pose(reference(float(t))[0])
        for name, kind in model.arm_kinds.items():
            q[name] = kind.solve(X_WO @ model.grasp_frames[name], guess=q[name])
            least_sigma[name] = min(least_sigma[name], np.linalg.svd(kind.kinematics.jacobian(q[name]),
                                                                     compute_uv=False)[-1])
            lower, upper = kind.position_limits
            margin[name] = min(margin[name], np.min(np.minimum(q[name] - lower, upper - q[name])))
    assert least_sigma["arm_a"] > 0.32 and least_sigma["arm_b"] > 0.115, least_sigma
    assert min(margin.values()) > 1.0, margin


def test_three_different_arms_hold_the_box():
    """1 s of the hold: the SAP welds hold to micrometres (measured 1.1 um
    for the UR10, 0.7 the UR3, 0.08 the UR5), the box stays within
    micrometres of its start (0.66 um), and the three wrist wrenches (force
    first, each at its grasp point) sum to the box's weight with no moment
    about its centre, W F = m g e_z, to 1e-5 of the weight (the welds'
    residue, measured 2e-7); each carries its third (the grasp matrix's
    share: 6.54 N up, to 1e-4, measured 2e-5)."""
    scenario = load_scenario(name=HOLD, text="{duration: 1.0, visualization: {record: false}}")
    assert len({a.model for a in scenario.arms}) == 3
    log, summary, _ = run(scenario)
    assert summary["complete"]
    assert summary["max_grasp_violation_m"] < 2e-6
    assert summary["object_max_distance_from_start_m"] < 2e-6
    weight = scenario.object.mass * G
    total = np.zeros(6)
    for arm in scenario.arms:
        F = log[f"{arm.name}.wrench_measured"][-1]
        assert F[2] == pytest.approx(weight / 3, rel=1e-4)
        p = np.asarray(arm.grasp.position)  # the box is unturned: object frame = world axes
        total += np.concatenate([F[:3], F[3:] + np.cross(p, F[:3])])
    np.testing.assert_allclose(total, [0, 0, weight, 0, 0, 0], rtol=0, atol=1e-5 * weight)


@pytest.mark.slow
def test_a_ur10_and_a_ur3_carry_the_box_around_the_spatial_path():
    """The whole 12 s: tracking RMS per revolution falls (measured 0.951,
    0.229, 0.050 mm: each under 0.3 of the one before, the ratios 0.24 and
    0.22; the last under 0.1 mm), the mass estimate ends within 5 %
    (measured 1.992 kg), the grasp holds to micrometres (measured 1.7 um
    against the 5 um asserted), the orientation error stays at tens of
    microradians (measured 34 urad; 0.1 mrad asserted)."""
    scenario = load_scenario(name=KAWASAKI, text="{visualization: {record: false}}")
    _log, summary, _ = run(scenario)
    errors = summary["object_position_error_rms_per_cycle_m"]
    assert len(errors) == 3 and summary["complete"]
    assert all(b < 0.3 * a for a, b in itertools.pairwise(errors)), errors
    assert errors[-1] < 0.1e-3
    assert summary["object_mass_estimate_kg"] == pytest.approx(scenario.object.mass, rel=0.05)
    assert summary["max_grasp_violation_m"] < 5e-6
    assert max(summary["object_orientation_error_rms_per_cycle_rad"]) < 1e-4
    V = summary["lyapunov"]
    assert V["V_end"] < 0.01 * V["V_start"]
