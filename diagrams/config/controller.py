"""The controller section of the scenario (``controller``): ``type`` selects a
controller of the registry (``diagrams/controllers/registry.py``); each controller's
parameters live in the section named after it (``controller.kawasaki``, or
``controller.<name>`` for a controller a user registers) beside the shared
``control_period`` and ``internal_force``.

The sections are typed by the registry: each entry carries its configuration
dataclass (written beside the controller: diagrams/controllers/hold.py,
controllers/kawasaki/config.py, controllers/choi/config.py, with the lists of
their allowed values) and its own validation, and the loader
(``diagrams/run/scenarios.py``) reads ``controller.<name>`` into it, every
registered controller's section starting from its dataclass's defaults. A
``Scenario()`` made in code, without the loader, has no sections.

A field whose length is set by the task space says so in its metadata
(``size``: the task space's attribute, systems/common/task_space.py); the
loader's messages and the sections' checks read it.
"""

import dataclasses as dc

# Metadata of a list field with one entry per task-space direction (m) or
# per entry of the object's parameter vector sigma_o.
M_ENTRIES = {"size": "m"}
SIGMA_O_ENTRIES = {"size": "sigma_o_size"}


# The values of ``controller.squeeze.mode`` and ``.limit`` (systems/kawasaki/squeeze.py's LIMITS).
SQUEEZE_MODES = ("none", "fixed", "rule")


@dc.dataclass
class SqueezeConfig:
    # The internal force f_int^d = lambda e that holds a friction grasp (K 17;
    # docs/friction_grasp.md): every pad pushed along its inward normal by
    # lambda, along a direction fixed in the object. "none": no squeeze (f_int^d is
    # `internal_force`, as for welds); "fixed": lambda = `value`; "rule": the
    # smallest lambda that keeps every pad within `margin` of its friction
    # limits for the desired object wrench, at least `floor`
    # (systems/kawasaki/squeeze.py), each tick for Kawasaki et al., once at
    # the start for the hold controller. The pads start pressed with the
    # squeeze of the first tick (`value`, or `floor`).
    mode: str = "none"
    # lambda (N) of "fixed".
    value: float = 0.0
    # c in (0, 1] of "rule": the pads' coefficients scaled by it.
    margin: float = 0.8
    # lambda_0 (N) of "rule": the least squeeze, for the loads the desired
    # wrench does not know (an object mass still being learned).
    floor: float = 0.0
    # "ellipse" (the tangential and torsional loads together, Howe &
    # Cutkosky's limit surface) or "separate" (one at a time).
    limit: str = "ellipse"


@dc.dataclass
class ControllerConfig:
    # Which controller: a name in the controller registry
    # (diagrams/controllers/registry.py): "none" (zero torque), "hold" (gravity and
    # object-weight compensation, static force distribution), "kawasaki"
    # (K), "choi" (C), or one a user registered. Its parameters are in the
    # section of the same name.
    type: str = "hold"
    # Control period (s) of the discrete controllers (the experiment's 0.5 ms).
    control_period: float = 5e-4
    # Desired internal force f_int^d (K 17) per arm, (f_x, f_z, n) keyed by
    # arm name; "all" applies to every arm not named; an arm not given has
    # none. Only its part in the null space of W acts.
    internal_force: dict[str, list[float]] = dc.field(default_factory=dict, metadata=M_ENTRIES)
    # The squeeze of friction grasps (arms[i].grasp.kind: friction).
    squeeze: SqueezeConfig = dc.field(default_factory=SqueezeConfig)
    # The controllers' own sections, {name: its configuration dataclass},
    # written inline in YAML (``controller.kawasaki: {rho: 50}``) and read as
    # attributes (``scenario.controller.kawasaki.rho``). The shipped ones:
    # ``hold`` (the hold controller), ``kawasaki`` (the Kawasaki et al.
    # controllers, K 13-29), ``choi`` (Choi's decoupling controller, C 8-12,
    # systems/choi/controller.py).
    sections: dict = dc.field(default_factory=dict, metadata={"sections": True})

    def __getattr__(self, name):
        # Only called for what is not an attribute: a section, by its name.
        # (Reads __dict__ directly: copy and pickle call this on an object
        # not yet initialized.)
        sections = self.__dict__.get("sections")
        if sections is not None and not name.startswith("__") and name in sections:
            return sections[name]
        raise AttributeError(f"'controller' has no field or section '{name}'"
                             + (f" (sections: {', '.join(sections)})" if sections is not None else ""))

    def __setattr__(self, name, value):
        if name not in self.__dataclass_fields__ and name in self.__dict__.get("sections", {}):
            self.sections[name] = value
        else:
            object.__setattr__(self, name, value)
