"""Kawasaki, Ramli & Ito's decentralized adaptive scheme, wired by hand.

The paper's experiment (K §6, docs/scenarios.md): two planar arms carry a 50 g block
around a 30 mm circle, every parameter of arms and object unknown at the
start. The diagram is built from the library's parts with DiagramBuilder:

    desired trajectory (r_o^d, r_o^d', r_o^d'')
      -> object reference model (K 13-16: F_o^d and the estimate sigma_o^)
      -> force distributor (K 17-18: F_i^d = W^+ F_o^d + internal force)
      -> one AdaptiveArmController per arm (K 20-29), each reading only its
         own arm's state and wrist wrench (and the object state, K A2).

It logs with LogVectorOutput, records a Meshcat replay (written as
``recording.html``), runs with a Simulator and prints the RMS object
position error per revolution and the object mass estimate.
"""

import argparse
from pathlib import Path

import numpy as np
from pydrake.geometry import MeshcatVisualizer, MeshcatVisualizerParams
from pydrake.systems.analysis import Simulator
from pydrake.systems.framework import DiagramBuilder
from pydrake.systems.primitives import ConstantVectorSource, LogVectorOutput

from coopmanip.diagrams.results.log_metrics import grasp_violation, per_cycle
from coopmanip.diagrams.run.scenarios import load_scenario
from coopmanip.diagrams.station.station import MakeStation
from coopmanip.diagrams.station.viewer import StartMeshcat
from coopmanip.systems.common.desired_trajectory import CircleReference, DesiredObjectTrajectory
from coopmanip.systems.kawasaki.arm_controller import AdaptiveArmController, AdaptiveArmGains
from coopmanip.systems.kawasaki.force_distributor import ForceDistributor
from coopmanip.systems.kawasaki.object_reference_model import ObjectGains, ObjectReferenceModel


