"""Monte Carlo and grid studies over scenario fields, run on Dask.

  coop sweep --study FILE [--scheduler ADDRESS | --workers N] [--out DIR]

A study file (YAML, loaded with ``yaml_load_typed`` into ``Study``) names a base
scenario and distributions over scenario fields. Sample ``i`` gets its own seed,
drawn from the study seed and ``i`` alone (``numpy.random.SeedSequence`` with
spawn key ``(i,)``), and draws its values from a generator seeded with it: a
rerun reproduces every sample, and growing ``samples`` keeps the old ones. Each
sample is scenario text (YAML) applied with ``load_scenario(text=...)``, so the
scenario's validation applies to every sample, and the ``scenario_text`` column
reruns any row by hand (``coop simulate --scenario NAME --scenario-text TEXT``).

The samples run on ``dask.distributed``: a ``LocalCluster`` (worker processes,
one thread each, on 127.0.0.1 only) by default, or the scheduler at
``--scheduler`` (e.g. one started by dask-jobqueue). Each sample is one call of
the study's ``kind``: ``simulate`` (``diagrams.simulate.simulate``, its summary
is the row) or a dotted name ``package.module:function`` taking a scenario and
returning a dict (an analysis, e.g. Choi's stability test).

The output folder holds:

- ``results.jsonl``: one line per finished sample, appended as results arrive;
  a rerun of the same study into the same folder skips the samples it holds
  (resume). A sample that raised is a line with its error, not a crashed study.
- ``results.csv``: the table, one row a sample, sorted by sample: ``sample``,
  ``seed``, ``status`` (ok/failed), ``success``, ``error``, the sampled fields,
  then the flattened metrics (``a.b`` for nested dicts, ``a[i]`` for lists) and
  ``scenario_text``. Rewritten atomically from the journal at the end, and when
  stopped. Reruns reproduce every column except ``TIMING_COLUMNS``.
- ``figures/{field}.png``: success rate (and failure rate) and each study
  metric against each swept field.
- ``study.yaml`` (the study as run) and ``summary.json`` (counts and times).
"""

import contextlib
import copy
import csv
import dataclasses as dc
import importlib
import json
import math
import os
import re
import sys
import tempfile
import time
import traceback
import uuid
from pathlib import Path

import numpy as np
import yaml
from pydrake.common.yaml import yaml_dump_typed, yaml_load_typed

from coopmanip.diagrams.arguments import positive_int
from coopmanip.diagrams.scenario import ScenarioError, load_scenario

DISTRIBUTIONS = ("uniform", "normal", "choice", "grid")
# Columns that measure time, hence differ between reruns of a study.
TIMING_COLUMNS = ("sample_wall_time_s", "wall_time_s", "real_time_factor")
# Scenario fields that take a sample's own seed: the first the scenario has.
SCENARIO_SEED_FIELDS = ("seed", "random_seed", "sensors.random_seed")
# The kinds known by a short name; any other kind is a dotted name.
KINDS = {"simulate": "coopmanip.diagrams.sweep:simulate_summary"}
# Shortest time (s) between two progress lines.
_PROGRESS_PERIOD_S = 2.0


class StudyError(ScenarioError):
    """A study file or option holds a value that cannot run (exits 2 in the CLI)."""

    def __init__(self, field, value, why):
        what = "option" if field.startswith("--") else "study field"
        ValueError.__init__(self, f"{what} '{field}' = {value!r}: {why}")
        self.field = field
        self.value = value


@dc.dataclass
class Parameter:
    # The scenario field to sample: a path such as "object.mass",
    # "controller.kawasaki.arm_gain[0]" or "arms[1].grasp.position[0]".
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
    # What one sample runs: "simulate", or a dotted name "package.module:function"
    # of a function taking a Scenario and returning a dict of metrics.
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


# ----------------------------------------------------------------------------
# The study file.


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


_PATH = re.compile(r"[A-Za-z_]\w*(\[\d+\])*(\.[A-Za-z_]\w*(\[\d+\])*)*")


