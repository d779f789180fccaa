"""Typed YAML loading whose every failure is one :class:`ConfigError` line.

:func:`load_typed` wraps :func:`pydrake.common.yaml.yaml_load_typed` (unknown
keys rejected, ``defaults`` layered under the document, maps merged key by
key) and turns what it raises into a :class:`~rwalk_drake.common.errors.ConfigError`
naming the source and the problem:

* malformed YAML: the parser's complaint and its line and column;
* an unknown key or a value of the wrong shape: Drake's message;
* a string where a number belongs (``duration: "ten"``): the field's dotted
  path, which Drake's own ``ValueError`` does not give.
"""

# No `from __future__ import annotations`: the schemas' field types are read here.

import copy
import dataclasses
import pathlib
import types
import typing
from typing import Any, TypeVar

import yaml
from pydrake.common.yaml import yaml_load_typed

from rwalk_drake.common.errors import ConfigError

T = TypeVar("T")


def load_typed(
    schema: type[T],
    *,
    source: str,
    filename: str | pathlib.Path | None = None,
    data: str | None = None,
    defaults: T | None = None,
) -> T:
    """``schema`` loaded from ``filename`` or ``data`` on top of ``defaults``.

    Args:
        schema: A dataclass type.
        source: How the message names the input, e.g. "config file 'a.yaml'"
            or "--set 'walk: {duration: 3}'".
        filename: A YAML file (exactly one of ``filename`` and ``data``).
        data: YAML text.
        defaults: The values the document is layered on (not modified);
            ``schema()`` if None.

    Raises:
        ConfigError: The file is missing or unreadable, the YAML is malformed,
            a key is unknown or a value has the wrong type.
    """
    if (filename is None) == (data is None):
        raise ValueError("give exactly one of filename and data")
    if filename is not None:
        path = pathlib.Path(filename)
        if not path.is_file():
            raise ConfigError(f"{source} not found")
        try:
            data = path.read_text()
        except (OSError, UnicodeDecodeError) as err:
            raise ConfigError(f"{source} cannot be read: {err}") from None
    defaults = schema() if defaults is None else defaults
    if _is_empty(data):
        return copy.deepcopy(defaults)
    try:
        return yaml_load_typed(schema=schema, data=data, defaults=defaults)
    except yaml.YAMLError as err:
        raise ConfigError(f"{source} is not valid YAML: {_describe_yaml_error(err)}") from None
    except (RuntimeError, ValueError, TypeError, AttributeError) as err:
        try:
            document = yaml.safe_load(data)
        except yaml.YAMLError:
            document = None
        misfit = _first_misfit(schema, document, "")
        if misfit is not None:
            raise ConfigError(f"{source}: {misfit}") from None
        lines = str(err).strip().splitlines()
        raise ConfigError(f"{source}: {lines[0] if lines else type(err).__name__}") from None


def _is_empty(data: str) -> bool:
    """Whether ``data`` holds no YAML document at all (blank, or comments only)."""
    try:
        return yaml.safe_load(data) is None
    except yaml.YAMLError:
        return False


def _describe_yaml_error(err: yaml.YAMLError) -> str:
    problem = getattr(err, "problem", None) or str(err).strip().splitlines()[0]
    mark = getattr(err, "problem_mark", None)
    if mark is not None:
        return f"{problem} (line {mark.line + 1}, column {mark.column + 1})"
    return str(problem)


def _field_names(schema: type) -> list[str]:
    return [f.name for f in dataclasses.fields(schema)] if dataclasses.is_dataclass(schema) else []


def _wanted(name: str, wanted: str, value: Any) -> str:
    return f"{name} must be {wanted}; got {value!r}"


_PRIMITIVES = {float: "a number", int: "an integer", str: "a string", bool: "true or false"}


def _fits_primitive(schema: type, value: Any) -> bool:
    """Whether Drake's loader converts ``value`` to ``schema`` (float, int, str, bool)."""
    kind = type(value)
    if kind is schema or (schema is float and kind is int):
        return True
    if schema is int and kind is float:
        return value.is_integer()
    if schema in (float, int) and kind is str:
        try:
            schema(value)
        except ValueError:
            return False
        return True
    return schema is bool and value in ("true", "false")


def _first_misfit(schema: Any, value: Any, path: str) -> str | None:
    """What is wrong with the first value in ``value`` that does not fit
    ``schema`` (naming its dotted path), else None."""
    name = path or "the document"
    origin = typing.get_origin(schema)
    args = typing.get_args(schema)
    if origin in (typing.Union, types.UnionType):
        inner = [a for a in args if a is not type(None)]
        if value is None and type(None) in args:
            return None
        return _first_misfit(inner[0], value, path) if len(inner) == 1 else None
    if schema in _PRIMITIVES:
        if _fits_primitive(schema, value):
            return None
        return _wanted(name, _PRIMITIVES[schema], value)
    if dataclasses.is_dataclass(schema):
        if not isinstance(value, dict):
            return _wanted(name, f"a mapping with keys among {_field_names(schema)}", value)
        hints = typing.get_type_hints(schema)
        for key, item in value.items():
            if key not in hints:
                return f"unknown key '{key}' in {name}; valid keys are: {_field_names(schema)}"
            found = _first_misfit(hints[key], item, f"{path}.{key}" if path else key)
            if found is not None:
                return found
        return None
    if origin is dict:
        if not isinstance(value, dict):
            return _wanted(name, "a mapping", value)
        for key, item in value.items():
            found = _first_misfit(args[1], item, f"{path}.{key}" if path else str(key))
            if found is not None:
                return found
        return None
    if origin is list:
        if not isinstance(value, list):
            return _wanted(name, "a list", value)
        for i, item in enumerate(value):
            found = _first_misfit(args[0], item, f"{path}[{i}]")
            if found is not None:
                return found
    return None
