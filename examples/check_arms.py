"""Checks the arms of a scenario before running it (docs/adding_an_arm.md).

    python examples/check_arms.py --scenario-file my_scenario.yaml

For every arm of the scenario, what its arm kind derived from the model file
(systems/arms/arm_kind.py), and how that compares with Drake's own plant of
the same file:

- the model: its file, the base link, the chain of joints to the tool frame
  with their limits and effort limits, the joints welded, the mass;
- the dynamics: Pinocchio's mass matrix and gravity against Drake's at random
  states, and the regressor times the true parameters against Drake's inverse
  dynamics (both should be round-off, below 1e-12 relative);
- the start: the joint angles the inverse kinematics found for the grasp at
  the object's initial pose, the smallest singular value and condition
  number of J there, the least joint margin;
- the desired path: every 10 ms, the grasp frame's inverse kinematics with
  the start's checks (the Kawasaki path check), with the least singular value
  and joint margin met along it.

Bad input exits 2 with one line naming the field, as ``coop simulate`` does.
"""

import argparse
import sys

import numpy as np
import pinocchio
from pydrake.multibody.tree import MultibodyForces

from coopmanip.diagrams.cli.arguments import scenario_from_args
from coopmanip.diagrams.config.errors import EXIT_BAD_INPUT, ScenarioError
from coopmanip.diagrams.controllers.kawasaki.wiring import check_desired_path
from coopmanip.diagrams.station.desired_motion import make_reference, sample_times
from coopmanip.diagrams.station.station import MakeStation
from coopmanip.systems.common.object_model import STANDARD_GRAVITY


def random_states(kind, count=10, seed=0):
    """(q, v, v_r, a_r) with q inside the limits (within ±π where unlimited)."""
    rng = np.random.default_rng(seed)
    lower, upper = kind.position_limits
    lower, upper = np.maximum(lower, -np.pi), np.minimum(upper, np.pi)
    return [(rng.uniform(lower, upper), *rng.normal(size=(3, kind.num_joints))) for _ in range(count)]


def dynamics_agreement(kind):
    """(mass matrix, gravity, regressor): the largest differences from Drake, relative to the largest entry."""
    plant = kind.plant
    context = plant.CreateDefaultContext()
    model = pinocchio.Model(kind.model.pinocchio)
    model.gravity.linear = kind.X_WB.rotation().matrix().T @ np.array([0.0, 0.0, -STANDARD_GRAVITY])
    data = model.createData()
    forces = MultibodyForces(plant)
    damping = np.array([plant.GetJointByName(j).default_damping() for j in kind.joint_names])
    sigma = kind.regressor.true_parameters()
    worst = np.zeros(3)
    for q, v, v_r, a_r in random_states(kind):
        plant.SetPositions(context, q)
        H = plant.CalcMassMatrix(context)
        pinocchio.crba(model, data, q)
        H_pin = np.triu(data.M) + np.triu(data.M, 1).T
        tau_g = plant.CalcGravityGeneralizedForces(context)

        def ID(velocity, acceleration, tau_g=tau_g):
            plant.SetVelocities(context, velocity)
            return plant.CalcInverseDynamics(context, acceleration, forces) - tau_g

        zero = np.zeros(kind.num_joints)
        drake = ID(zero, a_r) + (ID(v + v_r, zero) - ID(v - v_r, zero)) / 4 + damping * v_r
        ours = kind.regressor.joint_regressor(q, v, v_r, a_r) @ sigma
        for k, (a, b) in enumerate([(H_pin, H), (pinocchio.computeGeneralizedGravity(model, data, q), -tau_g),
                                    (ours, drake)]):
            worst[k] = max(worst[k], np.abs(a - b).max() / max(np.abs(b).max(), 1e-300))
    return worst


def path_margins(scenario, model):
    """(least singular value of J, least joint margin) per arm along the desired path."""
    reference = make_reference(scenario)
    q = dict(model.initial_positions)
    sigma = {name: np.inf for name in q}
    margin = dict(sigma)
    for t in sample_times(scenario, 0.01):
        X_WO = model.task_space.world_pose(reference(float(t))[0])
        for name, kind in model.arm_kinds.items():
            q[name] = kind.solve(X_WO @ model.grasp_frames[name], guess=q[name])
            sigma[name] = min(sigma[name], np.linalg.svd(kind.kinematics.jacobian(q[name]), compute_uv=False)[-1])
            lower, upper = kind.position_limits
            margin[name] = min(margin[name], np.min(np.minimum(q[name] - lower, upper - q[name])))
    return sigma, margin


def report(scenario):
    _, model = MakeStation(scenario)  # loads every arm and solves the start, or names what is wrong
    print(f"scenario {scenario.name!r}: {len(scenario.arms)} arms in the {scenario.task_space} task space")
    for arm in scenario.arms:
        kind = model.arm_kinds[arm.name]
        lower, upper = kind.position_limits
        plant = kind.plant
        print(f"\n{arm.name}: {arm.model}")
        print(f"  file        {kind.model.path}")
        print(f"  base link   {kind.model.base_link}, tool frame {arm.tool_frame}"
              f"{f' + offset {list(arm.tool_offset)}' if arm.tool_offset else ''}; "
              f"mass {plant.CalcTotalMass(plant.CreateDefaultContext()):.4g} kg")
        print(f"  joints      {kind.num_joints}" + (f" (welded: {', '.join(kind.model.welded_joints)})"
                                                    if kind.model.welded_joints else ""))
        for name, lo, up, effort in zip(kind.joint_names, lower, upper, kind.effort_limits):
            print(f"    {name:<24} [{lo:8.4f}, {up:8.4f}] rad   effort {effort:g}")
        print(f"  kinematics  {type(kind.kinematics).__name__}; regressor {type(kind.regressor).__name__} "
              f"({kind.regressor.num_parameters} parameters)")
        H, g, Y = dynamics_agreement(kind)
        print(f"  against Drake: mass matrix {H:.1e}, gravity {g:.1e}, regressor {Y:.1e} (relative)")
        q0 = model.initial_positions[arm.name]
        s = np.linalg.svd(kind.kinematics.jacobian(q0), compute_uv=False)
        margin = np.min(np.minimum(q0 - lower, upper - q0))
        print(f"  start       q0 = {np.round(q0, 4).tolist()}")
        print(f"              smallest singular value of J {s[-1]:.4f}, condition number {s[0] / s[-1]:.1f}, "
              f"least joint margin {margin:.3f} rad")
    check_desired_path(scenario, model)
    sigma, margin = path_margins(scenario, model)
    print(f"\ndesired path: every arm follows it ({scenario.trajectory.type}, "
          f"{len(sample_times(scenario, 0.01))} samples)")
    for name in scenario.arm_names():
        print(f"  {name}: least singular value of J {sigma[name]:.4f}, least joint margin {margin[name]:.3f} rad")


def main(argv=None):
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    source = parser.add_mutually_exclusive_group(required=True)
    source.add_argument("--scenario", metavar="NAME", help="a named scenario")
    source.add_argument("--scenario-file", metavar="FILE", help="a scenario YAML file")
    parser.add_argument("--scenario-text", metavar="YAML", help="YAML applied on top")
    args = parser.parse_args(argv)
    try:
        report(scenario_from_args(args))
    except ScenarioError as e:
        print(f"check_arms: error: {e}", file=sys.stderr)
        return EXIT_BAD_INPUT
    return 0


if __name__ == "__main__":
    sys.exit(main())
