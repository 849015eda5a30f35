"""The journal (``results.jsonl``, one row a finished sample, appended as
results arrive) and the table (``results.csv``) made from it, with each
sample's success under the study's criteria.

Table columns: ``sample``, ``seed``, ``status`` (ok/failed), ``success``,
``error``, the sampled fields, ``sample_wall_time_s``, the flattened
metrics (``a.b`` for nested dicts, ``a[i]`` for lists), ``scenario_text``
(the study's text with the sample's values) and ``resolved_scenario`` (the
sample's whole scenario as YAML, empty if it did not load).
Reruns reproduce every column except ``TIMING_COLUMNS``.
"""

import csv
import json
import math
import os
import re
import tempfile
from pathlib import Path

# Columns that measure time, hence differ between reruns of a study.
TIMING_COLUMNS = ("sample_wall_time_s", "wall_time_s", "real_time_factor")


def write_atomic(path, write):
    """Calls ``write(tmp)`` on a temporary sibling of ``path``, then renames
    it onto ``path``: a reader sees the old file or the new one, never half.

    (One file at a time: results.write_results replaces a whole folder, but
    a study's folder keeps its journal between runs, for resume.)
    """
    path = Path(path)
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


def read_journal(path):
    """The rows of ``results.jsonl`` ({sample: row}, first row of a sample
    wins); a torn last line (a killed run) is dropped."""
    path = Path(path)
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


def write_journal(path, rows):
    """Rewrites the journal with ``rows`` ({sample: row}), atomically."""
    write_atomic(path, lambda tmp: tmp.write_text("".join(json.dumps(row) + "\n" for row in rows.values())))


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
        flat["resolved_scenario"] = row.get("resolved_scenario", "")
        table.append(flat)
    columns = ["sample", "seed", "status", "success", "error", *fields, "sample_wall_time_s",
               *metric_names, "scenario_text", "resolved_scenario"]
    return columns, table


def write_table(path, study, rows):
    """Writes ``results.csv`` from the journal rows; returns (columns, table)."""
    columns, table = table_rows(study, rows)

    def write(tmp):
        with open(tmp, "w", newline="") as f:
            writer = csv.DictWriter(f, fieldnames=columns, restval="", extrasaction="ignore")
            writer.writeheader()
            for row in table:
                writer.writerow({k: "" if v is None else v for k, v in row.items()})

    write_atomic(path, write)
    return columns, table


def read_table(path):
    """The rows of ``results.csv`` as dicts of strings."""
    with open(path, newline="") as f:
        return list(csv.DictReader(f))
