"""The meshcat replay's scene, set from the log after the run (no cost to the control loop).

The MeshcatVisualizer has sent the scene graph (the arms, the UR5's meshes
included, and the object); ``decorate_replay`` then sets, in either task
space and from the scene itself:

- colours: each arm's geometry that its model leaves uncoloured (no
  ``phong/diffuse``: the UR5's meshes) in that arm's colour, the object in
  its own, as meshcat ``color`` properties on the visualizer's paths;
- the floor: meshcat's grid hidden (in headless Chromium it drew only a few
  far lines, at the upper left of the spatial replay instead of under the
  robots: docs/figures/README.md) and a slab with lines in its place, its
  top 1 mm under the lowest point of the arms' geometry over the run (their
  bases' undersides);
- the paths of the object's centre, desired (``object.position_desired``,
  when the controller logs one) and actual, both raised by one height so
  that they lie above the object at every sample (its centre's path is
  inside it), with a marker at the raised actual centre, animated;
- each arm's measured wrist force as an arrow at its grasp point, animated;
- the camera: aimed at the centre of the cell's bounding box (the arms'
  and the object's geometry at sampled times, and the raised paths), from
  the distance at which those points fill a 4:3 view
  (diagrams/station/viewer.py, ``camera_pose``).
"""

import itertools
import math

import numpy as np
from pydrake.geometry import Box, Capsule, Cylinder, Ellipsoid, Rgba, Role, Sphere
from pydrake.math import RigidTransform, RotationMatrix

from coopmanip.diagrams.config.scenario import task_space_of
from coopmanip.diagrams.station.viewer import frame_camera

# The MeshcatVisualizer's root path (MeshcatVisualizerParams' default
# prefix, which diagrams/run/build.py keeps) and the overlays' root.
VISUALIZER_PATH = "/drake/visualizer"
OVERLAY_PATH = "/drake/overlay"
# Arm colours in arm order, for the geometry an arm model leaves uncoloured.
# The meshes' Phong shading lightens them: these are darker than the planar
# arm models' own colours, which they echo.
ARM_COLOURS = (Rgba(0.1, 0.3, 0.7, 1.0), Rgba(0.7, 0.18, 0.12, 1.0), Rgba(0.2, 0.5, 0.2, 1.0),
               Rgba(0.45, 0.25, 0.6, 1.0))
OBJECT_COLOUR = Rgba(0.15, 0.7, 0.7, 1.0)
DESIRED_PATH_COLOUR = Rgba(0.05, 0.05, 0.05, 1.0)
ACTUAL_PATH_COLOUR = Rgba(0.1, 0.6, 0.25, 1.0)
ARROW_COLOUR = Rgba(0.85, 0.1, 0.6, 0.9)
FLOOR_COLOUR = Rgba(0.86, 0.86, 0.83, 1.0)
FLOOR_LINE_COLOUR = Rgba(0.55, 0.55, 0.55, 1.0)
# The floor's top sits this far under the arms' lowest point (m), and the
# slab is this thick.
FLOOR_GAP_M, FLOOR_THICKNESS_M = 1e-3, 2e-3
# The raised paths clear the object's top by this fraction of its bounding
# radius; the marker's radius is this fraction of it.
PATH_CLEARANCE, MARKER_SIZE = 0.1, 0.08
# An arm's arrow is this many object radii long at the 99th percentile of
# its force over the run, and this many thick.
ARROW_RADII, ARROW_THICKNESS = 1.5, 0.04
# Meshcat's axes at the world origin, as a fraction of the cell's size.
AXES_FRACTION = 0.25
# A mesh (extent unknown) is framed as a cube of half-side this fraction of
# its arm's reach: 0.06 m for a UR5, about the radius of its links.
MESH_FRACTION = 0.1
# Poses sampled over the run for the cell's extent and the floor.
_EXTENT_SAMPLES = 9


