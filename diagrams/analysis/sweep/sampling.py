"""Sampling a study: each sample's seed and values, and the scenario text
that applies them (the field-path language).

Sample ``i`` gets its own seed, drawn from the study seed and ``i`` alone
(``numpy.random.SeedSequence`` with spawn key ``(i,)``), and draws its values
from a generator seeded with it: a rerun reproduces every sample, and growing
``samples`` keeps the old ones. Grid parameters span a Cartesian product (the
first varies slowest); ``samples`` random draws are made at each grid point.

A field path names one scalar of the scenario: dotted names, ``[i]`` for a
list entry, e.g. ``controller.kawasaki.arm_gain[0]``,
``arms[1].grasp.position[0]``, ``sensors.wrench_bias.arm_a[1]`` (a per-arm
map, keyed by arm name; an arm it does not name starts from its ``all``
entry). A sample is scenario text (YAML) holding the study's
``scenario_text`` and the sampled values, so the scenario's own validation
applies to every sample, and the text reruns the sample by hand.
"""

import copy
import dataclasses as dc
import math
import re

import numpy as np
import yaml

from coopmanip.diagrams.config.checks import EVERY_ARM
from coopmanip.diagrams.config.errors import StudyError
from coopmanip.diagrams.config.scenario import scenario_data
from coopmanip.diagrams.run.scenarios import load_scenario

# A field path: names and list indices, e.g. "a.b[0].c".
FIELD_PATH = re.compile(r"[A-Za-z_]\w*(\[\d+\])*(\.[A-Za-z_]\w*(\[\d+\])*)*")
# Scenario fields that take a sample's own seed: the first the scenario has.
SCENARIO_SEED_FIELDS = ("seed", "random_seed", "sensors.random_seed")


@dc.dataclass
class SampleTask:
    """One sample, as sent to a worker: everything it needs to run."""

    index: int
    seed: int
    kind: str
    scenario: str | None
    scenario_file: str | None
    # Scenario text: the study's scenario_text with the sampled values applied.
    scenario_text: str
    # {field: value} of the sampled fields (first field of each parameter).
    values: dict

    def identity(self):
        """What a journal row must match to stand for this sample on resume."""
        return {
            "sample": self.index, "seed": self.seed, "kind": self.kind,
            "scenario": self.scenario, "scenario_file": self.scenario_file,
            "scenario_text": self.scenario_text,
        }


def sample_seed(study_seed, index):
    """Sample ``index``'s own seed: a function of the study seed and the index only."""
    sequence = np.random.SeedSequence(entropy=study_seed, spawn_key=(index,))
    return int(sequence.generate_state(1, dtype=np.uint32)[0])


def grid_values(parameter):
    """The points of a "grid" parameter: its values, or count points from low to high."""
    if parameter.values:
        return list(parameter.values)
    space = np.geomspace if parameter.log else np.linspace
    return [float(v) for v in space(parameter.low, parameter.high, parameter.count)]


def grid_shape(study):
    return tuple(len(grid_values(p)) for p in study.parameters if p.distribution == "grid")


def num_samples(study):
    return study.samples * math.prod(grid_shape(study))