def validate_study(study):
    """Raises StudyError naming the first study field whose value cannot run."""
    _check(re.fullmatch(r"[\w.-]+", study.name), "name", study.name, "letters, digits, '_', '.', '-' only")
    _check(study.kind, "kind", study.kind, "'simulate' or a dotted name 'package.module:function'")
    _check(study.kind in KINDS or _split_dotted(study.kind), "kind", study.kind,
           f"one of {tuple(KINDS)} or a dotted name 'package.module:function'")
    _check(not (study.scenario and study.scenario_file), "scenario", (study.scenario, study.scenario_file),
           "give a scenario name or a scenario_file, not both")
    _check(isinstance(study.seed, int) and study.seed >= 0, "seed", study.seed, "must be a whole number >= 0")
    _check(isinstance(study.samples, int) and study.samples >= 1, "samples", study.samples,
           "must be a whole number >= 1")
    seen = set()
    for i, p in enumerate(study.parameters):
        _validate_parameter(f"parameters[{i}]", p)
        for field in p.fields():
            _check(field not in seen, f"parameters[{i}].field", field, "is sampled twice")
            seen.add(field)
    for i, name in enumerate(study.metrics):
        _check(bool(name), f"metrics[{i}]", name, "must name a metric")
    for i, c in enumerate(study.success):
        _check(bool(c.metric), f"success[{i}].metric", c.metric, "must name a metric")
        _check(c.min is not None or c.max is not None, f"success[{i}]", c.metric, "give min, max or both")
        for bound in ("min", "max"):
            value = getattr(c, bound)
            _check(value is None or not math.isnan(value), f"success[{i}].{bound}", value, "must be a number")


def _validate_parameter(prefix, p):
    for j, field in enumerate(p.fields()):
        where = f"{prefix}.field" if j == 0 else f"{prefix}.also[{j - 1}]"
        _check(_PATH.fullmatch(field), where, field, "must be a path like 'object.mass' or 'a.b[0].c'")
    d = p.distribution
    _check(d in DISTRIBUTIONS, f"{prefix}.distribution", d, f"must be one of {DISTRIBUTIONS}")
    counted_grid = d == "grid" and not p.values
    uses = {
        "uniform": {"low", "high", "log"},
        "normal": {"mean", "std"},
        "choice": {"values", "weights"},
        "grid": {"low", "high", "log", "count"} if counted_grid else {"values"},
    }[d]
    given = {
        "low": p.low is not None, "high": p.high is not None, "log": p.log, "count": p.count != 0,
        "mean": p.mean is not None, "std": p.std is not None, "values": bool(p.values),
        "weights": bool(p.weights),
    }
    for key, is_given in given.items():
        _check(not is_given or key in uses, f"{prefix}.{key}", getattr(p, key), f"is not used by '{d}'")
    if d in ("uniform",) or counted_grid:
        for key in ("low", "high"):
            value = getattr(p, key)
            _check(value is not None and math.isfinite(value), f"{prefix}.{key}", value,
                   f"'{d}' needs a finite {key}")
        _check(p.low < p.high, f"{prefix}.high", p.high, f"must be > low = {p.low}")
        if p.log:
            _check(p.low > 0, f"{prefix}.low", p.low, "must be > 0 with log: true")
    if counted_grid:
        _check(isinstance(p.count, int) and p.count >= 2, f"{prefix}.count", p.count,
               "a grid from low to high needs a whole count >= 2 (or give values)")
    if d == "normal":
        _check(p.mean is not None and math.isfinite(p.mean), f"{prefix}.mean", p.mean, "must be finite")
        _check(p.std is not None and math.isfinite(p.std) and p.std > 0, f"{prefix}.std", p.std,
               "must be finite and > 0")
    if d == "choice":
        _check(bool(p.values), f"{prefix}.values", p.values, "'choice' needs values")
        if p.weights:
            _check(len(p.weights) == len(p.values), f"{prefix}.weights", p.weights,
                   f"needs one weight per value ({len(p.values)})")
            _check(all(math.isfinite(w) and w >= 0 for w in p.weights) and sum(p.weights) > 0,
                   f"{prefix}.weights", p.weights, "must be >= 0 with a positive sum")


