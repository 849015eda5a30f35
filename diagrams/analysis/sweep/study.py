"""The study file: its schema (``Study``, ``Parameter``, ``Criterion``) and
its validation, which names the first field that cannot run.

A study names a base scenario, distributions over scenario fields (sampled
by ``coopmanip.diagrams.analysis.sweep.sampling``), what one sample runs (its
``kind``) and the criteria of a sample's success.
"""

import dataclasses as dc
import math
import re
from pathlib import Path

import yaml
from pydrake.common.yaml import yaml_load_typed

from coopmanip.diagrams.analysis.sweep.kinds import KINDS, resolve_kind
from coopmanip.diagrams.analysis.sweep.sampling import FIELD_PATH
from coopmanip.diagrams.config.errors import StudyError

DISTRIBUTIONS = ("uniform", "normal", "choice", "grid")


@dc.dataclass
class Parameter:
    # The scenario field to sample: a path such as "object.mass",
    # "controller.kawasaki.arm_gain[0]", "arms[1].grasp.position[0]" or
    # "sensors.wrench_bias.arm_a[1]" (per-arm maps are keyed by arm name).
    field: str = ""
    # Further fields that take the same value (e.g. both entries of a gain).
    also: list[str] = dc.field(default_factory=list)
    # "uniform" (low, high), "normal" (mean, std), "choice" (values, optional
    # weights), "grid" (values, or low, high, count). Grid parameters span a
    # Cartesian product; the random ones are drawn afresh at each grid point.
    distribution: str = ""
    # Bounds of "uniform", and of a "grid" given by count.
    low: float | None = None
    high: float | None = None
    # "uniform" and a counted "grid" evenly in log(value) instead (low > 0).
    log: bool = False
    # Number of points of a "grid" from low to high (ends included).
    count: int = 0
    # Mean and standard deviation of "normal".
    mean: float | None = None
    std: float | None = None
    # The values of "choice" or "grid": numbers, booleans or strings (a
    # string that reads as a number is taken as the number).
    values: list[float | int | bool | str] = dc.field(default_factory=list)
    # Relative probabilities of the "choice" values; empty means equal.
    weights: list[float] = dc.field(default_factory=list)

    def fields(self):
        return [self.field, *self.also]


@dc.dataclass
class Criterion:
    # A metric of the result (a column name; "name[-1]" is the last entry of a
    # list); booleans count as 0 and 1.
    metric: str = ""
    # The sample succeeds only if min <= metric <= max (either may be left out).
    min: float | None = None
    max: float | None = None


@dc.dataclass
class Study:
    # Name of the study; the default output folder is out/sweeps/{name}.
    # Empty means the study file's stem.
    name: str = ""
    # What the study asks, for the reader.
    description: str = ""
    # What one sample runs: a registered kind, "simulate" (a run's summary)
    # or "stability" (Choi's stability analysis), or, for a function of your
    # own package taking a Scenario and returning a dict of metrics,
    # "package.module:function" (docs/studies.md).
    kind: str = "simulate"
    # The base scenario: a shipped name, or a file (relative to the study
    # file); neither means the default scenario.
    scenario: str = ""
    scenario_file: str = ""
    # YAML applied to the base scenario before the sampled values.
    scenario_text: str = ""
    # Seed of the study; sample i's seed depends on it and i only.
    seed: int = 0
    # Random draws per grid point (the number of samples without grids).
    samples: int = 1
    # The sampled fields.
    parameters: list[Parameter] = dc.field(default_factory=list)
    # Metrics drawn against each swept field; empty means those of `success`.
    metrics: list[str] = dc.field(default_factory=list)
    # A sample succeeds when it ran and meets every criterion.
    success: list[Criterion] = dc.field(default_factory=list)


def load_study(filename):
    """Loads and validates a study file; raises StudyError naming the field."""
    filename = Path(filename)
    if not filename.is_file():
        raise StudyError("study", str(filename), "no such file")
    try:
        study = yaml_load_typed(schema=Study, filename=str(filename))
    except (RuntimeError, TypeError, ValueError, yaml.YAMLError) as e:
        raise StudyError("yaml", str(filename), str(e)) from None
    if not study.name:
        study.name = filename.stem
    if study.scenario_file and not Path(study.scenario_file).is_absolute():
        study.scenario_file = str((filename.parent / study.scenario_file).resolve())
    for p in study.parameters:
        p.values = [_number_or_text(v) for v in p.values]
    validate_study(study)
    return study


def _number_or_text(value):
    # YAML 1.1 reads "1e-3" as a string; a study means the number.
    if isinstance(value, str):
        try:
            return float(value)
        except ValueError:
            return value
    return value