def main():
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--duration", type=float, default=6.0, help="simulated time (s); 3 s per revolution")
    parser.add_argument("--out", type=Path, default=Path("out/kawasaki_by_hand"), help="folder for the replay")
    args = parser.parse_args()

    # The geometry and the paper's gains; nothing below reads controller.type.
    scenario = load_scenario(name="kawasaki_experiment")
    g, h, traj = scenario.controller.kawasaki, scenario.controller.control_period, scenario.trajectory
    names = scenario.arm_names()

    builder = DiagramBuilder()
    station_diagram, model = MakeStation(scenario)
    station = builder.AddNamedSystem("station", station_diagram)
    object_state = station.GetOutputPort("object.state_estimated")
    gravity = -model.plant.gravity_field().gravity_vector()[2]

    reference = CircleReference(start=tuple(scenario.object.initial_pose), radius=traj.radius,
                                period=traj.period, revolutions=traj.revolutions)
    trajectory = builder.AddNamedSystem("trajectory", DesiredObjectTrajectory(reference))
    # K 13-16, the object estimate sigma_o^ = (m^, I^) starting from zero.
    object_model = builder.AddNamedSystem("object.reference_model", ObjectReferenceModel(
        period=h, gains=ObjectGains(rho=g.rho, K=g.object_gain, Gamma=g.object_adaptation_gain),
        initial_estimate=np.zeros(2), gravity=gravity))
    builder.Connect(trajectory.GetOutputPort("desired_state"), object_model.GetInputPort("desired_state"))
    builder.Connect(trajectory.GetOutputPort("desired_acceleration"), object_model.GetInputPort("desired_acceleration"))
    builder.Connect(object_state, object_model.GetInputPort("object.estimated_state"))
    # K 17-18 with no internal force.
    distributor = builder.AddNamedSystem("force_distributor", ForceDistributor(
        arm_names=names, grasp_points=[arm.grasp.position for arm in scenario.arms]))
    no_internal_force = builder.AddSystem(ConstantVectorSource(np.zeros(3 * len(names))))
    builder.Connect(no_internal_force.get_output_port(), distributor.GetInputPort("internal_force"))
    builder.Connect(object_model.GetOutputPort("wrench_desired"), distributor.GetInputPort("wrench_desired"))
    builder.Connect(object_state, distributor.GetInputPort("object.estimated_state"))

    gains = AdaptiveArmGains(K=np.asarray(g.arm_gain), rho=g.rho, Omega=np.asarray(g.force_gain),
                             Psi=np.asarray(g.force_integral_gain), Gamma=g.arm_adaptation_gain,
                             filter_time_constant=g.force_filter_time_constant)
    logs = {"object.state_estimated": LogVectorOutput(object_state, builder, h),
            "mass_estimate": LogVectorOutput(object_model.GetOutputPort("parameter_estimate"), builder, h)}
    for arm in scenario.arms:
        regressor = model.arm_kinds[arm.name].regressor  # Y_q of K 25, from the arm's own model
        controller = builder.AddNamedSystem(f"{arm.name}.controller", AdaptiveArmController(
            kinematics=model.arm_kinematics[arm.name], regressor=regressor, grasp_point=arm.grasp.position,
            gains=gains, period=h, initial_estimate=np.zeros(regressor.num_parameters)))
        # Decentralized: the arm's own state and wrist wrench, nothing of the other arms.
        builder.Connect(station.GetOutputPort(f"{arm.name}.state_estimated"),
                        controller.GetInputPort("estimated_state"))
        builder.Connect(station.GetOutputPort(f"{arm.name}.wrench_measured"),
                        controller.GetInputPort("wrench_measured"))
        builder.Connect(object_state, controller.GetInputPort("object.estimated_state"))
        builder.Connect(trajectory.GetOutputPort("desired_state"), controller.GetInputPort("desired_state"))
        builder.Connect(trajectory.GetOutputPort("desired_acceleration"),
                        controller.GetInputPort("desired_acceleration"))
        builder.Connect(distributor.GetOutputPort(f"{arm.name}.wrench_desired"),
                        controller.GetInputPort("wrench_desired"))
        builder.Connect(controller.GetOutputPort("actuation"), station.GetInputPort(f"{arm.name}.actuation"))
        logs[f"{arm.name}.state_estimated"] = LogVectorOutput(
            station.GetOutputPort(f"{arm.name}.state_estimated"), builder, h)

    meshcat = StartMeshcat()
    visualizer = MeshcatVisualizer.AddToBuilder(builder, station.GetOutputPort("query_object"), meshcat,
                                                MeshcatVisualizerParams(publish_period=1 / 32))
    diagram = builder.Build()

    simulator = Simulator(diagram)
    simulator.Initialize()
    visualizer.StartRecording(set_transforms_while_recording=False)
    simulator.AdvanceTo(args.duration)
    visualizer.StopRecording()
    visualizer.PublishRecording()
    args.out.mkdir(parents=True, exist_ok=True)
    (args.out / "recording.html").write_text(meshcat.StaticHtml())

    root = simulator.get_context()
    log = {key: logger.FindLog(root).data().T for key, logger in logs.items()}
    t = logs["mass_estimate"].FindLog(root).sample_times()
    r_d = np.array([reference(ti)[0] for ti in t])
    error = np.linalg.norm(log["object.state_estimated"][:, :2] - r_d[:, :2], axis=1)
    per_revolution = per_cycle(t, error, traj.period, traj.revolutions)
    violation = max(d.max() for d, _ in grasp_violation(log, scenario, model).values())
    print(f"simulated {t[-1]:.3f} s; replay in {args.out / 'recording.html'}")
    print("rms position error per revolution (mm): " + " ".join(f"{1e3 * e:.4f}" for e in per_revolution))
    print(f"final position error (mm): {1e3 * error[-1]:.4f}")
    print(f"mass estimate (kg): {log['mass_estimate'][-1, 0]:.5f} (true {scenario.object.mass:.5f})")
    print(f"max grasp violation (m): {violation:.3e}")


if __name__ == "__main__":
    main()