def _check(condition, field, value, why):
    if not condition:
        raise StudyError(field, value, why)


def _split_dotted(name):
    """("package.module", "function") of "package.module:function" (or
    "package.module.function"); None if it is not such a name."""
    module, sep, attr = name.partition(":")
    if not sep:
        module, _, attr = name.rpartition(".")
    ident = r"[A-Za-z_]\w*"
    if re.fullmatch(rf"{ident}(\.{ident})*", module) and re.fullmatch(ident, attr):
        return module, attr
    return None


def resolve_kind(kind):
    """The function a sample of ``kind`` calls with its scenario."""
    module, attr = _split_dotted(KINDS.get(kind, kind))
    return getattr(importlib.import_module(module), attr)


# ----------------------------------------------------------------------------
# Sampling.


def sample_seed(study_seed, index):
    """Sample ``index``'s own seed: a function of the study seed and the index only."""
    sequence = np.random.SeedSequence(entropy=study_seed, spawn_key=(index,))
    return int(sequence.generate_state(1, dtype=np.uint32)[0])


def _grid_values(p):
    if p.values:
        return list(p.values)
    space = np.geomspace if p.log else np.linspace
    return [float(v) for v in space(p.low, p.high, p.count)]


def grid_shape(study):
    return tuple(len(_grid_values(p)) for p in study.parameters if p.distribution == "grid")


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
    grid_value = {id(p): _grid_values(p)[k] for p, k in zip(grids, point)}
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
        values[p.field] = _plain(value)
    return seed, values


def _plain(value):
    """A YAML-representable Python scalar."""
    if isinstance(value, np.generic):
        value = value.item()
    return value


def _parse_path(path):
    segments = []
    for name, indices in re.findall(r"([A-Za-z_]\w*)((?:\[\d+\])*)", path):
        segments.append(name)
        segments += [int(i) for i in re.findall(r"\[(\d+)\]", indices)]
    return segments


def _set_path(override, base, path, value):
    """Sets ``path`` to ``value`` in the nested dict ``override``.

    A list on the way is copied whole from ``base`` (the base scenario as
    plain data), since scenario text replaces lists rather than merging them.
    """
    segments = _parse_path(path)
    over, ref = override, base
    for k, seg in enumerate(segments):
        if isinstance(seg, str):
            _check(isinstance(ref, dict) and seg in ref, "parameters.field", path,
                   f"the scenario has no field '{seg}' there")
        else:
            _check(isinstance(ref, list) and seg < len(ref), "parameters.field", path,
                   f"index {seg} is outside a list of {len(ref) if isinstance(ref, list) else 0}")
        if k == len(segments) - 1:
            _check(not isinstance(ref[seg], (dict, list)), "parameters.field", path,
                   "is not a scalar field (sample one entry of a list with [i])")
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

    Raises StudyError if a parameter names no scalar field of the base scenario.
    """
    base = base if base is not None else base_scenario(study)
    base_data = yaml.safe_load(yaml_dump_typed(base))
    base_text = yaml.safe_load(study.scenario_text) if study.scenario_text else {}
    _check(isinstance(base_text, dict), "scenario_text", study.scenario_text, "must be a YAML mapping")
    swept = {f for p in study.parameters for f in p.fields()}
    seed_name = seed_field(base_data)
    tasks = []
    for index in range(num_samples(study)):
        seed, values = sample_values(study, index)
        override = {}
        if seed_name is not None and seed_name not in swept:
            _set_path(override, base_data, seed_name, seed)
        for p in study.parameters:
            for field in p.fields():
                _set_path(override, base_data, field, values[p.field])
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


# ----------------------------------------------------------------------------
# One sample (runs on a worker).


def simulate_summary(scenario):
    """The ``simulate`` kind: ``simulate()``'s summary, nothing written."""
    from coopmanip.diagrams.simulate import simulate

    return simulate(scenario, out_dir=None, progress=None)


