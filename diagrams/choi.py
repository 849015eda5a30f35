"""Choi's controller in the station: wiring, linearization diagram, mode switch.

- ``AddChoiController(builder, scenario, station, model)`` adds the desired
  configuration source (``ChoiReference``) and ``ChoiDecouplingController``
  (C 8-12) between the station's ports; the controller has its own model
  plant (``MakeChainModel``), the same arms and object as the station's.
- ``MakeLinearizationDiagram(scenario, pose, closed=...)`` is the simulated
  loop reduced to what ``Linearize`` can take (SPEC §6): the discrete SAP
  plant built with ``use_sampled_output_ports = False``, the feed-through
  controller and a constant desired configuration, single-rate.
- ``add_mode_hooks`` gives the built diagram what ``coop simulate`` needs
  for every ``controller.mode``. "closed" is the station as built (the grasp
  welded). "open" and "switch" change the plant context before the run: the
  arm welds are switched off (``SetConstraintActiveStatus``) and the block
  sits in its fixture, a
  locked planar joint (``Joint.Lock``; no geometry, the block simply stays
  where it was put). In "switch" the arms move free (open-chain gains) from
  an offset start to their grasp configuration, then at
  ``schedule.grasp_time`` the welds are switched on, the fixture released
  and the controller's ``closed_chain`` parameter set (closed-chain gains),
  and the block is carried to ``schedule.goal_pose``.
"""

import copy
import dataclasses as dc
import math

import numpy as np
from pydrake.systems.analysis import Simulator
from pydrake.systems.framework import BasicVector, DiagramBuilder, LeafSystem
from pydrake.systems.primitives import ConstantVectorSource

from coopmanip.diagrams.controller_base import Controller, RunHooks
from coopmanip.diagrams.errors import ScenarioError
from coopmanip.diagrams.scenario import per_arm
from coopmanip.diagrams.station import OBJECT_NAME, AddPlantWithArmsAndObject
from coopmanip.systems import closed_chain as cc
from coopmanip.systems.choi_controller import ChoiDecouplingController, ChoiGains
from coopmanip.systems.desired_trajectory import CircleReference, minimum_jerk
from coopmanip.systems.planar_arm import KinematicsError

CONTROLLER_NAME = "choi.controller"
REFERENCE_NAME = "choi.reference"
# Smallest singular value of an arm Jacobian accepted for a pose (as the station).
MIN_JACOBIAN_SINGULAR_VALUE = 0.01
# Angle (rad) by which MakeLinearizationDiagram turns the object off the
# arms' grasp (see there).
WELD_ANGLE_OFFSET = 1e-12
# Simulated time (s) MakeLinearizationDiagram lets the welds settle.
LINEARIZATION_SETTLE_TIME = 0.2
# Simulated time between progress checks of the runs.
_CHUNK_S = 0.25


def grasps_of(scenario):
    """{arm: (p_oci^O, angle)} of the scenario."""
    return {a.name: (list(a.grasp.position), float(a.grasp.angle)) for a in scenario.arms}


def chain_layout_of(scenario, model):
    """The ChainLayout of a StationModel's plant."""
    return cc.chain_layout(
        model.plant,
        arm_names=scenario.arm_names(),
        arm_instances=model.arm_instances,
        object_instance=model.object_instance,
        kinematics=model.arm_kinematics,
        grasps=grasps_of(scenario),
    )


@dc.dataclass
class ChainModel:
    """A plant of the scenario's arms and object, owned by ``diagram``."""

    diagram: object
    model: object
    layout: cc.ChainLayout

    @property
    def plant(self):
        return self.model.plant


def MakeChainModel(scenario):
    """The controller's (and the analysis') own model of the chain: a plant
    built exactly as the station's, in a diagram of its own."""
    builder = DiagramBuilder()
    model = AddPlantWithArmsAndObject(builder, scenario)
    diagram = builder.Build()
    return ChainModel(diagram=diagram, model=model, layout=chain_layout_of(scenario, model))


