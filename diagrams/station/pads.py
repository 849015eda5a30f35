"""Friction grasps in the station: the pads, the object's faces, the start pressed in, the pad monitors.

An arm whose ``grasp.kind`` is "friction" (diagrams/config/grasp.py) gets
no weld constraint. Instead (docs/friction_grasp.md):

- a compliant-hydroelastic pad (a cylinder, its disk face, or a box, its
  square face) is registered on the arm's massless wrist sensor body, its
  contact face at the grasp frame's origin and its axis along the pad
  frame's z, the inward normal. The pad frame P in the grasp frame C is the
  task space's scene's ``PAD_FRAME`` (spatial: C itself, tool z into the
  box; planar: z along C's x, the direction the hand points);
- the object's collision box becomes rigid hydroelastic, with
  ``object.friction``;
- the start presses every pad δ₀ = λ₀ / k into its face (its grasp frame
  moved δ₀ along the normal for the start's inverse kinematics), k the pad's
  normal stiffness from one static contact-surface probe (Σ area × pressure
  over δ) and λ₀ the squeeze of the first tick (``start_squeeze``), so the
  grasp starts holding with about the force it is commanded;
- one ``PadMonitor`` (systems/hardware/pad_monitor.py) per pad, its three
  outputs exported as ``{arm}.pad_slip``, ``{arm}.contact_wrench`` and
  ``{arm}.friction_utilization``.

The friction coefficient of a pad on a face is Drake's combination of the
two, 2 μ₁ μ₂ / (μ₁ + μ₂), and its torsional coefficient μ_t that of the
pad's shape (systems/common/friction_cone.py): what ``PadModel`` carries for
the monitors and the squeeze rule.
"""

import dataclasses as dc
import functools

import numpy as np
from pydrake.geometry import (
    AddCompliantHydroelasticProperties,
    AddContactMaterial,
    AddRigidHydroelasticProperties,
    Box,
    Cylinder,
    HydroelasticContactRepresentation,
    ProximityProperties,
    RoleAssign,
)
from pydrake.math import RigidTransform, RotationMatrix
from pydrake.multibody.plant import AddMultibodyPlant, CoulombFriction, MultibodyPlantConfig
from pydrake.multibody.tree import SpatialInertia
from pydrake.systems.framework import DiagramBuilder

from coopmanip.diagrams.config.errors import ScenarioError
from coopmanip.diagrams.config.grasp import PadConfig, combined_friction
from coopmanip.systems.common.friction_cone import DiskPad, RectanglePad
from coopmanip.systems.hardware.pad_monitor import PadMonitor
from coopmanip.systems.kawasaki.squeeze import SqueezeRule

# The pad's colour in the replay (dark rubber).
PAD_COLOUR = np.array([0.15, 0.15, 0.17, 1.0])
# How far (m) a friction grasp's pad centre may lie off the face's plane.
FACE_TOLERANCE = 1e-6
# The station's outputs per friction grasp, "{arm}.{port}".
PAD_PORTS = ("pad_slip", "contact_wrench", "friction_utilization")
# The depth (m) of the stiffness probe: far below the pad's thickness, so the
# pressure near the face is linear in it.
PROBE_DEPTH = 1e-4


@dc.dataclass(frozen=True)
class PadModel:
    """A friction grasp's pad, as the station built it (module docstring)."""

    # X_CP: the pad frame in the grasp frame (= the wrist sensor body's frame).
    X_CP: RigidTransform
    # X_OP: the pad frame in the object frame, as designed (on the face).
    X_OP: RigidTransform
    # The pair's μ and μ_t (m), and the pad's shape for the centre of pressure.
    mu: float
    mu_t: float
    shape: object
    # k (N/m), the pad's normal stiffness, and δ₀ (m), its start press.
    stiffness: float
    press: float
    # The pad's GeometryId in the station's SceneGraph.
    geometry_id: object = None


def pad_shape(pad):
    """The pad's face as systems/common/friction_cone.py's DiskPad or RectanglePad."""
    if pad.shape == "box":
        return RectanglePad(pad.size / 2, pad.size / 2)
    return DiskPad(pad.size / 2)


def pad_geometry(pad):
    """The pad's Drake shape, its axis along z."""
    if pad.shape == "box":
        return Box(pad.size, pad.size, pad.thickness)
    return Cylinder(pad.size / 2, pad.thickness)


def pad_properties(pad):
    """Compliant hydroelastic, the pad's friction and relaxation time."""
    properties = ProximityProperties()
    AddCompliantHydroelasticProperties(pad.resolution_hint, pad.hydroelastic_modulus, properties)
    AddContactMaterial(friction=CoulombFriction(pad.mu_static, pad.mu_dynamic), properties=properties)
    properties.AddProperty("material", "relaxation_time", float(pad.relaxation_time))
    return properties


