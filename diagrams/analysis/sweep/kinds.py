"""What one sample of a study runs: its ``kind``, by registered name.

A study names a kind (``kind: simulate``, ``kind: stability``), not a module
path; ``register_kind`` adds one (a function taking a Scenario and returning
a dict of metrics). A function of the user's own package, which the Dask
workers import as they import this one, may also be named as
``package.module:function``; the project's own functions are known by their
registered names only.
"""

import importlib
import re

from coopmanip.diagrams.analysis.stability import analyze
from coopmanip.diagrams.run.simulate import simulate


def simulate_summary(scenario):
    """``simulate``: ``simulate()``'s summary, nothing written."""
    return simulate(scenario, out_dir=None, progress=None)


# The kinds a study may name: the one list of them.
KINDS = {
    "simulate": simulate_summary,
    # Choi's stability analysis at the start pose (docs/choi.md).
    "stability": analyze,
}


def register_kind(name, function):
    """Adds (or replaces) the kind ``name``: ``function(scenario) -> dict``."""
    if not (isinstance(name, str) and name.isidentifier()):
        raise ValueError(f"a kind's name must be an identifier, not {name!r}")
    KINDS[name] = function


def split_dotted(name):
    """("package.module", "function") of "package.module:function" (or
    "package.module.function"); None if it is not such a name."""
    module, sep, attr = name.partition(":")
    if not sep:
        module, _, attr = name.rpartition(".")
    ident = r"[A-Za-z_]\w*"
    if re.fullmatch(rf"{ident}(\.{ident})*", module) and re.fullmatch(ident, attr):
        return module, attr
    return None


def own_function_name(function):
    """The registered kind of ``function``, or None."""
    return next((name for name, f in KINDS.items() if f is function), None)


def resolve_kind(kind):
    """The function a sample of ``kind`` calls with its scenario.

    Raises:
        ValueError: ``kind`` is neither a registered name nor a dotted name
            of a function outside this package (naming the registered kinds).
        ImportError, AttributeError: a dotted name that does not import.
    """
    if kind in KINDS:
        return KINDS[kind]
    dotted = split_dotted(kind)
    if dotted is None:
        raise ValueError(f"is not a kind (kinds: {', '.join(KINDS)}; or 'package.module:function' of your own)")
    module, attr = dotted
    if module == "coopmanip" or module.startswith("coopmanip."):
        function = getattr(importlib.import_module(module), attr, None)
        name = own_function_name(function)
        hint = f": it is the registered kind '{name}'" if name else ""
        raise ValueError(f"names a module path of the project; name a registered kind instead{hint} "
                         f"(kinds: {', '.join(KINDS)})")
    return getattr(importlib.import_module(module), attr)
