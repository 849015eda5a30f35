"""The checks every validation of a scenario's values is written with: the
generic sections' (``diagrams/config/validation.py``) and each controller's
own (its registry entry's ``validate``, a user's controller included).

Each raises ``ScenarioError`` naming the field by its dotted path, the value
and what it must be.
"""

import dataclasses as dc
import math

import numpy as np

from coopmanip.diagrams.config.errors import ScenarioError

# The key of a per-arm map that applies to every arm not named in it.
EVERY_ARM = "all"


def require(condition, field, value, why):
    if not condition:
        raise ScenarioError(field, value, why)


def finite_positive(field, value):
    require(isinstance(value, (int, float)) and math.isfinite(value) and value > 0, field, value,
            "must be a finite number > 0")


def finite_nonnegative(field, value):
    require(isinstance(value, (int, float)) and math.isfinite(value) and value >= 0, field, value,
            "must be a finite number >= 0")


def vector(field, value, size, *, positive=False, nonnegative=False, why=""):
    """``value`` is a list of ``size`` finite numbers (> 0, >= 0 if asked);
    ``size`` None: of any length but empty (one per joint of an arm the
    loader does not know: checked against it when the station is built)."""
    require(isinstance(value, (list, tuple, np.ndarray)), field, value, "must be a list")
    if size is None:
        require(len(value) >= 1, field, value, "must have at least one entry" + (f" {why}" if why else ""))
    else:
        require(len(value) == size, field, value, f"must have {size} entries" + (f" {why}" if why else ""))
    require(all(math.isfinite(v) for v in value), field, value, "entries must be finite")
    if positive:
        require(all(v > 0 for v in value), field, value, "entries must be > 0")
    if nonnegative:
        require(all(v >= 0 for v in value), field, value, "entries must be >= 0")


def per_arm_map(field, mapping, names, size, *, nonnegative=False, why=""):
    """A map keyed by arm name (or EVERY_ARM) of ``size``-vectors (None: any length, ``vector``)."""
    for key, value in mapping.items():
        require(key == EVERY_ARM or key in names, f"{field}.{key}", value,
                f"is not an arm (arms: {', '.join(names)}; '{EVERY_ARM}' for every arm not named)")
        vector(f"{field}.{key}", value, size, nonnegative=nonnegative, why=why)


def one_of(field, value, allowed):
    require(value in allowed, field, value, f"must be one of {tuple(allowed)}")


def task_space_length(config, name, task_space):
    """The length ``task_space`` gives field ``name`` of the dataclass
    ``config``: the task-space attribute its metadata ``size`` names (m,
    sigma_o_size; diagrams/config/controller.py)."""
    field = {f.name: f for f in dc.fields(config)}[name]
    return getattr(task_space, field.metadata["size"])