def grasp_configuration(scenario, kinematics, r_o, *, check=True):
    """Per arm, the joint angles that put its wrist on its grasp point when
    the object is at ``r_o`` (the station's inverse kinematics).

    Args:
        check: also refuse near-singular poses (as the station does).

    Raises:
        ScenarioError: an arm cannot reach, or is near-singular.
    """
    r_o = np.asarray(r_o, dtype=float)
    c, s = math.cos(r_o[2]), math.sin(r_o[2])
    out = {}
    for i, arm in enumerate(scenario.arms):
        kin = kinematics[arm.name]
        px, pz = arm.grasp.position
        pose = np.array([r_o[0] + c * px - s * pz, r_o[1] + s * px + c * pz, r_o[2] + arm.grasp.angle])
        try:
            q = kin.inverse_kinematics(pose, elbow=arm.elbow)
        except KinematicsError as e:
            raise ScenarioError(f"arms[{i}] ({arm.name})", r_o.round(4).tolist(), str(e)) from None
        if not check:
            out[arm.name] = q
            continue
        sigma = np.linalg.svd(kin.jacobian(q), compute_uv=False)[-1]
        if sigma < MIN_JACOBIAN_SINGULAR_VALUE:
            raise ScenarioError(
                f"arms[{i}] ({arm.name})", r_o.round(4).tolist(),
                f"near-singular (smallest singular value {sigma:.4f})",
            )
        out[arm.name] = q
    return out


def choi_configuration(scenario, layout, r_o, *, check=True):
    """x = (q_1, q_2, x_0) with alpha(x) = 0 for the object at ``r_o``."""
    kinematics = dict(zip(layout.arm_names, layout.kinematics))
    q = grasp_configuration(scenario, kinematics, r_o, check=check)
    return np.concatenate([q[name] for name in layout.arm_names] + [np.asarray(r_o, dtype=float)])


def _min_jerk_segment(t, t0, duration, a, b):
    s, ds, _ = minimum_jerk((t - t0) / duration)
    a, b = np.asarray(a, dtype=float), np.asarray(b, dtype=float)
    return a + s * (b - a), (ds / duration) * (b - a)


@dc.dataclass(frozen=True)
class ChoiSchedule:
    """The desired configuration (x_d, x_d') of C 8 as a function of time.

    Attributes:
        scenario: the scenario (its controller.mode, schedule and trajectory).
        layout: the ChainLayout (kinematics and grasps).
        x_grasp: x with alpha = 0 at the object's initial pose.
        object_reference: t -> (r, r', r'') of the closed chain's object.
    """

    scenario: object
    layout: cc.ChainLayout
    x_grasp: np.ndarray
    object_reference: object

    def closed_at(self, t):
        """Whether the arms hold the object at time t."""
        mode = self.scenario.controller.choi.mode
        return mode == "closed" or (mode == "switch" and t >= self.scenario.controller.choi.schedule.grasp_time)

    def arm_start(self):
        """x of the arms at t = 0 (with the object's initial pose)."""
        x = self.x_grasp.copy()
        if self.scenario.controller.choi.mode != "closed":
            offset = per_arm(self.scenario.controller.choi.schedule.approach_offset, self.layout.arm_names)
            x[:6] += np.concatenate([offset[name] for name in self.layout.arm_names])
        return x

    def __call__(self, t):
        """(x_d, x_d'), 9 entries each, at time t."""
        if not self.closed_at(t):
            w = self.scenario.controller.choi.schedule
            start = self.arm_start()
            q, qd = _min_jerk_segment(t, 0.0, w.approach_time, start[:6], self.x_grasp[:6])
            return np.concatenate([q, self.x_grasp[6:]]), np.concatenate([qd, np.zeros(3)])
        r, rd, _ = self.object_reference(t)
        # The path was checked for reach when the schedule was made.
        x = choi_configuration(self.scenario, self.layout, r, check=False)
        p = cc.grasp_vectors(self.layout, x)
        qd = [np.linalg.solve(cc._A(cc.arm_jacobian(kin, x[3 * i : 3 * i + 3]), p[i]), rd)
              for i, kin in enumerate(self.layout.kinematics)]
        return x, np.concatenate(qd + [rd])