def require(condition, field, value, why):
    """Raises StudyError(field, value, why) unless ``condition``."""
    if not condition:
        raise StudyError(field, value, why)


def validate_study(study):
    """Raises StudyError naming the first study field whose value cannot run."""
    require(re.fullmatch(r"[\w.-]+", study.name), "name", study.name, "letters, digits, '_', '.', '-' only")
    require(study.kind, "kind", study.kind, f"must name a kind ({', '.join(KINDS)})")
    try:
        resolve_kind(study.kind)
    except (ValueError, ImportError, AttributeError) as e:
        raise StudyError("kind", study.kind, str(e) if isinstance(e, ValueError)
                         else f"cannot be imported ({e})") from None
    require(not (study.scenario and study.scenario_file), "scenario", (study.scenario, study.scenario_file),
            "give a scenario name or a scenario_file, not both")
    require(isinstance(study.seed, int) and study.seed >= 0, "seed", study.seed, "must be a whole number >= 0")
    require(isinstance(study.samples, int) and study.samples >= 1, "samples", study.samples,
            "must be a whole number >= 1")
    seen = set()
    for i, p in enumerate(study.parameters):
        _validate_parameter(f"parameters[{i}]", p)
        for field in p.fields():
            require(field not in seen, f"parameters[{i}].field", field, "is sampled twice")
            seen.add(field)
    for i, name in enumerate(study.metrics):
        require(bool(name), f"metrics[{i}]", name, "must name a metric")
    for i, c in enumerate(study.success):
        require(bool(c.metric), f"success[{i}].metric", c.metric, "must name a metric")
        require(c.min is not None or c.max is not None, f"success[{i}]", c.metric, "give min, max or both")
        for bound in ("min", "max"):
            value = getattr(c, bound)
            require(value is None or not math.isnan(value), f"success[{i}].{bound}", value, "must be a number")


def _uses(distribution, counted_grid):
    """The Parameter fields a distribution reads; giving any other is an error."""
    return {
        "uniform": {"low", "high", "log"},
        "normal": {"mean", "std"},
        "choice": {"values", "weights"},
        "grid": {"low", "high", "log", "count"} if counted_grid else {"values"},
    }[distribution]


def _validate_parameter(prefix, p):
    for j, field in enumerate(p.fields()):
        where = f"{prefix}.field" if j == 0 else f"{prefix}.also[{j - 1}]"
        require(FIELD_PATH.fullmatch(field), where, field, "must be a path like 'object.mass' or 'a.b[0].c'")
    d = p.distribution
    require(d in DISTRIBUTIONS, f"{prefix}.distribution", d, f"must be one of {DISTRIBUTIONS}")
    counted_grid = d == "grid" and not p.values
    uses = _uses(d, counted_grid)
    given = {
        "low": p.low is not None, "high": p.high is not None, "log": p.log, "count": p.count != 0,
        "mean": p.mean is not None, "std": p.std is not None, "values": bool(p.values),
        "weights": bool(p.weights),
    }
    for key, is_given in given.items():
        require(not is_given or key in uses, f"{prefix}.{key}", getattr(p, key), f"is not used by '{d}'")
    if d == "uniform" or counted_grid:
        for key in ("low", "high"):
            value = getattr(p, key)
            require(value is not None and math.isfinite(value), f"{prefix}.{key}", value,
                    f"'{d}' needs a finite {key}")
        require(p.low < p.high, f"{prefix}.high", p.high, f"must be > low = {p.low}")
        if p.log:
            require(p.low > 0, f"{prefix}.low", p.low, "must be > 0 with log: true")
    if counted_grid:
        require(isinstance(p.count, int) and p.count >= 2, f"{prefix}.count", p.count,
                "a grid from low to high needs a whole count >= 2 (or give values)")
    if d == "normal":
        require(p.mean is not None and math.isfinite(p.mean), f"{prefix}.mean", p.mean, "must be finite")
        require(p.std is not None and math.isfinite(p.std) and p.std > 0, f"{prefix}.std", p.std,
                "must be finite and > 0")
    if d == "choice":
        require(bool(p.values), f"{prefix}.values", p.values, "'choice' needs values")
        if p.weights:
            require(len(p.weights) == len(p.values), f"{prefix}.weights", p.weights,
                    f"needs one weight per value ({len(p.values)})")
            require(all(math.isfinite(w) and w >= 0 for w in p.weights) and sum(p.weights) > 0,
                    f"{prefix}.weights", p.weights, "must be >= 0 with a positive sum")