def run_sample(task):
    """Runs one sample; returns its journal row. Never raises for a failing
    sample: the error (and traceback) is the row's."""
    start = time.perf_counter()
    row = {**task.identity(), "values": task.values}
    try:
        result = resolve_kind(task.kind)(load_sample_scenario(task))
        row.update(status="ok", error="", metrics=flatten(_as_dict(result)))
    except Exception as e:  # noqa: BLE001 - any failure of a sample is that sample's row
        row.update(status="failed", error=f"{type(e).__name__}: {e}", traceback=traceback.format_exc(),
                   metrics={})
    row["sample_wall_time_s"] = time.perf_counter() - start
    return row


def _as_dict(result):
    if dc.is_dataclass(result):
        return dc.asdict(result)
    if hasattr(result, "_asdict"):
        return result._asdict()
    if isinstance(result, dict):
        return result
    raise TypeError(f"a sample's function must return a dict, not {type(result).__name__}")


def flatten(data, prefix=""):
    """{"a.b": x, "c[0]": y} of nested dicts and lists, JSON-ready: numpy
    scalars become Python's, a complex z becomes "z.real" and "z.imag",
    anything else that is not a number, string or None becomes its str()."""
    out = {}

    def visit(name, value):
        value = _plain(value)
        if isinstance(value, dict):
            for key, item in value.items():
                visit(f"{name}.{key}" if name else str(key), item)
        elif isinstance(value, (list, tuple, np.ndarray)):
            for i, item in enumerate(value):
                visit(f"{name}[{i}]", item)
        elif isinstance(value, complex):
            out[f"{name}.real"], out[f"{name}.imag"] = value.real, value.imag
        elif value is None or isinstance(value, (bool, int, float, str)):
            out[name] = value
        else:
            out[name] = str(value)

    visit(prefix, data)
    return out


# ----------------------------------------------------------------------------
# The journal, the table and success.


def read_journal(path):
    """The rows of ``results.jsonl`` ({sample: row}, first row of a sample
    wins); a torn last line (a killed run) is dropped."""
    rows = {}
    if not path.exists():
        return rows
    for line in path.read_text().splitlines():
        try:
            row = json.loads(line)
        except json.JSONDecodeError:
            continue
        if isinstance(row, dict) and isinstance(row.get("sample"), int):
            rows.setdefault(row["sample"], row)
    return rows


def _write_atomic(path, write):
    path.parent.mkdir(parents=True, exist_ok=True)
    fd, tmp = tempfile.mkstemp(prefix=f".{path.name}.", dir=path.parent)
    os.close(fd)
    tmp = Path(tmp)
    try:
        write(tmp)
        tmp.chmod(0o644)
        os.replace(tmp, path)
    except BaseException:
        tmp.unlink(missing_ok=True)
        raise


def metric_value(metrics, name):
    """``metrics[name]``; "name[-k]" counts from the end of a flattened list."""
    if name in metrics:
        return metrics[name]
    m = re.fullmatch(r"(.*)\[-(\d+)\]", name)
    if m:
        base, k = m.group(1), int(m.group(2))
        entries = sorted(
            (int(i.group(1)), v) for key, v in metrics.items()
            if (i := re.fullmatch(re.escape(base) + r"\[(\d+)\]", key))
        )
        if 0 < k <= len(entries):
            return entries[-k][1]
    raise KeyError(name)


def success_of(study, row):
    """(success, why not) of a journal row under the study's criteria."""
    if row["status"] != "ok":
        return False, ""
    for c in study.success:
        try:
            value = float(metric_value(row["metrics"], c.metric))
        except KeyError:
            return False, f"success metric '{c.metric}' is not in the result"
        except (TypeError, ValueError):
            return False, f"success metric '{c.metric}' is not a number"
        if math.isnan(value) or (c.min is not None and value < c.min) or (c.max is not None and value > c.max):
            return False, ""
    return True, ""


