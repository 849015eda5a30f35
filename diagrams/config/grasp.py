"""How each arm holds the object (``arms[i].grasp``) and the object's own
friction (``object.friction``): a weld, or a friction pad pressed against a
face (docs/friction_grasp.md).

A ``weld`` grasp is a SAP weld constraint between the wrist sensor body and
the object at the grasp frame (today's, the default). A ``friction`` grasp is
a compliant-hydroelastic pad on the wrist sensor body, its contact face at
the grasp frame's origin, pressed against the object's face, which is rigid
hydroelastic; nothing else holds the object. Drake combines the pad's and
the face's coefficients as 2 mu_1 mu_2 / (mu_1 + mu_2) and their relaxation
times as tau_1 + tau_2 (the pair's).
"""

import dataclasses as dc

from coopmanip.diagrams.config.checks import finite_nonnegative, finite_positive, one_of, require

# The values of ``arms[i].grasp.kind``.
GRASP_KINDS = ("weld", "friction")
# The values of ``arms[i].grasp.pad.shape``.
PAD_SHAPES = ("cylinder", "box")
# The plant's contact models under which the pads are hydroelastic.
HYDROELASTIC_MODELS = ("hydroelastic", "hydroelastic_with_fallback")


@dc.dataclass
class PadConfig:
    # "cylinder" (a disk face: the torsional limit 2 mu a / 3 the same about
    # every axis) or "box" (a square face; SAP's few large polygons on it
    # resist less torsion than the square's formula, docs/friction_grasp.md).
    shape: str = "cylinder"
    # Diameter (cylinder) or side (box) of the contact face (m).
    size: float = 0.08
    # Thickness along the normal (m): the pad's compliant layer.
    thickness: float = 0.02
    # Hydroelastic modulus (Pa): 1 MPa, a firm rubber (normal stiffness about
    # 4.8e5 N/m for the 80 mm disk).
    hydroelastic_modulus: float = 1.0e6
    # Drake's mesh resolution hint (m) for the cylinder's pressure field
    # (a box pad's mesh does not depend on it): the number of contact
    # polygons, and so the cost per tick and the torsional limit's accuracy.
    resolution_hint: float = 0.02
    # SAP's relaxation time (s) of the pad; the object's face adds its own
    # (object.friction.relaxation_time) for the pair.
    relaxation_time: float = 0.02
    # Coulomb friction of the pad. SAP reads mu_dynamic alone, so the two
    # must be equal (a larger static one would promise a grip the plant does
    # not give).
    mu_static: float = 0.5
    mu_dynamic: float = 0.5


@dc.dataclass
class GraspConfig:
    # Grasp point C_i in the object frame, p_oci^O of docs/conventions.md, in
    # metres: planar (x, z); spatial (x, y, z). A friction grasp's lies on a
    # face of the object's box (the pad's centre).
    position: list[float] = dc.field(default_factory=lambda: [-0.022, 0.0])
    # Planar: angle (rad) of the wrist sensor frame relative to the object
    # frame: 0 for a hand whose last link points along +x of the object, pi
    # for one pointing along -x. Spatial: must be 0 (see `orientation`).
    angle: float = 0.0
    # Spatial: orientation of the grasp frame (the wrist sensor frame, tool z
    # axis into the object) in the object frame, roll-pitch-yaw (rad; Drake's
    # RollPitchYaw, R = R_z(yaw) R_y(pitch) R_x(roll)). Planar: empty.
    orientation: list[float] = dc.field(default_factory=list)
    # "weld" (a weld constraint at the grasp frame) or "friction" (the pad
    # below, pressed against the face; the squeeze is controller.squeeze).
    kind: str = "weld"
    # The friction grasp's pad (unused by a weld).
    pad: PadConfig = dc.field(default_factory=PadConfig)


@dc.dataclass
class ObjectFrictionConfig:
    # Coulomb friction of the object's faces (its collision box), met by the
    # friction pads; equal, as the pads' (PadConfig).
    mu_static: float = 0.5
    mu_dynamic: float = 0.5
    # SAP's relaxation time (s) of the faces, added to the pad's for the
    # pair; 0: the pad's alone sets it.
    relaxation_time: float = 0.0


def combined_friction(mu_1, mu_2):
    """Drake's combination of two geometries' friction coefficients:
    2 mu_1 mu_2 / (mu_1 + mu_2)."""
    return 2.0 * mu_1 * mu_2 / (mu_1 + mu_2)


def _same_pads(arms):
    """The first arm whose pad differs from arms[0]'s, or None."""
    first = arms[0].grasp.pad
    return next((i for i, arm in enumerate(arms) if arm.grasp.pad != first), None)


def validate_grasps(scenario, *, squeeze_modes, squeeze_limits):
    """Raises ScenarioError naming the first field of the grasps, the
    object's friction or ``controller.squeeze`` that cannot run. Whether a
    friction grasp's pad lies on a face, inside it, is the station's to check
    (diagrams/station/pads.py: it knows the pad's frame)."""
    s = scenario
    friction = []
    for i, arm in enumerate(s.arms):
        g = arm.grasp
        one_of(f"arms[{i}].grasp.kind", g.kind, GRASP_KINDS)
        if g.kind != "friction":
            continue
        friction.append(i)
        p, prefix = g.pad, f"arms[{i}].grasp.pad"
        one_of(f"{prefix}.shape", p.shape, PAD_SHAPES)
        for name in ("size", "thickness", "hydroelastic_modulus", "resolution_hint", "mu_dynamic"):
            finite_positive(f"{prefix}.{name}", getattr(p, name))
        finite_nonnegative(f"{prefix}.relaxation_time", p.relaxation_time)
        require(p.mu_static == p.mu_dynamic, f"{prefix}.mu_static", p.mu_static,
                f"must equal mu_dynamic = {p.mu_dynamic:g} (SAP, the plant's solver, reads mu_dynamic alone)")
    if friction:
        f = s.object.friction
        finite_positive("object.friction.mu_dynamic", f.mu_dynamic)
        require(f.mu_static == f.mu_dynamic, "object.friction.mu_static", f.mu_static,
                f"must equal mu_dynamic = {f.mu_dynamic:g} (SAP reads mu_dynamic alone)")
        finite_nonnegative("object.friction.relaxation_time", f.relaxation_time)
        require(s.plant.contact_model in HYDROELASTIC_MODELS, "plant.contact_model", s.plant.contact_model,
                f"a friction grasp's pads are hydroelastic: must be one of {HYDROELASTIC_MODELS}")
    q = s.controller.squeeze
    one_of("controller.squeeze.mode", q.mode, squeeze_modes)
    one_of("controller.squeeze.limit", q.limit, squeeze_limits)
    finite_nonnegative("controller.squeeze.value", q.value)
    finite_nonnegative("controller.squeeze.floor", q.floor)
    require(isinstance(q.margin, (int, float)) and 0 < q.margin <= 1, "controller.squeeze.margin", q.margin,
            "must be in (0, 1]")
    if q.mode == "none":
        return
    welded = [i for i in range(len(s.arms)) if i not in friction]
    require(not welded, "controller.squeeze.mode", q.mode,
            f"squeezes every arm's pad: arms[{welded[0] if welded else 0}].grasp.kind must be 'friction'")
    other = _same_pads(s.arms)
    require(other is None, f"arms[{other}].grasp.pad", "(differs from arms[0]'s)",
            "the squeeze rule holds one pad and one friction coefficient: every arm's pad must be the same")
    require(not s.controller.internal_force, "controller.internal_force", s.controller.internal_force,
            f"must be empty with controller.squeeze.mode: {q.mode} (the squeeze is the internal force)")
