"""Loading a scenario as users do: the schema's loader with the registry's sections.

``load_scenario(name=..., filename=..., text=...)`` reads a shipped scenario
or a file, applies the ``--scenario-text`` overlays in order, types every
controller section by the registry's entries (a user's registered
controller included: ``controller.<name>: {...}``), and validates: the
shared sections generically (diagrams/config/validation.py), the selected
controller's section by its own entry (diagrams/controllers/registry.py).

It lives here, above the controllers layer, because typing the sections
needs the registry; the schema and its pure loader stay in
diagrams/config/scenario.py, which takes the section types as an argument.
"""

from coopmanip.diagrams.config.faults import FAULT_KINDS
from coopmanip.diagrams.config.scenario import load_scenario_texts, scenario_source
from coopmanip.diagrams.config.validation import validate as validate_shared_sections
from coopmanip.diagrams.controllers.registry import section_types, validate_controller


def load_scenario(*, name=None, filename=None, text=None):
    """Loads a scenario from a shipped name or a file, then applies ``text``.

    With neither ``name`` nor ``filename``, loads the default named scenario.
    ``text`` is one YAML string or a list of them, applied in order. The
    result is validated (``validate``).

    Raises:
        ScenarioError: naming the source (with line and column) of YAML that
            does not parse, the dotted path of an unknown or moved key (with
            the nearest valid name) or of a value of the wrong type, or the
            first field whose value cannot run.
    """
    texts = [scenario_source(name=name, filename=filename)]
    for overlay in [text] if isinstance(text, str) else (text or []):
        if overlay:
            texts.append((overlay, "--scenario-text"))
    scenario = load_scenario_texts(texts, section_types=section_types())
    validate(scenario)
    return scenario


def apply_scenario_text(text, *, source, defaults):
    """``defaults`` overridden by the YAML ``text``, sections typed by the
    registry; not validated."""
    return load_scenario_texts([(text, source)], section_types=section_types(), defaults=defaults)


def validate(scenario):
    """Raises ScenarioError naming the first field whose value cannot run:
    the shared sections, then the selected controller's own."""
    validate_shared_sections(scenario, fault_kinds=FAULT_KINDS)
    validate_controller(scenario)