def table_rows(study, rows):
    """(columns, rows as flat dicts) of the table, sorted by sample."""
    fields = [p.field for p in study.parameters]
    metric_names = []
    seen = set()
    table = []
    for index in sorted(rows):
        row = rows[index]
        success, why = success_of(study, row)
        flat = {
            "sample": index, "seed": row["seed"], "status": row["status"], "success": success,
            "error": row["error"] or why, **row["values"],
            "sample_wall_time_s": row["sample_wall_time_s"],
        }
        for key, value in row["metrics"].items():
            if key not in seen and key not in flat:
                seen.add(key)
                metric_names.append(key)
            flat.setdefault(key, value)
        flat["scenario_text"] = row["scenario_text"]
        table.append(flat)
    columns = ["sample", "seed", "status", "success", "error", *fields, "sample_wall_time_s",
               *metric_names, "scenario_text"]
    return columns, table


def write_table(path, study, rows):
    columns, table = table_rows(study, rows)

    def write(tmp):
        with open(tmp, "w", newline="") as f:
            writer = csv.DictWriter(f, fieldnames=columns, restval="", extrasaction="ignore")
            writer.writeheader()
            for row in table:
                writer.writerow({k: "" if v is None else v for k, v in row.items()})

    _write_atomic(path, write)
    return columns, table


def read_table(path):
    """The rows of ``results.csv`` as dicts of strings."""
    with open(path, newline="") as f:
        return list(csv.DictReader(f))


# ----------------------------------------------------------------------------
# Figures.


def _numeric(values):
    return all(isinstance(v, (int, float)) and not isinstance(v, bool) for v in values)


def _slug(field):
    return re.sub(r"[^\w.-]+", "_", field).strip("_")


def plot_field(path, study, parameter, table, metrics):
    """Success and failure rate, and each metric, against one swept field."""
    from matplotlib.figure import Figure

    field = parameter.field
    xs = [row[field] for row in table]
    numeric = _numeric(xs)
    fig = Figure(figsize=(6.4, 1.2 + 2.1 * (1 + len(metrics))), layout="constrained")
    axes = fig.subplots(1 + len(metrics), 1, sharex=True, squeeze=False)[:, 0]
    success = np.array([bool(row["success"]) for row in table])
    failed = np.array([row["status"] != "ok" for row in table])
    if numeric:
        x = np.array(xs, float)
        unique = np.unique(x)
        if parameter.distribution in ("grid", "choice") or len(unique) == 1:
            groups = [(u, x == u) for u in unique]
        else:  # a continuous draw: about sqrt(n) bins of equal width
            bins = int(np.clip(round(math.sqrt(len(x))), 1, 12))
            edges = (np.geomspace if parameter.log else np.linspace)(x.min(), x.max(), bins + 1)
            bins = np.clip(np.searchsorted(edges, x, side="right") - 1, 0, len(edges) - 2)
            centers = np.sqrt(edges[:-1] * edges[1:]) if parameter.log else 0.5 * (edges[:-1] + edges[1:])
            groups = [(centers[b], bins == b) for b in range(len(edges) - 1) if np.any(bins == b)]
        at = [g for g, _ in groups]
    else:
        labels = list(dict.fromkeys(str(v) for v in xs))
        groups = [(k, np.array([str(v) == label for v in xs])) for k, label in enumerate(labels)]
        at = list(range(len(labels)))
    ax = axes[0]
    ax.plot(at, [success[m].mean() for _, m in groups], "o-", color="tab:green", label="success")
    ax.plot(at, [failed[m].mean() for _, m in groups], "s--", color="tab:red", label="failed to run")
    ax.set_ylim(-0.05, 1.05)
    ax.set_ylabel("rate")
    ax.legend(loc="best", fontsize="small")
    ax.set_title(f"{study.name}: {len(table)} samples against {field}", fontsize="medium")
    ok = [row for row in table if row["status"] == "ok"]
    for ax, name in zip(axes[1:], metrics):
        points = []
        for row in ok:
            try:
                points.append((row[field], float(metric_value(row, name)), bool(row["success"])))
            except (KeyError, TypeError, ValueError):
                continue
        ax.set_ylabel(name, fontsize="small")
        if not points:
            ax.text(0.5, 0.5, "no values", transform=ax.transAxes, ha="center")
            continue
        ys = np.array([y for _, y, _ in points])
        good = np.array([s for _, _, s in points])
        if numeric:
            px = np.array([p for p, _, _ in points], float)
        else:
            position = {label: k for k, label in enumerate(labels)}
            px = np.array([position[str(p)] for p, _, _ in points], float)
            ax.boxplot([ys[px == k] for k in at], positions=at, widths=0.5, showfliers=False)
            px = px + np.random.default_rng(0).uniform(-0.15, 0.15, len(px))
        ax.scatter(px[good], ys[good], s=12, color="tab:green", alpha=0.7, label="success")
        ax.scatter(px[~good], ys[~good], s=12, color="tab:red", alpha=0.7, label="no success")
        finite = ys[np.isfinite(ys)]
        if len(finite) and finite.min() > 0 and finite.max() / finite.min() > 100:
            ax.set_yscale("log")
    if numeric:
        if parameter.log:
            axes[-1].set_xscale("log")
    else:
        axes[-1].set_xticks(at, labels)
        axes[-1].set_xlim(-0.5, len(labels) - 0.5)
    axes[-1].set_xlabel(field)
    _write_atomic(path, lambda tmp: fig.savefig(tmp, format="png", dpi=100))