def face_properties(friction):
    """The object's faces: rigid hydroelastic, ``object.friction``."""
    properties = ProximityProperties()
    AddRigidHydroelasticProperties(properties)
    AddContactMaterial(friction=CoulombFriction(friction.mu_static, friction.mu_dynamic), properties=properties)
    properties.AddProperty("material", "relaxation_time", float(friction.relaxation_time))
    return properties


def _pad_key(pad):
    return tuple(getattr(pad, f.name) for f in dc.fields(pad))


@functools.lru_cache(maxsize=32)
def _probe(key):
    pad = PadConfig(*key)
    builder = DiagramBuilder()
    plant, scene_graph = AddMultibodyPlant(MultibodyPlantConfig(time_step=1e-3), builder)
    body = plant.AddRigidBody("pad", SpatialInertia.SolidBoxWithMass(0.1, 0.1, 0.1, 0.1))
    block = plant.AddRigidBody("face", SpatialInertia.SolidBoxWithMass(1.0, 1.0, 1.0, 1.0))
    plant.RegisterCollisionGeometry(body, RigidTransform([0, 0, -pad.thickness / 2]), pad_geometry(pad), "pad",
                                    pad_properties(pad))
    friction = CoulombFriction(pad.mu_static, pad.mu_dynamic)
    properties = ProximityProperties()
    AddRigidHydroelasticProperties(properties)
    AddContactMaterial(friction=friction, properties=properties)
    plant.RegisterCollisionGeometry(block, RigidTransform(), Box(1.0, 1.0, 1.0), "face", properties)
    plant.Finalize()
    diagram = builder.Build()
    context = diagram.CreateDefaultContext()
    plant_context = plant.GetMyContextFromRoot(context)
    # The face z = -0.5 of the unit cube; the pad's face PROBE_DEPTH inside it, normal +z.
    plant.SetFreeBodyPose(plant_context, block, RigidTransform())
    plant.SetFreeBodyPose(plant_context, body, RigidTransform([0, 0, -0.5 + PROBE_DEPTH]))
    query = scene_graph.get_query_output_port().Eval(scene_graph.GetMyContextFromRoot(context))
    (surface,) = query.ComputeContactSurfaces(HydroelasticContactRepresentation.kPolygon)
    mesh, field = surface.poly_mesh_W(), surface.poly_e_MN()
    force = sum(mesh.area(f) * field.EvaluateCartesian(f, mesh.element_centroid(f))
                for f in range(surface.num_faces()))
    return force / PROBE_DEPTH, surface.num_faces()


def pad_stiffness(pad):
    """(k (N/m), contact polygons) of the pad pressed flat on a rigid face
    (cached by the pad's fields)."""
    return _probe(_pad_key(pad))


def start_squeeze(scenario):
    """λ₀, the squeeze of the first tick (N): ``controller.squeeze``'s value
    ("fixed"), its floor ("rule"), no squeeze ("none")."""
    q = scenario.controller.squeeze
    return {"fixed": q.value, "rule": q.floor}.get(q.mode, 0.0)


def check_on_face(index, arm, X_OP, size):
    """Raises ScenarioError unless the pad's centre lies on a face of the
    object's box (``object.size``) with its normal along the face's inward
    normal, and the pad lies inside the face."""
    field = f"arms[{index}].grasp"
    R = X_OP.rotation().matrix()
    n, p = R[:, 2], X_OP.translation()
    axis = int(np.argmax(np.abs(n)))
    half = np.asarray(size, dtype=float) / 2
    if abs(abs(n[axis]) - 1.0) > 1e-9:
        raise ScenarioError(f"{field}.orientation", arm.grasp.orientation or arm.grasp.angle,
                            f"a friction grasp's pad normal {np.round(n, 6).tolist()} must be along an axis "
                            "of the object's box")
    face = -np.sign(n[axis]) * half[axis]
    if abs(p[axis] - face) > FACE_TOLERANCE:
        raise ScenarioError(f"{field}.position", list(arm.grasp.position),
                            f"a friction grasp's pad centre must lie on the face {'xyz'[axis]} = {face:g} m of "
                            f"the object's box (object.size {list(size)}), not at {p[axis]:g} m")
    extent = (np.abs(R[:, 0]) + np.abs(R[:, 1])) * arm.grasp.pad.size / 2
    if arm.grasp.pad.shape == "cylinder":
        extent = (1.0 - np.abs(n)) * arm.grasp.pad.size / 2
    for u in range(3):
        if u != axis and abs(p[u]) + extent[u] > half[u] + 1e-12:
            raise ScenarioError(f"{field}.pad.size", arm.grasp.pad.size,
                                f"the pad reaches {abs(p[u]) + extent[u]:.4g} m along the object's "
                                f"{'xyz'[u]} from its centre, beyond the face's {half[u]:g} m")