def make_schedule(scenario, layout):
    """The ChoiSchedule of ``scenario``."""
    r0 = np.asarray(scenario.object.initial_pose, dtype=float)
    c = scenario.controller.choi
    if c.mode == "switch":
        w = c.schedule

        def reference(t):
            r, rd = _min_jerk_segment(t, w.carry_start, w.carry_time, r0, w.goal_pose)
            return r, rd, np.zeros(3)

        # Check the goal before anything runs.
        choi_configuration(scenario, layout, w.goal_pose)
    elif scenario.trajectory.type == "circle":
        t = scenario.trajectory
        reference = CircleReference(start=tuple(r0), radius=t.radius, period=t.period,
                                    revolutions=t.revolutions)
        # Check the whole circle before anything runs.
        for phi in np.linspace(0.0, 2 * np.pi, 25):
            choi_configuration(scenario, layout, r0 + t.radius * np.array([np.cos(phi) - 1, np.sin(phi), 0]))
    else:
        def reference(t):
            return r0, np.zeros(3), np.zeros(3)
    return ChoiSchedule(scenario=scenario, layout=layout,
                        x_grasp=choi_configuration(scenario, layout, r0), object_reference=reference)


class ChoiReference(LeafSystem):
    """The desired configuration of C 8 from a ChoiSchedule.

    .. pydrake_system::

        name: ChoiReference
        output_ports:
        - desired_state

    ``desired_state`` is (x_d, x_d') in Choi's order (18 entries), a
    function of time only.
    """

    def __init__(self, schedule):
        super().__init__()
        self._schedule = schedule
        self.DeclareVectorOutputPort("desired_state", BasicVector(18), self._calc,
                                     prerequisites_of_calc={self.time_ticket()})

    @property
    def schedule(self):
        return self._schedule

    def _calc(self, context, output):
        x, xd = self._schedule(context.get_time())
        output.SetFromVector(np.concatenate([x, xd]))


def _check_choi(scenario):
    if scenario.controller.type != "choi":
        raise ScenarioError("controller.type", scenario.controller.type, "this needs the 'choi' controller")
    if len(scenario.arms) != 2:
        raise ScenarioError("arms", scenario.arm_names(), "Choi's scheme is for two arms")


def AddChoiController(builder, scenario, station, model):
    """Adds ChoiReference and ChoiDecouplingController; returns {name: system}.

    For the modes "open" and "switch" the run's context must be prepared too
    (``add_mode_hooks``; ``MakeCooperativeDiagram`` does it).
    """
    _check_choi(scenario)
    c = scenario.controller.choi
    chain = MakeChainModel(scenario)
    schedule = make_schedule(scenario, chain.layout)
    controller = builder.AddNamedSystem(
        CONTROLLER_NAME,
        ChoiDecouplingController(chain.plant, chain.layout, ChoiGains.from_config(c),
                                 closed=schedule.closed_at(0.0), model_owner=chain),
    )
    reference = builder.AddNamedSystem(REFERENCE_NAME, ChoiReference(schedule))
    for name in chain.layout.arm_names:
        builder.Connect(station.GetOutputPort(f"{name}.state_estimated"),
                        controller.GetInputPort(f"{name}.estimated_state"))
        builder.Connect(controller.GetOutputPort(f"{name}.actuation"),
                        station.GetInputPort(f"{name}.actuation"))
    builder.Connect(station.GetOutputPort(f"{OBJECT_NAME}.state_estimated"),
                    controller.GetInputPort("object.estimated_state"))
    builder.Connect(reference.get_output_port(), controller.GetInputPort("desired_state"))
    return {CONTROLLER_NAME: controller, REFERENCE_NAME: reference}


# --- linearization ----------------------------------------------------------------


@dc.dataclass
class LinearizationDiagram:
    """The loop at one configuration, ready for ``Linearize``.

    Attributes:
        diagram: plant + controller + constant desired configuration.
        context: the diagram's context at rest at the configuration, with the
            grasp closed (welds on) or open (welds off, object locked).
        plant, controller, layout: handles.
        closed: which chain.
        x: the configuration (Choi's order).
    """

    diagram: object
    context: object
    plant: object
    controller: object
    layout: cc.ChainLayout
    closed: bool
    x: np.ndarray
    chain_model: ChainModel

    @property
    def time_step(self):
        return self.plant.time_step()

    def state_indices(self):
        """Indices into the diagram's state (the plant's [q; v]) of the modes
        that belong to the chain: all of them closed, the arms' open."""
        nq = self.plant.num_positions()
        q = np.concatenate(list(self.layout.arm_q) + ([self.layout.object_q] if self.closed else []))
        v = np.concatenate(list(self.layout.arm_v) + ([self.layout.object_v] if self.closed else []))
        return np.concatenate([q, nq + v])