def write_figures(out_dir, study, table):
    metrics = list(study.metrics) or list(dict.fromkeys(c.metric for c in study.success))
    written = []
    for p in study.parameters:
        path = out_dir / "figures" / f"{_slug(p.field)}.png"
        plot_field(path, study, p, table, metrics)
        written.append(path)
    return written


# ----------------------------------------------------------------------------
# Running a study on Dask.


def _local_workers():
    return len(os.sched_getaffinity(0)) if hasattr(os, "sched_getaffinity") else os.cpu_count() or 1


class Cluster:
    """A Dask client: on the scheduler at ``address``, or on a LocalCluster
    of ``workers`` processes bound to 127.0.0.1 (closed on exit)."""

    def __init__(self, address=None, workers=None):
        self._address = address
        self._workers = workers
        self._cluster = None
        self.client = None

    def __enter__(self):
        import logging

        from distributed import Client, LocalCluster

        if self._address:
            try:
                # Connect timeout: dask's distributed.comm.timeouts.connect.
                self.client = Client(self._address)
            except (OSError, TimeoutError, ValueError) as e:
                raise StudyError("--scheduler", self._address, f"cannot connect ({e})") from None
            return self
        self._cluster = LocalCluster(
            n_workers=self._workers or _local_workers(), threads_per_worker=1, processes=True,
            host="127.0.0.1", dashboard_address="127.0.0.1:0", silence_logs=logging.ERROR,
        )
        try:
            self.client = Client(self._cluster)
        except BaseException:
            self._cluster.close()
            raise
        return self

    def __exit__(self, *exc):
        if self.client is not None:
            self.client.close()
        if self._cluster is not None:
            self._cluster.close()

    def describe(self):
        workers = len(self.client.nthreads())
        where = f"scheduler {self._address}" if self._address else "a local cluster"
        return f"{where} with {workers} worker{'s' if workers != 1 else ''}"


def _clock(seconds):
    seconds = round(seconds)
    return f"{seconds // 3600}:{seconds // 60 % 60:02d}:{seconds % 60:02d}"


