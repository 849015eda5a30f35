"""Counts the places in diagrams/ and systems/ that branch on the task space.

A branch site is a comparison or a dispatch that tells the plane from 3-D or
one arm model from another, in the idioms the project has used: ``x is
PLANAR`` / ``is SPATIAL``, a comparison with the string "planar" or
"spatial", a dict keyed by those names, ``m == 3`` / ``m == 6`` (any name or
attribute ending in ``m``, ``task_dim``, ``pose_size``...), a shape compared
with 3 or 6, and a model URL searched for an arm's name ("ur5" in a string).
Comments and docstrings are not code and are not counted.

    python benchmarks/branch_sites.py [ROOT]      # default: the repository

prints each site (module:line) and the totals, and lists the modules where
such a branch belongs (the task spaces, the scene builders, the arm kinds).
"""

import ast
import sys
from pathlib import Path

# Where telling the task spaces or the arms apart is the module's job.
OWNERS = ("systems/common/task_space", "systems/common/planar_task_space", "systems/common/spatial_task_space",
          "diagrams/station/planar_scene", "diagrams/station/spatial_scene", "diagrams/station/station",
          "systems/arms/")
NAMES = {"planar", "spatial"}
SIZE_NAMES = ("m", "task_dim", "pose_size", "dim", "size")


def _is_space_name(node):
    return isinstance(node, ast.Constant) and isinstance(node.value, str) and node.value.lower() in NAMES


def _is_space_object(node):
    return isinstance(node, (ast.Name, ast.Attribute)) and (getattr(node, "id", None) or node.attr) in {"PLANAR",
                                                                                                       "SPATIAL"}


def _is_size(node):
    name = getattr(node, "id", None) or getattr(node, "attr", None)
    return name is not None and (name in SIZE_NAMES or name.endswith("_size"))


def _is_shape(node):
    while isinstance(node, ast.Subscript):
        node = node.value
    return isinstance(node, ast.Attribute) and node.attr == "shape" or (
        isinstance(node, ast.Call) and getattr(node.func, "id", None) == "len")


def _is_three_or_six(node):
    return isinstance(node, ast.Constant) and node.value in (3, 6) and not isinstance(node.value, bool)


def sites(path):
    tree = ast.parse(path.read_text())
    found = []
    for node in ast.walk(tree):
        if isinstance(node, ast.Compare):
            operands = [node.left, *node.comparators]
            if any(_is_space_name(o) or _is_space_object(o) for o in operands):
                found.append((node.lineno, "task-space name"))
            elif any(_is_three_or_six(o) for o in operands) and any(_is_size(o) or _is_shape(o) for o in operands):
                found.append((node.lineno, "size 3 or 6"))
            elif any(isinstance(o, ast.Constant) and isinstance(o.value, str) and o.value.lower() in ("ur5", "ur5e")
                     for o in operands):
                found.append((node.lineno, "model name"))
        elif isinstance(node, ast.Dict) and any(k is not None and _is_space_name(k) for k in node.keys):
            found.append((node.lineno, "dict by task space"))
    return found


def branch_sites(root):
    """[(module, line, idiom, owned)] of every branch site under ``root``."""
    root = Path(root)
    found = []
    for path in sorted([*root.glob("diagrams/**/*.py"), *root.glob("systems/**/*.py"), *root.glob("*.py")]):
        rel = path.relative_to(root).as_posix()
        found += [(rel, line, idiom, rel.startswith(OWNERS)) for line, idiom in sites(path)]
    return found


def main(root):
    found = branch_sites(root)
    for rel, line, idiom, owned in found:
        print(f"{'  (owner) ' if owned else ''}{rel}:{line}: {idiom}")
    elsewhere = [f for f in found if not f[3]]
    print(f"{len(found)} branch sites; {len(found) - len(elsewhere)} in the modules that own the difference, "
          f"{len(elsewhere)} elsewhere in {len({f[0] for f in elsewhere})} modules")


if __name__ == "__main__":
    main(sys.argv[1] if len(sys.argv) > 1 else Path(__file__).resolve().parents[1])