def linearization_scenario(scenario, pose):
    """A copy of ``scenario`` with the plant's sampled output ports off
    (SPEC §6) and the object at ``pose``."""
    s = copy.deepcopy(scenario)
    s.plant.use_sampled_output_ports = False
    s.object.initial_pose = [float(v) for v in pose]
    return s


def MakeLinearizationDiagram(scenario, pose=None, *, closed=True, chain_model=None,
                             settle_time=LINEARIZATION_SETTLE_TIME):
    """The single-rate discrete loop at rest at ``pose`` (default: start).

    The configuration with alpha = 0 is not quite an equilibrium of the
    discrete plant: the SAP welds carry the weights by a deflection
    (below a micrometre), which they have not taken at t = 0. Linearized
    there, the loop showed a spurious stiffness (slow modes at up to
    0.27 rad/s with all object gains zero, where the rigid loop has none), so
    the loop is first simulated for ``settle_time`` with the desired
    configuration held; the weld modes (slowest ~60 1/s) die out and the
    state moves by about a micrometre.

    Args:
        chain_model: the controller's model to reuse (a ChainModel of the
            same scenario), or None to make one.
        settle_time: simulated time (s) before the context is returned.
    """
    _check_choi(scenario)
    pose = scenario.object.initial_pose if pose is None else pose
    s = linearization_scenario(scenario, pose)
    builder = DiagramBuilder()
    model = AddPlantWithArmsAndObject(builder, s)
    plant = model.plant
    chain = chain_model or MakeChainModel(s)
    layout = chain_layout_of(s, model)
    controller = builder.AddNamedSystem(
        CONTROLLER_NAME,
        ChoiDecouplingController(chain.plant, chain.layout, ChoiGains.from_config(s.controller.choi),
                                 closed=closed, model_owner=chain),
    )
    for name in layout.arm_names:
        instance = model.arm_instances[name]
        builder.Connect(plant.get_state_output_port(instance), controller.GetInputPort(f"{name}.estimated_state"))
        builder.Connect(controller.GetOutputPort(f"{name}.actuation"), plant.get_actuation_input_port(instance))
    builder.Connect(plant.get_state_output_port(model.object_instance),
                    controller.GetInputPort("object.estimated_state"))
    x = choi_configuration(s, layout, pose)
    desired = builder.AddNamedSystem("desired", ConstantVectorSource(np.concatenate([x, np.zeros(9)])))
    builder.Connect(desired.get_output_port(), controller.GetInputPort("desired_state"))
    diagram = builder.Build()
    context = diagram.CreateDefaultContext()
    plant_context = plant.GetMyMutableContextFromRoot(context)
    # The object is turned WELD_ANGLE_OFFSET off the arms' grasp: with a weld's
    # rotation error exactly zero, the AutoDiffXd gradient of the SAP weld
    # constraint through Linearize was wrong (by ~470 in d v'/d q, in about a
    # third of the poses of a 10 x 10 grid; central differences of the same
    # discrete update disagreed). 1e-12 rad changes the update's Jacobian by
    # ~1e-9 and makes Linearize agree with the differences to ~1e-6.
    x_plant = x.copy()
    x_plant[8] += WELD_ANGLE_OFFSET
    cc.set_choi_state(plant, plant_context, layout, x_plant, np.zeros(9))
    if not closed:
        release_grasp(plant, plant_context, model)
    if settle_time > 0:
        simulator = Simulator(diagram, context)
        simulator.AdvanceTo(settle_time)
        context.SetTime(0.0)
    return LinearizationDiagram(diagram=diagram, context=context, plant=plant, controller=controller,
                                layout=layout, closed=closed, x=x, chain_model=chain)


def release_grasp(plant, plant_context, model):
    """Open chain: arm welds off, the block held by its fixture (locked)."""
    for constraint in model.weld_constraints.values():
        plant.SetConstraintActiveStatus(plant_context, constraint, False)
    plant.GetJointByName("object_planar", model.object_instance).Lock(plant_context)


def close_grasp(plant, plant_context, model):
    """The grasp closes: arm welds on, fixture released."""
    for constraint in model.weld_constraints.values():
        plant.SetConstraintActiveStatus(plant_context, constraint, True)
    plant.GetJointByName("object_planar", model.object_instance).Unlock(plant_context)