class _Progress:
    """Progress lines for the whole study: done, failed, time left."""

    def __init__(self, stream, total, already_done, already_failed):
        self._stream = stream
        self._total = total
        self._done = already_done
        self._failed = already_failed
        self._start_done = already_done
        self._start = time.perf_counter()
        self._last = -math.inf

    def add(self, row):
        self._done += 1
        self._failed += row["status"] != "ok"
        now = time.perf_counter()
        if now - self._last >= _PROGRESS_PERIOD_S or self._done == self._total:
            self._last = now
            self.report()

    def report(self):
        if self._stream is None:
            return
        elapsed = time.perf_counter() - self._start
        ran = self._done - self._start_done
        left = self._total - self._done
        eta = _clock(elapsed / ran * left) if ran else "?"
        print(f"  {self._done}/{self._total} done, {self._failed} failed, "
              f"{_clock(elapsed)} elapsed, ~{eta} left", file=self._stream, flush=True)


def _check_resume(rows, tasks, out_dir):
    """The journal rows that stand for this study's samples; raises
    StudyError if the folder holds another study's samples."""
    kept = {}
    for index, row in rows.items():
        if index >= len(tasks):
            continue
        identity = tasks[index].identity()
        theirs = {key: row.get(key) for key in identity}
        _check(theirs == identity, "--out", str(out_dir),
               f"holds results of a different study (sample {index} differs); "
               "use another folder or remove it")
        kept[index] = row
    return kept


def run_study(study, out_dir, *, scheduler=None, workers=None, progress=sys.stderr):
    """Runs every sample of ``study`` not yet in ``out_dir``; writes the
    table, figures and summary there.

    Args:
        scheduler: address of a Dask scheduler ("tcp://host:8786"); None
            starts a LocalCluster on 127.0.0.1.
        workers: worker processes of the LocalCluster (default: one per core).
        progress: a text stream for progress lines, or None.

    Returns:
        The study summary (also written as ``summary.json``).
    """
    if scheduler and workers:
        raise StudyError("--workers", workers, "applies to the local cluster, not to --scheduler")
    if workers is not None and not (isinstance(workers, int) and workers >= 1):
        raise StudyError("--workers", workers, "must be a whole number >= 1")
    started = time.perf_counter()
    try:
        resolve_kind(study.kind)
    except (ImportError, AttributeError) as e:
        raise StudyError("kind", study.kind, f"cannot be imported ({e})") from None
    base = base_scenario(study)
    tasks = make_tasks(study, base)
    # The first sample's scenario must load: a type error there is the study's.
    try:
        load_sample_scenario(tasks[0])
    except ScenarioError as e:
        if e.field == "yaml":
            raise StudyError("parameters", tasks[0].values, str(e)) from None
    out_dir = Path(out_dir)
    journal = out_dir / "results.jsonl"
    written = read_journal(journal)
    rows = _check_resume(written, tasks, out_dir)
    todo = [task for task in tasks if task.index not in rows]
    say = (lambda text: print(text, file=progress, flush=True)) if progress is not None else (lambda text: None)
    run_wall = 0.0
    with contextlib.ExitStack() as stack:
        # Connect before writing anything: a bad --scheduler leaves no folder.
        cluster = stack.enter_context(Cluster(scheduler, workers)) if todo else None
        say(f"sweep '{study.name}': {len(tasks)} samples of '{study.kind}'"
            + (f", {len(rows)} already in {journal}" if rows else ""))
        out_dir.mkdir(parents=True, exist_ok=True)
        # Rewrite the journal without a torn last line before appending to it
        # (rows past a shrunk study's end stay, for when it grows again).
        _write_atomic(journal, lambda tmp: tmp.write_text(
            "".join(json.dumps(row) + "\n" for row in written.values())))
        _write_atomic(out_dir / "study.yaml", lambda tmp: tmp.write_text(yaml_dump_typed(study)))
        interrupted = True
        try:
            if todo:
                failed = sum(row["status"] != "ok" for row in rows.values())
                say(f"running {len(todo)} on {cluster.describe()}")
                run_wall = _run_tasks(cluster.client, todo, rows, journal,
                                      _Progress(progress, len(tasks), len(rows), failed))
            interrupted = False
        finally:
            _, table = write_table(out_dir / "results.csv", study, rows)
            if interrupted:
                say(f"stopped with {len(rows)}/{len(tasks)} samples in {journal}; "
                    "run the same command again to resume")
    write_figures(out_dir, study, table)
    ok = sum(row["status"] == "ok" for row in rows.values())
    succeeded = sum(bool(row["success"]) for row in table)
    summary = {
        "study": study.name,
        "kind": study.kind,
        "samples": len(tasks),
        "ran_now": len(todo),
        "resumed": len(tasks) - len(todo),
        "ok": ok,
        "failed": len(tasks) - ok,
        "success": succeeded,
        "success_rate": succeeded / len(tasks),
        "execution_wall_time_s": run_wall,
        "total_wall_time_s": time.perf_counter() - started,
        "table": str(out_dir / "results.csv"),
    }
    _write_atomic(out_dir / "summary.json", lambda tmp: tmp.write_text(json.dumps(summary, indent=2) + "\n"))
    return summary


