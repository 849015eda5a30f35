"""Reading YAML into the scenario's dataclasses, and writing them back.

``TypedReader.merge(target, data, schema)`` merges plain YAML data (PyYAML's
dicts, lists and scalars) into ``target``, an instance of ``schema``: a
dataclass, one of Drake's bound config structs (``MultibodyPlantConfig``,
which lists its fields in ``__fields__``), or a ``list[...]`` / ``dict[str,
...]`` of them or of scalars. The semantics are those of Drake's
``yaml_load_typed`` (pydrake/common/yaml.py), which this replaces for the
scenario: fields not given keep their value, a list given replaces the list,
a mapping given updates the mapping key by key, a list entry that is a
dataclass starts from the dataclass's defaults; an int is promoted to a
float, a whole float demoted to an int, and a string read as a number by
Python's parser (PyYAML reads ``5e-4``, without a dot, as a string).

What it adds is the name of the field: every refusal is one line that names
the field by its dotted path (``controller.kawasaki.arm_gain[1]``) and says
what was expected, a type error included ("expected a number, got 'fast'"),
an unknown key with the nearest valid name.

A field may say more through its ``dataclasses.field`` metadata:

- ``size``: the attribute of the task space (systems/common/task_space.py)
  that gives the list's length (``"m"``, ``"sigma_o_size"``), for the
  message ("a list of 3 numbers") and for the checks of its values;
- ``sections``: a ``dict`` of typed sections written inline in its parent's
  mapping (``controller.kawasaki: {...}``): ``{name: section type}`` comes
  from the reader's ``section_types`` (the controller registry's), so this
  layer does not know which controllers exist.

``plain_data(obj)`` is the reverse: the tree of dicts, lists and scalars
that reads back into an equal object (sections inline, as they are read).
"""

import collections.abc
import copy
import dataclasses as dc
import difflib
import typing

import yaml

from coopmanip.diagrams.config.errors import ScenarioError, ScenarioTypeError

_NUMBER_WORDS = {float: "number", int: "whole number", bool: "true or false", str: "string"}


class Field(typing.NamedTuple):
    type: object
    metadata: collections.abc.Mapping


def fields_of(schema):
    """{name: Field(type, metadata)} of a dataclass (its annotations
    resolved, so ``from __future__ import annotations`` works) or of a bound
    Drake config struct (``__fields__``)."""
    if dc.is_dataclass(schema):
        hints = typing.get_type_hints(schema)
        return {f.name: Field(hints[f.name], f.metadata) for f in dc.fields(schema)}
    return {f.name: Field(f.type, {}) for f in schema.__fields__}


def is_struct(schema):
    return isinstance(schema, type) and (dc.is_dataclass(schema) or hasattr(schema, "__fields__"))


def sections_field(schema):
    """The name of ``schema``'s sections field (metadata ``sections``), or None."""
    if not dc.is_dataclass(schema):
        return None
    return next((f.name for f in dc.fields(schema) if f.metadata.get("sections")), None)


def size_of(field):
    """The task-space attribute naming the length of ``field`` (a list), or None."""
    return field.metadata.get("size")


def check_schema(schema, path=""):
    """Raises TypeError naming a field of the dataclass ``schema`` whose type
    the reader does not support (it supports float, int, bool, str,
    ``list[...]``, ``dict[str, ...]`` and nested dataclasses), or a field
    without a default (a section starts from its defaults)."""
    if not dc.is_dataclass(schema):
        raise TypeError(f"{path or schema!r}: a configuration type must be a dataclass, not {schema!r}")
    try:
        schema()
    except TypeError as e:
        raise TypeError(f"{schema.__name__}: every field needs a default ({e})") from None

    def check(kind, where):
        origin = typing.get_origin(kind)
        if kind in _NUMBER_WORDS:
            return
        if origin is list:
            check(typing.get_args(kind)[0], f"{where}[]")
        elif origin is dict and typing.get_args(kind)[0] is str:
            check(typing.get_args(kind)[1], f"{where}.<key>")
        elif is_struct(kind):
            for name, field in fields_of(kind).items():
                check(field.type, f"{where}.{name}")
        else:
            raise TypeError(f"{where}: the type {kind!r} cannot be read from YAML (use float, int, bool, str, "
                            "list[...], dict[str, ...] or a dataclass)")

    for name, field in fields_of(schema).items():
        check(field.type, f"{path or schema.__name__}.{name}")


def _words(schema, size=None, plural=False, keys="names"):
    """How a message names what ``schema`` expects: "a number", "a list of 3
    numbers", "a map from arm names to lists of 3 numbers"."""
    if schema in _NUMBER_WORDS:
        word = _NUMBER_WORDS[schema]
        if schema is bool:
            return word
        return f"{word}s" if plural else f"a {word}"
    origin = typing.get_origin(schema)
    if origin is list:
        (item,) = typing.get_args(schema)
        count = f"{size} " if size is not None else ""
        text = f"list{'s' if plural else ''} of {count}{_words(item, plural=True)}"
        return text if plural else f"a {text}"
    if origin is dict:
        (_, value) = typing.get_args(schema)
        text = f"map{'s' if plural else ''} from {keys} to {_words(value, size, plural=True)}"
        return text if plural else f"a {text}"
    return "mappings" if plural else "a mapping of fields"


