"""The folders are the layers: every import goes down the stack, never up.

The stack, lowest first (README, "Layout"):

- ``systems/``: ``common`` (task space, grasp, object model, rotations),
  ``arms`` (arm models, kinematics, regressors), ``hardware`` (sensors,
  faults), then the schemes' systems ``kawasaki``, ``choi``, ``hold``, which
  are peers: none imports another.
- ``diagrams/``: ``config`` (the scenario schema and its checks), ``station``
  (plant, scene, hardware layer, desired motion, viewer), ``results`` (log
  metrics, log store, writer, replay), ``controllers`` (protocol, registry,
  one folder per scheme; the scheme folders are peers), ``run`` (build,
  guard, simulate), ``analysis`` (linearization, stability, compare, sweep,
  bench), ``cli`` (argument parsing and subcommands only).

Every import statement counts, those inside functions included: a deferred
import does not make an upward dependency acceptable.
"""

import ast
import importlib.util
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
PACKAGE = "coopmanip"
# (layer index, peer group): an import may go to a lower index, or to the same
# index within the same peer group.
LAYERS = {
    "systems.common": (0, "common"),
    "systems.arms": (1, "arms"),
    "systems.hardware": (2, "hardware"),
    "systems.kawasaki": (3, "kawasaki"),
    "systems.choi": (3, "choi"),
    "systems.hold": (3, "hold"),
    "diagrams.config": (10, "config"),
    "diagrams.scenarios": (10, "config"),
    "diagrams.station": (11, "station"),
    "diagrams.results": (12, "results"),
    "diagrams.controllers": (13, "controllers"),
    "diagrams.controllers.kawasaki": (13, "controllers.kawasaki"),
    "diagrams.controllers.choi": (13, "controllers.choi"),
    "diagrams.run": (14, "run"),
    "diagrams.analysis": (15, "analysis"),
    "diagrams.cli": (16, "cli"),
}
# The registry knows every controller: it may import every scheme folder.
SEES_EVERY_PEER = {"diagrams.controllers.registry"}


def modules():
    """{dotted module name under coopmanip: path} of every module of diagrams/ and systems/."""
    found = {}
    for top in ("diagrams", "systems"):
        for path in sorted((ROOT / top).rglob("*.py")):
            parts = list(path.relative_to(ROOT).with_suffix("").parts)
            if parts[-1] == "__init__":
                parts = parts[:-1]
            found[".".join(parts)] = path
    return found


def layer_of(module):
    """The (index, peer group) of the longest LAYERS prefix of ``module``, or None."""
    parts = module.split(".")
    for k in range(len(parts), 0, -1):
        key = ".".join(parts[:k])
        if key in LAYERS:
            return LAYERS[key]
    return None


def imports_of(path, module):
    """Every project module ``path`` imports (dotted, under coopmanip), with its line."""
    tree = ast.parse(path.read_text(), filename=str(path))
    package = module if path.name == "__init__.py" else module.rpartition(".")[0]
    out = []
    for node in ast.walk(tree):
        if isinstance(node, ast.Import):
            names = [a.name for a in node.names]
        elif isinstance(node, ast.ImportFrom):
            if node.level:
                base = package.split(".")[: len(package.split(".")) - node.level + 1]
                names = [".".join(base + ([node.module] if node.module else []))]
                names = [f"{PACKAGE}.{n}" for n in names]
            else:
                names = [node.module or ""]
            # "from coopmanip.systems.x import y" may name the module y.
            names += [f"{names[0]}.{a.name}" for a in node.names]
        else:
            continue
        for name in names:
            if name.startswith(f"{PACKAGE}."):
                out.append((name[len(PACKAGE) + 1 :], node.lineno))
    return out


def test_every_module_has_a_layer():
    orphans = [m for m in modules() if m not in ("diagrams", "systems") and layer_of(m) is None]
    assert not orphans, f"modules outside every layer of LAYERS: {orphans}"


def upward_imports():
    """[(module, line, imported, why)] of every import that goes up the stack."""
    known = modules()
    bad = []
    for module, path in known.items():
        here = layer_of(module)
        if here is None:
            continue
        for imported, line in imports_of(path, module):
            if imported not in known:
                continue  # an attribute ("from x import NAME"), not a module
            there = layer_of(imported)
            if there is None or there == here:
                continue
            if there[0] > here[0]:
                bad.append((module, line, imported, "imports a higher layer"))
            elif there[0] == here[0] and module not in SEES_EVERY_PEER and not (
                    there[1].startswith(here[1] + ".") or here[1].startswith(there[1] + ".")
                    or there[1] == "controllers" or here[1] == "controllers"):
                bad.append((module, line, imported, "imports a peer"))
    return bad


def test_imports_go_down_the_stack():
    bad = upward_imports()
    assert not bad, "\n".join(f"{m}:{line} {why}: {i}" for m, line, i, why in bad)


@pytest.mark.parametrize("upward", [("diagrams.station.station", "diagrams.run.build"),
                                    ("systems.kawasaki.terms", "systems.choi.closed_chain")])
def test_an_upward_import_is_caught(tmp_path, upward, monkeypatch):
    """The check is not vacuous: an import planted from a module to a higher
    layer (or to a peer scheme) is reported."""
    module, target = upward
    real = modules()
    planted = tmp_path / "planted.py"
    planted.write_text(real[module].read_text() + f"\n\ndef _planted():\n    import {PACKAGE}.{target}\n")
    monkeypatch.setitem(globals(), "modules", lambda: {**real, module: planted})
    assert any(m == module and i == target for m, _, i, _ in upward_imports())


def test_only_the_cli_parses_arguments():
    parsers = [m for m, path in modules().items() if layer_of(m) != LAYERS["diagrams.cli"]
               and any(name == "argparse" for node in ast.walk(ast.parse(path.read_text()))
                       if isinstance(node, ast.Import) for name in (a.name for a in node.names))]
    assert not parsers, f"library modules that import argparse: {parsers}"


def _branch_counter():
    spec = importlib.util.spec_from_file_location("branch_sites", ROOT / "benchmarks" / "branch_sites.py")
    counter = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(counter)
    return counter


def test_only_the_owners_branch_on_the_task_space():
    """Issue 17: outside the task spaces, the scene builders and the arm kinds
    no code tells the plane from 3-D (or one arm model from another)."""
    elsewhere = [f"{m}:{line} {idiom}" for m, line, idiom, owned in _branch_counter().branch_sites(ROOT) if not owned]
    assert not elsewhere, "\n".join(elsewhere)


@pytest.mark.parametrize("branch", ["if task_space is PLANAR:\n    pass\n", "x = 1 if s.task_space == 'spatial' else 2\n",
                                    "if layout.m == 6:\n    pass\n", "k = {'planar': 1, 'spatial': 2}\n",
                                    "if 'ur5' in url:\n    pass\n"])
def test_a_planted_branch_is_counted(tmp_path, branch):
    """The counter is not vacuous: each idiom the project has used is found."""
    (tmp_path / "diagrams").mkdir()
    (tmp_path / "diagrams" / "planted.py").write_text(branch)
    assert [f[:2] for f in _branch_counter().branch_sites(tmp_path)] == [("diagrams/planted.py", 1)]