def decorate_replay(meshcat, animation, log, scenario, model, *, frame_period):
    """Colours, floor, paths, arrows and camera of the replay (module
    docstring); ``model`` is the run's StationModel, ``animation`` the
    visualizer's recording. Returns what it set: {"coloured": {path: rgba},
    "floor_top_z", "path_lift_m", "camera", "target", "cell": (lo, hi)}."""
    task_space = task_space_of(scenario)
    poses = task_space.poses(log["object.state_estimated"])
    samples = np.unique(np.linspace(0, len(poses) - 1, _EXTENT_SAMPLES).astype(int))
    positions = [logged_positions(model, log, j) for j in samples]
    object_points = np.vstack([object_geometry_points(model, task_space.world_pose(poses[j])) for j in samples])
    # The floor under the geometry the scene describes; the view around the
    # meshes' guessed extent too.
    floor_top = float(np.vstack([arm_geometry_points(model, q) for q in positions])[:, 2].min()) - FLOOR_GAP_M
    arm_points = np.vstack([arm_geometry_points(model, q, mesh_fraction=MESH_FRACTION) for q in positions])

    actual = task_space.world_positions(poses)
    desired = log.get("object.position_desired")
    desired = None if desired is None else task_space.world_positions(desired)
    radius = object_radius(model)
    lowest = min(actual[:, 2].min(), np.inf if desired is None else desired[:, 2].min())
    lift = float(object_points[:, 2].max() - lowest + PATH_CLEARANCE * radius)
    up = np.array([0.0, 0.0, lift])

    coloured = colour_scene(meshcat, scenario, model)
    cell = np.vstack([arm_points, object_points, actual + up] + ([] if desired is None else [desired + up]))
    lo, hi = cell.min(axis=0), cell.max(axis=0)
    draw_floor(meshcat, lo, hi, floor_top)
    draw_paths(meshcat, actual + up, None if desired is None else desired + up)
    animate_marker(meshcat, animation, log["time"], actual + up, MARKER_SIZE * radius, frame_period)
    animate_wrench_arrows(meshcat, animation, log, scenario, model, ARROW_RADII * radius, ARROW_THICKNESS * radius,
                          frame_period)
    # Meshcat's axes (0.5 m long) scaled to a quarter of the cell's size.
    meshcat.SetTransform("/Axes", np.diag([*[AXES_FRACTION * np.max(hi - lo) / 0.5] * 3, 1.0]))
    camera, target = frame_camera(meshcat, cell)
    return {"coloured": coloured, "floor_top_z": floor_top, "path_lift_m": lift, "camera": camera,
            "target": target, "cell": (lo, hi)}


def frame_start(meshcat, scenario, model):
    """Aims ``meshcat``'s camera at the cell as it starts (the arms at their
    initial positions, the object at its initial pose): the live view's
    framing before a run. Returns (camera, target)."""
    task_space = task_space_of(scenario)
    X_WO = task_space.world_pose(np.asarray(scenario.object.initial_pose, dtype=float))
    points = np.vstack([arm_geometry_points(model, model.initial_positions, mesh_fraction=MESH_FRACTION),
                        object_geometry_points(model, X_WO)])
    return frame_camera(meshcat, points)


def shape_corners(shape, unknown=0.0):
    """Points (n, 3) in the geometry's frame whose convex hull holds
    ``shape``: its bounding box's corners; for a mesh, whose extent is in
    its file (Drake's hull reads no COLLADA, the UR5's format), the corners
    of a cube of half-side ``unknown`` about the frame's origin."""
    if isinstance(shape, Box):
        half = np.asarray(shape.size()) / 2
    elif isinstance(shape, Cylinder):
        half = np.array([shape.radius(), shape.radius(), shape.length() / 2])
    elif isinstance(shape, Capsule):
        half = np.array([shape.radius(), shape.radius(), shape.length() / 2 + shape.radius()])
    elif isinstance(shape, Sphere):
        half = np.full(3, shape.radius())
    elif isinstance(shape, Ellipsoid):
        half = np.array([shape.a(), shape.b(), shape.c()])
    else:
        half = np.full(3, float(unknown))
    return np.array(list(itertools.product(*[(-h, h) for h in half])))


def _illustration(model, instance):
    """(body, geometry id) of every illustration geometry of ``instance``."""
    plant, inspector = model.plant, model.scene_graph.model_inspector()
    for index in plant.GetBodyIndices(instance):
        frame = plant.GetBodyFrameIdIfExists(index)
        if frame is None:
            continue
        for geometry in inspector.GetGeometries(frame, Role.kIllustration):
            yield plant.get_body(index), geometry