def add_pad(plant, sensor, arm, X_CP):
    """Registers the pad's collision and visual geometry on the sensor body;
    returns its GeometryId."""
    pad = arm.grasp.pad
    X_SG = X_CP @ RigidTransform([0.0, 0.0, -pad.thickness / 2])
    geometry_id = plant.RegisterCollisionGeometry(sensor, X_SG, pad_geometry(pad), f"{arm.name}_pad",
                                                  pad_properties(pad))
    plant.RegisterVisualGeometry(sensor, X_SG, pad_geometry(pad), f"{arm.name}_pad_visual", PAD_COLOUR)
    return geometry_id


def make_faces_frictional(plant, scene_graph, body, friction):
    """The object body's collision geometries become rigid hydroelastic with
    ``friction`` (before the plant is finalized)."""
    for geometry_id in plant.GetCollisionGeometriesForBody(body):
        scene_graph.AssignRole(plant.get_source_id(), geometry_id, face_properties(friction), RoleAssign.kReplace)


def pad_model(scenario, index, X_OC, X_CP, geometry_id):
    """The PadModel of arm ``index``'s friction grasp (its face checked)."""
    arm = scenario.arms[index]
    pad = arm.grasp.pad
    X_OP = X_OC @ X_CP
    check_on_face(index, arm, X_OP, scenario.object.size)
    mu = combined_friction(pad.mu_dynamic, scenario.object.friction.mu_dynamic)
    shape = pad_shape(pad)
    k, _ = pad_stiffness(pad)
    return PadModel(X_CP=X_CP, X_OP=X_OP, mu=mu, mu_t=shape.torsional_coefficient(mu), shape=shape, stiffness=k,
                    press=start_squeeze(scenario) / k, geometry_id=geometry_id)


def pressed_grasp_frame(X_OC, pad):
    """X_OC moved δ₀ along the pad's inward normal: where the start's
    inverse kinematics puts the sensor frame."""
    n_C = pad.X_CP.rotation().matrix()[:, 2]
    return X_OC @ RigidTransform(RotationMatrix(), pad.press * n_C)


def AddPadMonitors(builder, model, object_body, sensor_bodies):
    """One PadMonitor per friction grasp (``model.pads``), its outputs
    exported (module docstring); ``sensor_bodies``: {arm: its wrist sensor body}."""
    plant = model.plant
    object_ids = plant.GetCollisionGeometriesForBody(object_body)
    for name, pad in model.pads.items():
        monitor = builder.AddNamedSystem(f"{name}.pad_monitor", PadMonitor(
            sensor_body_index=sensor_bodies[name].index(), object_body_index=object_body.index(), X_SP=pad.X_CP,
            pad_id=pad.geometry_id, object_ids=object_ids, mu=pad.mu, mu_t=pad.mu_t, pad=pad.shape))
        builder.Connect(plant.get_body_poses_output_port(), monitor.GetInputPort("body_poses"))
        builder.Connect(plant.get_contact_results_output_port(), monitor.GetInputPort("contact_results"))
        for port in PAD_PORTS:
            builder.ExportOutput(monitor.GetOutputPort(port), f"{name}.{port}")


def cone_rule(scenario, model, *, margin=1.0, floor=0.0, limit="ellipse"):
    """The SqueezeRule (systems/kawasaki/squeeze.py) on the station's pads,
    every arm's (by default the friction cones themselves: c = 1, no floor).

    Raises:
        ScenarioError: an arm is welded, or the pads cannot be squeezed
            along one internal direction (their normals' lines do not meet
            and balance).
    """
    welded = [i for i, arm in enumerate(scenario.arms) if arm.name not in model.pads]
    if welded:
        raise ScenarioError(f"arms[{welded[0]}].grasp.kind", scenario.arms[welded[0]].grasp.kind,
                            "the squeeze presses every arm's pad: must be 'friction'")
    pads = [model.pads[arm.name] for arm in scenario.arms]
    first = pads[0]
    try:
        return SqueezeRule([arm.grasp.position for arm in scenario.arms],
                           [pad.X_OP.rotation().matrix() for pad in pads], mu=first.mu, mu_t=first.mu_t,
                           margin=margin, floor=floor, pad=first.shape, limit=limit, task_space=model.task_space)
    except ValueError as e:
        raise ScenarioError("controller.squeeze.mode", scenario.controller.squeeze.mode, str(e)) from None


def squeeze_rule(scenario, model):
    """The SqueezeRule of ``controller.squeeze`` (its margin, floor and
    limit), or None when the squeeze is "none"."""
    q = scenario.controller.squeeze
    if q.mode == "none":
        return None
    return cone_rule(scenario, model, margin=q.margin, floor=q.floor, limit=q.limit)