# --- runs ----------------------------------------------------------------------------


def prepare_context(scenario, built, root_context):
    """Puts the context in the state of the mode at t = 0: for "open" and
    "switch" the grasp released and the arms at their offset start."""
    if scenario.controller.choi.mode == "closed":
        return
    plant = built.model.plant
    plant_context = plant.GetMyMutableContextFromRoot(root_context)
    release_grasp(plant, plant_context, built.model)
    schedule = built.controllers[REFERENCE_NAME].schedule
    cc.set_choi_state(plant, plant_context, schedule.layout, schedule.arm_start(), np.zeros(9))
    controller = built.controllers[CONTROLLER_NAME]
    controller.set_closed(controller.GetMyMutableContextFromRoot(root_context), False)


def switch_to_closed(built, root_context):
    """The grasp closes (C §3: the object is detected and the gains change)."""
    plant = built.model.plant
    plant_context = plant.GetMyMutableContextFromRoot(root_context)
    close_grasp(plant, plant_context, built.model)
    controller = built.controllers[CONTROLLER_NAME]
    controller.set_closed(controller.GetMyMutableContextFromRoot(root_context), True)


def run_choi(scenario, *, initial_pose=None, **kwargs):
    """``diagrams.simulate.run`` for a Choi scenario, optionally from another
    start.

    Args:
        initial_pose: start the (closed-chain) run with the object here
            instead (arms by inverse kinematics, at rest); the desired
            configuration stays the scenario's. This is the perturbed start
            of ``diagrams.stability.simulate_perturbed``.
    """
    from coopmanip.diagrams.build import MakeCooperativeDiagram
    from coopmanip.diagrams.simulate import run_built

    built = MakeCooperativeDiagram(scenario, meshcat=kwargs.pop("meshcat", None))
    if initial_pose is not None:
        prepare = built.prepare_context

        def start_elsewhere(root):
            prepare(root)
            schedule = built.controllers[REFERENCE_NAME].schedule
            x = choi_configuration(scenario, schedule.layout, initial_pose)
            plant = built.model.plant
            cc.set_choi_state(plant, plant.GetMyMutableContextFromRoot(root), schedule.layout, x, np.zeros(9))

        built.prepare_context = start_elsewhere
    return run_built(scenario, built, **kwargs)


def choi_summary(scenario, built, log, summary):
    """Adds the Choi numbers to ``summary``; on the open chain the generic
    grasp numbers give way to the closed-chain part (none if never closed)."""
    summary.update(choi_metrics(scenario, built, log))
    if scenario.controller.choi.mode != "closed":
        for key in ("max_grasp_violation_m", "max_grasp_angle_violation_rad", "max_grasp_violation_per_arm_m"):
            summary[key] = None
        summary["max_grasp_violation_m"] = summary.get("closed_chain_max_grasp_violation_m")


def choi_metrics(scenario, built, log):
    """Numbers of a Choi run: tracking and, per phase, grasp and object errors."""
    from coopmanip.diagrams.analysis import grasp_violation

    c = scenario.controller.choi
    t = log["time"]
    desired = log[f"{REFERENCE_NAME}.desired_state"]
    r_o = log[f"{OBJECT_NAME}.state_estimated"][:, :3]
    q = np.hstack([log[f"{arm}.state_estimated"][:, :3] for arm in scenario.arm_names()])
    out = {"controller": f"choi/{c.mode}/{c.decoupling}"}
    schedule = built.controllers[REFERENCE_NAME].schedule
    closed = np.array([schedule.closed_at(ti) for ti in t])
    joint_error = np.abs(np.angle(np.exp(1j * (q - desired[:, :6])))).max(axis=1)
    object_error = np.linalg.norm(r_o[:, :2] - desired[:, 6:8], axis=1)
    if closed.any():
        out["closed_chain_max_object_error_m"] = float(object_error[closed].max())
        out["closed_chain_final_object_error_m"] = float(object_error[-1])
        out["closed_chain_final_object_angle_error_rad"] = float(abs(r_o[-1, 2] - desired[-1, 8]))
        violations = grasp_violation(log, scenario, built.model.arm_kinematics)
        out["closed_chain_max_grasp_violation_m"] = float(
            max(d[closed].max() for d, _ in violations.values())
        )
    if (~closed).any():
        out["open_chain_final_joint_error_rad"] = float(joint_error[~closed][-1])
        out["open_chain_object_drift_m"] = float(
            np.linalg.norm(r_o[~closed][:, :2] - r_o[0, :2], axis=1).max()
        )
    if c.mode == "switch":
        out["grasp_time_s"] = c.schedule.grasp_time
        out["goal_pose"] = list(c.schedule.goal_pose)
        out["final_object_pose"] = r_o[-1].tolist()
        out["final_goal_error_m"] = float(np.linalg.norm(r_o[-1, :2] - np.asarray(c.schedule.goal_pose[:2])))
        out["final_goal_angle_error_rad"] = float(abs(r_o[-1, 2] - c.schedule.goal_pose[2]))
    return out