def _geometry_points(model, instance, X_WB_of, unknown=0.0):
    """World points of ``instance``'s illustration geometry, the body poses
    given by ``X_WB_of(body)`` (``unknown``: ``shape_corners``')."""
    inspector = model.scene_graph.model_inspector()
    points = []
    for body, geometry in _illustration(model, instance):
        X_WG = X_WB_of(body) @ inspector.GetPoseInFrame(geometry)
        points.append((X_WG.rotation().matrix() @ shape_corners(inspector.GetShape(geometry), unknown).T).T
                      + X_WG.translation())
    return np.vstack(points) if points else np.zeros((0, 3))


def logged_positions(model, log, j):
    """{arm: q} of log sample ``j``."""
    return {arm: log[f"{arm}.state_estimated"][j, :model.plant.num_positions(instance)]
            for arm, instance in model.arm_instances.items()}


def arm_geometry_points(model, positions, *, mesh_fraction=0.0):
    """World points of every arm's geometry at joint positions
    ``positions`` = {arm: q} (set in a context of the station's plant); a
    mesh counts as a cube of half-side ``mesh_fraction`` times its arm's
    reach (the largest distance of a body origin from the base's)."""
    plant = model.plant
    context = plant.CreateDefaultContext()
    for arm, instance in model.arm_instances.items():
        plant.SetPositions(context, instance, positions[arm])
    points = []
    for instance in model.arm_instances.values():
        origins = np.array([plant.EvalBodyPoseInWorld(context, plant.get_body(index)).translation()
                            for index in plant.GetBodyIndices(instance)])
        reach = float(np.linalg.norm(origins - origins[0], axis=1).max())
        points.append(_geometry_points(model, instance, lambda body: plant.EvalBodyPoseInWorld(context, body),
                                       mesh_fraction * reach))
    return np.vstack(points)


def object_geometry_points(model, X_WO):
    """World points of the object's geometry at its pose X_WO."""
    return _geometry_points(model, model.object_instance, lambda body: X_WO)


def object_radius(model):
    """The largest distance of the object's geometry from its frame's origin."""
    return float(np.linalg.norm(object_geometry_points(model, RigidTransform()), axis=1).max())


def geometry_path(inspector, geometry):
    """The meshcat path the MeshcatVisualizer draws ``geometry`` at: its
    frame's and its own scoped names, "::" turned into "/"."""
    frame = inspector.GetFrameId(geometry)
    return f"{VISUALIZER_PATH}/{inspector.GetName(frame)}/{inspector.GetName(geometry)}".replace("::", "/")


def colour_scene(meshcat, scenario, model):
    """Sets each arm's uncoloured geometry to its ARM_COLOURS entry and the
    object's to OBJECT_COLOUR; returns {path: rgba list} of what it set."""
    inspector = model.scene_graph.model_inspector()
    coloured = {}
    targets = [(model.arm_instances[arm.name], ARM_COLOURS[i % len(ARM_COLOURS)], True)
               for i, arm in enumerate(scenario.arms)] + [(model.object_instance, OBJECT_COLOUR, False)]
    for instance, colour, only_uncoloured in targets:
        for _, geometry in _illustration(model, instance):
            props = inspector.GetIllustrationProperties(geometry)
            if only_uncoloured and props is not None and props.HasProperty("phong", "diffuse"):
                continue
            # On the geometry's own path: recording.html sets a node's
            # properties before it creates its children's objects, so a
            # colour set on an arm's root would reach none of its meshes.
            path = geometry_path(inspector, geometry)
            if meshcat.HasPath(path):
                rgba = [colour.r(), colour.g(), colour.b(), colour.a()]
                meshcat.SetProperty(path, "color", rgba)
                coloured[path] = rgba
    return coloured


def _grid_step(size):
    """A round line spacing (1, 2 or 5 times a power of ten, m) giving about
    ten lines over ``size``."""
    raw = size / 10
    power = 10 ** math.floor(math.log10(raw))
    return min((k * power for k in (1, 2, 5, 10)), key=lambda step: abs(step - raw))