def sample_values(study, index):
    """(seed, {field: value}) of sample ``index``, in parameter order.

    Grid parameters take the grid point ``index // samples`` (the first grid
    parameter varies slowest); the random ones are drawn, in order, from a
    generator seeded with the sample's seed.
    """
    seed = sample_seed(study.seed, index)
    grids = [p for p in study.parameters if p.distribution == "grid"]
    point = np.unravel_index(index // study.samples, grid_shape(study)) if grids else ()
    grid_value = {id(p): grid_values(p)[k] for p, k in zip(grids, point)}
    rng = np.random.default_rng(seed)
    values = {}
    for p in study.parameters:
        if p.distribution == "grid":
            value = grid_value[id(p)]
        elif p.distribution == "uniform":
            if p.log:
                value = math.exp(rng.uniform(math.log(p.low), math.log(p.high)))
            else:
                value = rng.uniform(p.low, p.high)
        elif p.distribution == "normal":
            value = rng.normal(p.mean, p.std)
        else:  # choice
            weights = np.asarray(p.weights, float) / sum(p.weights) if p.weights else None
            value = p.values[int(rng.choice(len(p.values), p=weights))]
        values[p.field] = plain(value)
    return seed, values


def plain(value):
    """A YAML- and JSON-representable Python scalar (numpy's become Python's)."""
    if isinstance(value, np.generic):
        value = value.item()
    return value


def parse_path(path):
    """The segments of a field path: names (str) and list indices (int)."""
    segments = []
    for name, indices in re.findall(r"([A-Za-z_]\w*)((?:\[\d+\])*)", path):
        segments.append(name)
        segments += [int(i) for i in re.findall(r"\[(\d+)\]", indices)]
    return segments


def _no_field(path, why):
    return StudyError("parameters.field", path, why)


def set_path(override, base, path, value):
    """Sets ``path`` to ``value`` in the nested dict ``override``.

    A list on the way is copied whole from ``base`` (the base scenario as
    plain data), since scenario text replaces lists rather than merging them.
    In a per-arm map (a mapping with an ``all`` entry), an arm the map does
    not name starts from the ``all`` entry.

    Raises:
        StudyError: if the path names no scalar field of ``base``.
    """
    segments = parse_path(path)
    over, ref = override, base
    for k, seg in enumerate(segments):
        if isinstance(seg, str):
            if not isinstance(ref, dict):
                raise _no_field(path, f"the scenario has no field '{seg}' there")
            if seg not in ref and EVERY_ARM in ref:
                ref = {**ref, seg: ref[EVERY_ARM]}
            if seg not in ref:
                raise _no_field(path, f"the scenario has no field '{seg}' there")
        elif not (isinstance(ref, list) and seg < len(ref)):
            raise _no_field(path, f"index {seg} is outside a list of {len(ref) if isinstance(ref, list) else 0}")
        if k == len(segments) - 1:
            if isinstance(ref[seg], (dict, list)):
                raise _no_field(path, "is not a scalar field (sample one entry of a list with [i])")
            over[seg] = value
            return
        if isinstance(seg, str) and seg not in over:
            over[seg] = copy.deepcopy(ref[seg]) if isinstance(segments[k + 1], int) else {}
        over, ref = over[seg], ref[seg]


def _merge(into, update):
    for key, value in update.items():
        if isinstance(value, dict) and isinstance(into.get(key), dict):
            _merge(into[key], value)
        else:
            into[key] = value
    return into


def _yaml_text(data):
    if not data:
        return ""
    return yaml.safe_dump(data, default_flow_style=True, sort_keys=False, width=1 << 20).strip()


def seed_field(base_data):
    """The first of SCENARIO_SEED_FIELDS that the scenario (as plain data)
    has as a whole number, or None."""
    for path in SCENARIO_SEED_FIELDS:
        node = base_data
        for key in path.split("."):
            node = node.get(key) if isinstance(node, dict) else None
        if isinstance(node, int) and not isinstance(node, bool):
            return path
    return None


def base_scenario(study):
    """The study's base scenario (validated): raises ScenarioError if it cannot load."""
    return load_scenario(name=study.scenario or None, filename=study.scenario_file or None,
                         text=study.scenario_text or None)


def make_tasks(study, base=None):
    """Every sample of ``study`` as a SampleTask, in sample order.

    ``base`` is the base scenario (default: the study's, loaded); a sample's
    own seed goes to its first ``SCENARIO_SEED_FIELDS`` field unless that
    field is swept.

    Raises:
        StudyError: if a parameter names no scalar field of the base scenario.
    """
    base = base if base is not None else base_scenario(study)
    base_data = scenario_data(base)
    base_text = yaml.safe_load(study.scenario_text) if study.scenario_text else {}
    if not isinstance(base_text, dict):
        raise StudyError("scenario_text", study.scenario_text, "must be a YAML mapping")
    swept = {f for p in study.parameters for f in p.fields()}
    seed_name = seed_field(base_data)
    tasks = []
    for index in range(num_samples(study)):
        seed, values = sample_values(study, index)
        override = {}
        if seed_name is not None and seed_name not in swept:
            set_path(override, base_data, seed_name, seed)
        for p in study.parameters:
            for field in p.fields():
                set_path(override, base_data, field, values[p.field])
        text = _yaml_text(_merge(copy.deepcopy(base_text), override))
        tasks.append(SampleTask(
            index=index, seed=seed, kind=study.kind,
            scenario=study.scenario or None, scenario_file=study.scenario_file or None,
            scenario_text=text, values=values,
        ))
    return tasks


def load_sample_scenario(task):
    """The scenario of one sample (raises ScenarioError if invalid)."""
    return load_scenario(name=task.scenario, filename=task.scenario_file, text=task.scenario_text or None)
