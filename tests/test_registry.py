"""The controller registry (diagrams/controllers/registry.py): a controller defined in
this file alone, registered under a name, runs through ``simulate()`` as the
shipped ones do and holds the block.

The controller: per arm, Drake's PidController (a joint PD about the start
configuration, from a ConstantVectorSource) plus Drake's InverseDynamics in
gravity-compensation mode on a model of the arm alone:
tau = -tau_g(q) + K_p (q_0 - q) - K_d q'. Nothing carries the block's weight
but the joint springs, so the block settles where the chain's stiffness
balances it: delta r_o = K_o^-1 (0, -m g, 0), with K_o = sum_i G_i^T K_p
J_i^-T J_i^-1 G_i (G_i maps the object's displacement to arm i's wrist).
"""

import json

import numpy as np
import pytest
from pydrake.systems.controllers import InverseDynamics, PidController
from pydrake.systems.primitives import Adder, ConstantVectorSource

from coopmanip.diagrams.config.errors import ScenarioError
from coopmanip.diagrams.controllers.base import Controller
from coopmanip.diagrams.controllers.registry import CONTROLLERS, controller_for, register, unregister
from coopmanip.diagrams.run.scenarios import load_scenario
from coopmanip.diagrams.run.simulate import simulate
from coopmanip.diagrams.station.station import MakeArmPlant, MakeStation
from coopmanip.systems.common.grasp import rotate_planar

KP, KD = 50.0, 1.0
DURATION = 0.2


class JointPD(Controller):
    """Joint PD about the start configuration with gravity compensation."""

    def __init__(self):
        # InverseDynamics keeps a reference to its plant, not the plant:
        # the arm models live as long as the controller object.
        self._arm_plants = []

    def label(self, scenario):
        return f"joint_pd/kp={KP:g}"

    def add_systems(self, builder, scenario, station, model):
        added = {}
        for arm in scenario.arms:
            name = arm.name
            q0 = model.initial_positions[name]
            n = len(q0)
            target = builder.AddNamedSystem(f"{name}.start", ConstantVectorSource(np.r_[q0, np.zeros(n)]))
            pd = builder.AddNamedSystem(f"{name}.pd", PidController(np.full(n, KP), np.zeros(n), np.full(n, KD)))
            self._arm_plants.append(MakeArmPlant(arm))
            gravity = builder.AddNamedSystem(
                f"{name}.gravity", InverseDynamics(self._arm_plants[-1],
                                                   InverseDynamics.InverseDynamicsMode.kGravityCompensation))
            total = builder.AddNamedSystem(f"{name}.controller", Adder(2, n))
            state = station.GetOutputPort(f"{name}.state_estimated")
            builder.Connect(state, pd.get_input_port_estimated_state())
            builder.Connect(target.get_output_port(), pd.get_input_port_desired_state())
            builder.Connect(state, gravity.get_input_port_estimated_state())
            builder.Connect(pd.get_output_port_control(), total.get_input_port(0))
            builder.Connect(gravity.get_output_port_generalized_force(), total.get_input_port(1))
            builder.Connect(total.get_output_port(), station.GetInputPort(f"{name}.actuation"))
            added[f"{name}.controller"] = total
            added[f"{name}.pd"] = pd
        return added

    def metrics(self, scenario, built, log):
        return {"max_joint_torque_Nm": float(np.abs(np.hstack(
            [log[f"{arm}.controller.sum"] for arm in scenario.arm_names()])).max())}

    def figures(self, scenario, built, log):
        def write(path):
            path.write_text(f"{len(log['time'])} samples\n")
        return {"joint_pd.txt": write}


def built_model(scenario):
    return MakeStation(scenario)[1]


def static_sag(scenario, model):
    """delta r_o = K_o^-1 (0, -m g, 0): the object's displacement where the
    arms' joint springs K_p carry its weight (small displacements about the
    start, rigid grasp)."""
    theta = scenario.object.initial_pose[2]
    K_o = np.zeros((3, 3))
    for arm in scenario.arms:
        J_inv = np.linalg.inv(model.arm_kinematics[arm.name].jacobian(model.initial_positions[arm.name]))
        # d/dtheta of the grasp point's offset R(theta) p_oc, by central
        # difference (rotate_planar is exact to rounding).
        h = 1e-7
        d = (rotate_planar(theta + h, arm.grasp.position) - rotate_planar(theta - h, arm.grasp.position)) / (2 * h)
        G = np.array([[1.0, 0.0, d[0]], [0.0, 1.0, d[1]], [0.0, 0.0, 1.0]])
        K_o += G.T @ (KP * J_inv.T @ J_inv) @ G
    g = -model.plant.gravity_field().gravity_vector()[2]
    return np.linalg.solve(K_o, [0.0, -scenario.object.mass * g, 0.0])


@pytest.fixture
def joint_pd():
    register("joint_pd", JointPD())
    yield CONTROLLERS["joint_pd"]
    unregister("joint_pd")


def test_a_controller_registered_from_outside_holds_the_block(tmp_path, joint_pd):
    scenario = load_scenario(text=f"{{name: joint_pd_hold, duration: {DURATION}, controller: {{type: joint_pd}}, "
                                  "trajectory: {type: hold}, visualization: {record: false}}")
    assert controller_for(scenario) is joint_pd
    out = tmp_path / "run"
    summary = simulate(scenario, out_dir=out, progress=None)
    assert summary["complete"] is True
    assert summary["controller"] == "joint_pd/kp=50"
    # The grasp holds as under the shipped hold controller (welds to
    # micrometres).
    assert summary["max_grasp_violation_m"] < 10e-6
    # The block settles (by 0.15 s, after an 8 % overshoot) where the joint
    # springs carry its weight: measured (-6.24 um, -23.39 um, -42.3 urad)
    # against the stiffness model's (-6.27, -22.64, -42.0); the 3 % more
    # sag is the SAP weld's own compliance in series with the springs.
    with np.load(out / "log.npz") as log:
        t = log["time"]
        r_o = log["object.state_estimated"][:, :3]
        tau = log["arm_a.controller.sum"]
    drift = r_o[-1] - r_o[0]
    assert drift == pytest.approx(static_sag(scenario, built_model(scenario)), rel=0.05)
    assert np.linalg.norm(r_o[t > 0.15, :2] - r_o[-1, :2], axis=1).max() < 0.05 * np.linalg.norm(drift[:2])
    assert summary["object_max_distance_from_start_m"] < 1.2 * np.linalg.norm(drift[:2])
    # The torque is mostly the gravity compensation, bounded by it plus the
    # PD's share of the weight (arm_b's joint 2 holds about 0.33 N m).
    assert 0.05 < summary["max_joint_torque_Nm"] < 1.0
    assert np.all(np.isfinite(tau))
    # The controller's own metric and figure are in the results.
    assert json.loads((out / "summary.json").read_text())["max_joint_torque_Nm"] == summary["max_joint_torque_Nm"]
    assert (out / "joint_pd.txt").read_text().split()[0] == str(len(r_o))


def test_unregistered_it_is_refused_by_name():
    register("joint_pd", JointPD())
    unregister("joint_pd")
    scenario = load_scenario(text="{controller: {type: joint_pd}}")
    with pytest.raises(ScenarioError, match="controller.type.*joint_pd.*is not a controller"):
        controller_for(scenario)


def test_a_controller_name_must_be_an_identifier():
    with pytest.raises(ValueError, match="identifier"):
        register("joint pd", JointPD())
    assert "joint pd" not in CONTROLLERS