class TypedReader:
    """Merges YAML data into a schema's objects, naming each bad field.

    Args:
        source: what to call the text in a message (a file, an option).
        section_types: {name: config dataclass} of the sections fields.
        sizes: ``f(attribute)`` -> int or None, the length a ``size``
            metadata names (None: unknown, the message gives no count).
        moved: {old dotted path: new dotted path} of keys that moved.
        keyed_maps: {dotted path: what its keys are} of mappings a list
            used to stand for (e.g. "arm name").
    """

    def __init__(self, *, source, section_types=None, sizes=None, moved=None, keyed_maps=None):
        self.source = source
        self.section_types = dict(section_types or {})
        self.sizes = sizes or (lambda attribute: None)
        self.moved = moved or {}
        self.keyed_maps = keyed_maps or {}

    def _type_error(self, path, value, expected):
        return ScenarioTypeError(path, value, expected, source=self.source)

    def merge(self, target, data, schema=None, path=""):
        """``target`` (not modified) updated by ``data``; a new object."""
        result = copy.deepcopy(target)
        self._merge_struct(result, data, schema or type(target), path)
        return result

    def _merge_struct(self, target, data, schema, path):
        if not isinstance(data, collections.abc.Mapping):
            raise self._type_error(path or "scenario", data, "a mapping of fields")
        fields = fields_of(schema)
        sections = sections_field(schema)
        visible = [name for name in fields if name != sections]
        if sections is not None:
            visible += list(self.section_types)
        for key, value in data.items():
            where = f"{path}.{key}" if path else str(key)
            if where in self.moved:
                raise ScenarioError(where, value, f"has moved: it is now '{self.moved[where]}'")
            if key in fields and key != sections:
                field = fields[key]
                current = getattr(target, key)
                setattr(target, key, self._value(current, value, field.type, where, size_of(field)))
            elif sections is not None and key in self.section_types:
                kind = self.section_types[key]
                held = getattr(target, sections)
                current = held.get(key)
                if not isinstance(current, kind):
                    current = kind()
                self._merge_struct(current, value, kind, where)
                held[key] = current
            else:
                close = difflib.get_close_matches(str(key), visible, n=1)
                hint = f" (did you mean '{close[0]}'?)" if close else ""
                raise ScenarioError(where, value, f"is not a field{hint} (fields here: {', '.join(visible)})")

    def _value(self, current, value, schema, path, size_key=None):
        """The value of a field of type ``schema`` that held ``current``, given ``value``."""
        size = self.sizes(size_key) if size_key else None
        if schema in _NUMBER_WORDS:
            return self._scalar(value, schema, path)
        origin = typing.get_origin(schema)
        if origin is list:
            if not isinstance(value, list):
                raise self._type_error(path, value, _words(schema, size))
            (item,) = typing.get_args(schema)
            return [self._new(entry, item, f"{path}[{i}]") for i, entry in enumerate(value)]
        if origin is dict:
            keys = self.keyed_maps.get(path)
            if keys is not None and isinstance(value, list):
                raise ScenarioError(path, value, f"is a map keyed by {keys} now, e.g. {{all: [...]}} for every "
                                    "arm or {arm_a: [...], arm_b: [...]}")
            if not isinstance(value, collections.abc.Mapping):
                raise self._type_error(path, value, _words(schema, size, keys=f"{keys}s" if keys else "names"))
            (_, item) = typing.get_args(schema)
            merged = dict(current or {})
            for key, entry in value.items():
                if not isinstance(key, str):
                    raise self._type_error(f"{path}.{key}", key, "a name (a string key)")
                merged[key] = self._value(merged.get(key), entry, item, f"{path}.{key}", size_key)
            return merged
        if is_struct(schema):
            target = copy.deepcopy(current) if current is not None else schema()
            self._merge_struct(target, value, schema, path)
            return target
        raise TypeError(f"{path}: the schema type {schema} is not supported")

    def _new(self, value, schema, path):
        """A list entry: a fresh ``schema`` (its defaults) merged with ``value``."""
        if is_struct(schema):
            return self._value(schema(), value, schema, path)
        return self._value(None, value, schema, path)

    def _scalar(self, value, schema, path):
        kind = type(value)
        if kind is schema:
            return value
        if schema is float and kind is int:
            return float(value)
        if schema is int and kind is float and value.is_integer():
            return int(value)
        if schema in (float, int) and kind is str:
            try:
                return schema(value)
            except ValueError:
                pass
        if schema is bool and value in ("true", "false"):
            return value == "true"
        raise self._type_error(path, value, _words(schema))


def plain_data(obj, schema=None):
    """``obj`` as dicts, lists and scalars: what ``TypedReader.merge`` reads
    back into an equal object (a sections field inline in its parent)."""
    schema = schema or type(obj)
    if is_struct(schema):
        out = {}
        sections = sections_field(schema)
        for name, field in fields_of(schema).items():
            if name == sections:
                for key, section in getattr(obj, name).items():
                    out[key] = plain_data(section)
            else:
                # Drake's bound structs may store a field under another name.
                attribute = obj._rewrite_yaml_dump_attr_name(name) if hasattr(
                    obj, "_rewrite_yaml_dump_attr_name") else name
                out[name] = plain_data(getattr(obj, attribute), field.type)
        return out
    origin = typing.get_origin(schema)
    if origin is list:
        (item,) = typing.get_args(schema)
        return [plain_data(entry, item) for entry in obj]
    if origin is dict:
        (_, item) = typing.get_args(schema)
        return {key: plain_data(value, item) for key, value in obj.items()}
    if schema in _NUMBER_WORDS:
        return schema(obj)
    raise TypeError(f"the schema type {schema} is not supported")


class _BlockDumper(yaml.SafeDumper):
    """Mappings in block style, lists of scalars on one line (Drake's
    SaveYamlFile layout)."""

    def serialize_node(self, node, parent, index):
        if isinstance(node, yaml.MappingNode):
            node.flow_style = len(node.value) == 0
        return super().serialize_node(node, parent, index)


def dump_yaml(data):
    """The YAML text of plain ``data`` (key order kept; floats exact)."""
    return yaml.dump(data, Dumper=_BlockDumper, default_flow_style=None, sort_keys=False, width=1 << 16)
