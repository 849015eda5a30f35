"""A controller of your own, with its own YAML section, run through the library's ``simulate()``.

Each arm gets a joint PD about its start configuration with gravity
compensation from Drake's model of the arm alone, plus its share of the
block's weight pushed through the grasp (K 17 with F_o^d = g_o):

    tau_i = -tau_g,i(q_i) + J_i^T F_i^d + K_p (q_i(0) - q_i) - K_d q_i'

The controller is one ``Controller`` object
(``coopmanip.diagrams.controllers.base``: add your systems between the
station's ports, optionally metrics and figures) registered under a name
with ``coopmanip.diagrams.controllers.registry.register``. Its
``config_type``, a dataclass, is its section of the scenario: here
``controller.joint_pd: {stiffness: 20, damping: 1}``, read from YAML and
checked as the shipped controllers' sections are (an unknown key by its
dotted path with the nearest name, a wrong type by what was expected, a bad
value by its ``validate``), and read in code as
``scenario.controller.joint_pd``. A scenario selects it by
``controller.type``; ``simulate()`` builds, runs and writes the results
(``summary.json``, ``log.npz``, ``recording.html``, and the resolved
``scenario.yaml`` with this section) as for the shipped ones.

    python examples/custom_controller.py --scenario-text "{controller: {joint_pd: {stiffness: 40}}}"
"""

import argparse
import dataclasses as dc
from pathlib import Path

import numpy as np
from pydrake.common.value import AbstractValue
from pydrake.systems.framework import BasicVector, LeafSystem, ValueProducer

from coopmanip.diagrams.config.checks import finite_nonnegative, finite_positive
from coopmanip.diagrams.config.errors import ScenarioError
from coopmanip.diagrams.controllers.base import Controller
from coopmanip.diagrams.controllers.hold import static_wrench_distribution
from coopmanip.diagrams.controllers.registry import register
from coopmanip.diagrams.run.scenarios import load_scenario
from coopmanip.diagrams.run.simulate import simulate

# The name the scenario selects the controller by, and its section's.
NAME = "joint_pd"


class JointPDWithGravity(LeafSystem):
    """tau = -tau_g(q) + J^T F_d + K_p (q_0 - q) - K_d q' for one arm.

    .. pydrake_system::

        name: JointPDWithGravity
        input_ports:
        - estimated_state
        output_ports:
        - actuation
    """

    def __init__(self, *, plant, kinematics, q0, wrench_desired, stiffness, damping):
        super().__init__()
        self._plant, self._kinematics = plant, kinematics
        self._q0 = np.asarray(q0, dtype=float).copy()
        self._F_d = np.asarray(wrench_desired, dtype=float).copy()
        self._kp, self._kd = float(stiffness), float(damping)
        n = plant.num_positions()
        self._n = n
        self._state = self.DeclareVectorInputPort("estimated_state", 2 * n)
        # The arm model's context lives in a cache entry that depends on the
        # state input only (as Drake's InverseDynamics), not in a member.
        self._plant_context = self.DeclareCacheEntry(
            "plant_context_cache",
            ValueProducer(allocate=AbstractValue.Make(plant.CreateDefaultContext()).Clone,
                          calc=self._calc_plant_context),
            {self._state.ticket()},
        )
        self.DeclareVectorOutputPort("actuation", BasicVector(n), self._calc_actuation,
                                     prerequisites_of_calc={self._plant_context.ticket()})

    def _calc_plant_context(self, context, value):
        self._plant.SetPositionsAndVelocities(value.get_mutable_value(), self._state.Eval(context))

    def _calc_actuation(self, context, output):
        plant_context = self._plant_context.Eval(context)
        q, v = np.split(self._state.Eval(context), 2)
        tau_g = self._plant.CalcGravityGeneralizedForces(plant_context)
        J = self._kinematics.jacobian(q)
        output.SetFromVector(-tau_g + J.T @ self._F_d + self._kp * (self._q0 - q) - self._kd * v)


@dc.dataclass
class JointPDConfig:
    """The section ``controller.joint_pd``: every field has a default."""

    # Joint stiffness K_p (N m/rad), every joint, about the start configuration.
    stiffness: float = 20.0
    # Joint damping K_d (N m s/rad), every joint.
    damping: float = 1.0


class JointPD(Controller):
    """The registry object: one JointPDWithGravity per arm, gains from its section."""

    config_type = JointPDConfig

    def validate(self, scenario, config):
        field = f"controller.{scenario.controller.type}"
        finite_positive(f"{field}.stiffness", config.stiffness)
        finite_nonnegative(f"{field}.damping", config.damping)

    def label(self, scenario):
        gains = self.config(scenario)
        return f"joint_pd/kp={gains.stiffness:g}/kd={gains.damping:g}"

    def add_systems(self, builder, scenario, station, model):
        gains = self.config(scenario)
        gravity = -model.plant.gravity_field().gravity_vector()[2]
        F_d = static_wrench_distribution(scenario, gravity)
        added = {}
        for i, arm in enumerate(scenario.arms):
            controller = builder.AddNamedSystem(f"{arm.name}.controller", JointPDWithGravity(
                plant=model.arm_kinds[arm.name].plant, kinematics=model.arm_kinematics[arm.name],
                q0=model.initial_positions[arm.name], wrench_desired=F_d[i],
                stiffness=gains.stiffness, damping=gains.damping))
            builder.Connect(station.GetOutputPort(f"{arm.name}.state_estimated"),
                            controller.GetInputPort("estimated_state"))
            builder.Connect(controller.GetOutputPort("actuation"), station.GetInputPort(f"{arm.name}.actuation"))
            added[f"{arm.name}.controller"] = controller
        return added

    def metrics(self, scenario, built, log):
        torques = np.hstack([log[f"{arm}.actuation"] for arm in scenario.arm_names()])
        return {"max_joint_torque_Nm": float(np.abs(torques).max())}


def main():
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--duration", type=float, default=3.0, help="simulated time (s)")
    parser.add_argument("--out", type=Path, default=Path("out/custom_controller"), help="results folder")
    parser.add_argument("--scenario-text", default="", metavar="YAML",
                        help="YAML applied on top, e.g. '{controller: {joint_pd: {stiffness: 40}}}'")
    args = parser.parse_args()

    register(NAME, JointPD())
    # The run, and the controller's gains in its own section.
    run = (f"{{name: joint_pd_hold, duration: {args.duration!r}, trajectory: {{type: hold}}, "
           f"controller: {{type: {NAME}, {NAME}: {{stiffness: 20.0, damping: 1.0}}}}}}")
    try:
        scenario = load_scenario(name="kawasaki_experiment", text=[run, args.scenario_text])
    except ScenarioError as e:
        parser.exit(2, f"custom_controller: error: {e}\n")
    summary = simulate(scenario, out_dir=args.out, progress=None)
    print(f"controller: {summary['controller']}; results in {args.out}")
    print(f"max grasp violation (m): {summary['max_grasp_violation_m']:.3e}")
    print(f"object drift from start (m): {summary['object_max_distance_from_start_m']:.3e}")
    print(f"max joint torque (N m): {summary['max_joint_torque_Nm']:.4f}")


if __name__ == "__main__":
    main()