def _run_tasks(client, todo, rows, journal, progress):
    """Runs ``todo`` on Dask, appending each row to the journal as it comes;
    returns the wall time (s) from submission to the last row."""
    from distributed import as_completed

    with open(journal, "a") as log:
        token = uuid.uuid4().hex[:8]
        start = time.perf_counter()
        futures = {
            client.submit(run_sample, task, key=f"coop-sample-{task.index}-{token}"): task for task in todo
        }
        for future in as_completed(futures):
            task = futures[future]
            if future.status == "finished":
                row = future.result()
            else:  # the worker died (KilledWorker) or the task was cancelled: still a row
                error = future.exception() if future.status == "error" else f"task {future.status}"
                row = {**task.identity(), "values": task.values, "status": "failed",
                       "error": f"{type(error).__name__}: {error}" if isinstance(error, BaseException) else error,
                       "metrics": {}, "sample_wall_time_s": 0.0}
            future.release()
            log.write(json.dumps(row) + "\n")
            log.flush()
            rows[task.index] = row
            progress.add(row)
        return time.perf_counter() - start


# ----------------------------------------------------------------------------
# Command line.


def _cmd_sweep(args):
    study = load_study(args.study)
    out = args.out or Path("out") / "sweeps" / study.name
    try:
        summary = run_study(study, out, scheduler=args.scheduler, workers=args.workers)
    except KeyboardInterrupt:
        return 130  # the rows so far are in the journal and the table; a rerun resumes
    print(f"wrote {out}/results.csv: {summary['samples']} samples, {summary['ok']} ran, "
          f"{summary['failed']} failed, success rate {summary['success_rate']:.0%}")
    return 0 if summary["ok"] > 0 else 1


def register(subparsers):
    """Adds the ``sweep`` subcommand to the CLI's subparsers."""
    parser = subparsers.add_parser(
        "sweep", help="run a Monte Carlo or grid study on Dask",
        description="Runs a study (a base scenario and distributions over its fields) on Dask; "
                    "writes results.csv and figures. A rerun into the same --out resumes. "
                    "Exits 0 when at least one sample ran, 1 when none did, 2 on bad input.",
    )
    parser.add_argument("--study", metavar="FILE", type=Path, required=True, help="the study YAML file")
    where = parser.add_mutually_exclusive_group()
    where.add_argument("--scheduler", metavar="ADDRESS",
                       help="a running Dask scheduler, e.g. tcp://host:8786 (default: a local cluster)")
    where.add_argument("--workers", metavar="N", type=positive_int,
                       help="worker processes of the local cluster (default: one per core)")
    parser.add_argument("--out", metavar="DIR", type=Path, help="output folder (default out/sweeps/NAME)")
    parser.set_defaults(run=_cmd_sweep)
    return parser