def choi_figure(scenario, log):
    """A writer of the run's figure: object pose vs desired, joint errors, mode."""

    def write(path):
        import matplotlib

        matplotlib.use("Agg")
        import matplotlib.pyplot as plt

        t = log["time"]
        desired = log[f"{REFERENCE_NAME}.desired_state"]
        r_o = log[f"{OBJECT_NAME}.state_estimated"][:, :3]
        q = np.hstack([log[f"{arm}.state_estimated"][:, :3] for arm in scenario.arm_names()])
        fig, axes = plt.subplots(3, 1, figsize=(8, 8), sharex=True)
        for k, label in enumerate(("x", "z")):
            axes[0].plot(t, 1e3 * (r_o[:, k] - desired[:, 6 + k]), label=f"{label} - {label}_d")
        axes[0].set_ylabel("object position error (mm)")
        ax = axes[0].twinx()
        ax.plot(t, r_o[:, 2] - desired[:, 8], color="C2", label="theta - theta_d")
        ax.set_ylabel("object angle error (rad)")
        axes[0].legend(loc="upper left", fontsize=8)
        ax.legend(loc="upper right", fontsize=8)
        for k, label in enumerate(("x", "z", "theta")):
            axes[1].plot(t, r_o[:, k] - r_o[0, k], label=f"{label} - {label}(0)")
            axes[1].plot(t, desired[:, 6 + k] - r_o[0, k], "--", color=f"C{k}", lw=0.8)
        axes[1].set_ylabel("object motion (m, rad)")
        axes[1].legend(fontsize=8, title="solid: actual, dashed: desired", title_fontsize=7)
        err = np.angle(np.exp(1j * (q - desired[:, :6])))
        for j in range(6):
            axes[2].plot(t, err[:, j], lw=0.8, label=f"{scenario.arm_names()[j // 3]} q{j % 3 + 1}")
        axes[2].set_ylabel("joint error (rad)")
        axes[2].set_xlabel("t (s)")
        axes[2].legend(ncol=3, fontsize=7)
        c = scenario.controller.choi
        if c.mode == "switch":
            for ax in axes:
                ax.axvline(c.schedule.grasp_time, color="k", lw=0.8, ls=":")
        fig.suptitle(f"{scenario.name}: Choi, mode {c.mode}, decoupling {c.decoupling}")
        fig.tight_layout()
        fig.savefig(path, dpi=110)
        plt.close(fig)

    return write


class Choi(Controller):
    """The registry object of Choi's decoupling controller."""

    def check(self, scenario):
        if len(scenario.arms) != 2:
            raise ScenarioError("arms", scenario.arm_names(), "Choi's scheme (C 1-12) is for two arms")

    def label(self, scenario):
        c = scenario.controller.choi
        return f"choi/{c.mode}/{c.decoupling}"

    def add_systems(self, builder, scenario, station, model):
        return AddChoiController(builder, scenario, station, model)

    def hooks(self, scenario, built):
        c = scenario.controller.choi
        events = [(c.schedule.grasp_time, lambda root: switch_to_closed(built, root))] if c.mode == "switch" else []
        return RunHooks(prepare_context=lambda root: prepare_context(scenario, built, root), events=events)

    def metrics(self, scenario, built, log):
        summary = {}
        choi_summary(scenario, built, log, summary)
        return summary

    def figures(self, scenario, built, log):
        return {"choi.png": choi_figure(scenario, log)}


CHOI = Choi()