def draw_floor(meshcat, lo, hi, top):
    """A slab with grid lines, its top at ``top``, under the cell's box
    (lo, hi) with a quarter of its widest horizontal side to spare on each
    side. (Not wider: a floor reaching behind the camera lost its lines
    toward the camera in headless Chromium's renderer.)"""
    meshcat.SetProperty("/Grid", "visible", False)
    centre = (lo[:2] + hi[:2]) / 2
    half = (hi[:2] - lo[:2]) / 2 + 0.25 * np.max(hi[:2] - lo[:2])
    meshcat.SetObject(f"{OVERLAY_PATH}/floor/slab", Box(2 * half[0], 2 * half[1], FLOOR_THICKNESS_M), FLOOR_COLOUR)
    meshcat.SetTransform(f"{OVERLAY_PATH}/floor/slab",
                         RigidTransform([centre[0], centre[1], top - FLOOR_THICKNESS_M / 2]))
    step = _grid_step(2 * half.max())
    z = top + FLOOR_GAP_M / 2
    start, end = [], []
    for axis in (0, 1):
        other = 1 - axis
        for offset in np.arange(-half[axis] + (half[axis] % step), half[axis] + 1e-9, step):
            a, b = np.empty(3), np.empty(3)
            a[axis] = b[axis] = centre[axis] + offset
            a[other], b[other] = centre[other] - half[other], centre[other] + half[other]
            a[2] = b[2] = z
            start.append(a)
            end.append(b)
    meshcat.SetLineSegments(f"{OVERLAY_PATH}/floor/lines", np.array(start).T, np.array(end).T, 1.0,
                            FLOOR_LINE_COLOUR)


def draw_paths(meshcat, actual, desired=None):
    """The actual and (if given) desired paths, N x 3 world points each."""
    meshcat.SetLine(f"{OVERLAY_PATH}/object_path", np.asarray(actual).T, 2.0, ACTUAL_PATH_COLOUR)
    if desired is not None:
        meshcat.SetLine(f"{OVERLAY_PATH}/desired_path", np.asarray(desired).T, 2.0, DESIRED_PATH_COLOUR)


def _frame_samples(t, frame_period):
    """(frame time, log index) at every frame of the recording."""
    times = np.arange(0.0, t[-1] + 1e-9, frame_period)
    return zip(times, np.minimum(np.searchsorted(t, times), len(t) - 1))


def animate_marker(meshcat, animation, t, points, radius, frame_period):
    """A sphere that moves along ``points`` (N x 3) with the log's time."""
    path = f"{OVERLAY_PATH}/object_marker"
    meshcat.SetObject(path, Sphere(radius), ACTUAL_PATH_COLOUR)
    for time, j in _frame_samples(t, frame_period):
        animation.SetTransform(animation.frame(time), path, RigidTransform(points[j]))


def grasp_points_and_forces(log, scenario, model, arm, j):
    """(grasp point, force) of ``arm`` in the world at log sample ``j``: the
    grasp frame X_OC on the logged object pose, and the force part of its
    measured wrench."""
    task_space = task_space_of(scenario)
    X_WO = task_space.world_pose(task_space.poses(log["object.state_estimated"][j]))
    point = (X_WO @ model.grasp_frames[arm]).translation()
    force = task_space.to_drake_spatial_force(log[f"{arm}.wrench_measured"][j]).translational()
    return point, force


def animate_wrench_arrows(meshcat, animation, log, scenario, model, length, radius, frame_period):
    """One arrow (a cylinder of ``radius``) per arm from its grasp point
    along its measured force, ``length`` long at the 99th percentile of
    that force over the run."""
    task_space = task_space_of(scenario)
    t = log["time"]
    for arm in scenario.arm_names():
        forces = [task_space.to_drake_spatial_force(F).translational() for F in log[f"{arm}.wrench_measured"]]
        typical = float(np.percentile(np.linalg.norm(forces, axis=1), 99))
        scale = length / typical if typical > 0 else 0.0
        path = f"{OVERLAY_PATH}/wrench/{arm}"
        # A unit cylinder along z, scaled to the force's length per frame.
        meshcat.SetObject(f"{path}/shaft", Cylinder(radius, 1.0), ARROW_COLOUR)
        meshcat.SetTransform(f"{path}/shaft", RigidTransform([0, 0, 0.5]))
        for time, j in _frame_samples(t, frame_period):
            point, f = grasp_points_and_forces(log, scenario, model, arm, j)
            magnitude = np.linalg.norm(f)
            R = RotationMatrix.MakeFromOneVector(f if magnitude > 1e-9 else [0, 0, 1.0], 2)
            frame = animation.frame(time)
            animation.SetTransform(frame, path, RigidTransform(R, point))
            # Scaling the parent stretches the shaft from the grasp point.
            animation.SetProperty(frame, path, "scale", [1.0, 1.0, float(max(magnitude * scale, 1e-6))])
