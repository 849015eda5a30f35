"""What produced a result: the resolved scenario and the run's provenance.

Every output folder (``coop simulate``, ``compare``, ``stability``, a study)
holds:

- ``scenario.yaml``: the scenario after every file, overlay and option, every
  field written out (``diagrams/config/scenario.py`` ``scenario_yaml``);
  ``coop simulate --scenario-file <folder>/scenario.yaml`` runs it again and
  gives the same ``summary.json`` apart from wall times.
- ``provenance.json``: the package's version (and its git commit when it
  runs from a checkout), Drake's and Python's, and the command line.

A study also records each sample's resolved scenario, in its journal row
and table (``resolved_scenario``).
"""

import json
import platform
import shlex
import subprocess
import sys
from importlib import metadata
from pathlib import Path

from coopmanip.diagrams.config.scenario import scenario_yaml

PACKAGE = "coopmanip"
SCENARIO_FILE = "scenario.yaml"
PROVENANCE_FILE = "provenance.json"
# The repository root of a checkout (the package's folders are its top level).
_ROOT = Path(__file__).resolve().parents[2]


def _version(name):
    try:
        return metadata.version(name)
    except metadata.PackageNotFoundError:
        return None


def _git(*args):
    try:
        done = subprocess.run(["git", "-C", str(_ROOT), *args], capture_output=True, text=True, timeout=10,
                              check=False)
    except (OSError, subprocess.SubprocessError):
        return None
    return done.stdout.strip() if done.returncode == 0 else None


def provenance(argv=None):
    """{version, git commit, Drake, Python, command} of this process.

    Args:
        argv: the command line (default ``sys.argv``).
    """
    argv = list(sys.argv if argv is None else argv)
    commit = _git("rev-parse", "HEAD")
    record = {
        "package": PACKAGE,
        "version": _version(PACKAGE),
        "git_commit": commit,
        "git_dirty": bool(_git("status", "--porcelain", "--untracked-files=no")) if commit else None,
        "drake": _version("drake"),
        "python": platform.python_version(),
        "command": shlex.join(argv),
        "argv": argv,
    }
    return record


def record_files(scenario, *, argv=None):
    """{file name: text} of ``scenario.yaml`` and ``provenance.json`` for ``scenario``."""
    record = provenance(argv)
    header = (f"The resolved scenario of this result ({PACKAGE} {record['version']}): every field after every "
              "file and overlay.\nRun it again: coop simulate --scenario-file scenario.yaml")
    return {SCENARIO_FILE: scenario_yaml(scenario, header=header),
            PROVENANCE_FILE: json.dumps(record, indent=2) + "\n"}
