"""Strict YAML: a pre-check before ``yaml_load_typed`` sees a scenario or a rule file.

``yaml_load_typed`` converts scalars by the target type, so a quoted ``duration: "0.2"``
is read as 0.2, and PyYAML lets the last of two equal keys win. This module reads the
bytes itself and refuses, in one line naming the file and the place:

- a path that is not a regular file (a device such as ``/dev/zero``, a named pipe, a
  folder) or is larger than ``bounds.MAX_INPUT_BYTES``, before it is opened
  (:func:`check_input_file`);
- input that is not UTF-8 text (binary bytes, a NUL byte, an invalid sequence, with its byte
  offset); a UTF-8 byte-order mark is accepted and dropped;
- a mapping with the same key twice (naming the key and both lines);
- a value whose YAML type does not fit the schema field it goes into (a string where a
  number goes, a number where a string goes, a bool as a number), and unknown keys
  (:func:`check_schema`, for dataclass schemas and Drake's bound config structs);
- unknown keys of a plain mapping document such as the fuzzy rule file
  (:func:`check_keys`).

Tagged mappings (``!AdaptiveVariableImpedance {...}``) are kept as :class:`Tagged` pairs.
"""

import dataclasses
import math
import os
import pathlib
import re
import stat
import types
import typing
from collections.abc import Iterable

import yaml

from avic_drake.bounds import MAX_INPUT_BYTES
from avic_drake.errors import ConfigError

_Error = type[ConfigError]

# Characters YAML does not allow in a stream (YAML 1.1, 5.1), NUL first among them.
_CONTROL = re.compile("[\\x00-\\x08\\x0b\\x0c\\x0e-\\x1f\\x7f\\ufffe\\uffff]")


class Tagged(typing.NamedTuple):
    """A ``!Tag value`` node: the tag without its ``!`` and the value."""

    tag: str
    value: object


def _kind(mode: int) -> str:
    """What a non-regular file is, for the message."""
    for test, name in (
        (stat.S_ISCHR, "a character device"),
        (stat.S_ISBLK, "a block device"),
        (stat.S_ISFIFO, "a named pipe"),
        (stat.S_ISSOCK, "a socket"),
    ):
        if test(mode):
            return name
    return "a special file"


def check_input_file(
    path: str | pathlib.Path,
    *,
    error: _Error = ConfigError,
    limit: int = MAX_INPUT_BYTES,
    what: str = "a YAML file",
) -> os.stat_result:
    """The stat of ``path``, a regular file of at most ``limit`` bytes; ``error`` naming the
    file otherwise (missing, a folder, a device or named pipe, too large; ``what`` the file
    it should be). Nothing is opened, so a named pipe cannot block."""
    try:
        info = os.stat(path)
    except (FileNotFoundError, NotADirectoryError):
        raise error(f"{path}: file not found") from None
    except OSError as e:
        raise error(f"{path}: cannot read ({e.strerror or e})") from None
    if stat.S_ISDIR(info.st_mode):
        raise error(f"{path}: is a folder, not {what}")
    if not stat.S_ISREG(info.st_mode):
        raise error(f"{path}: is not a regular file ({_kind(info.st_mode)}); give {what}")
    _check_size(path, info.st_size, limit, error)
    return info


def _check_size(path: str | pathlib.Path, size: int, limit: int, error: _Error) -> None:
    if size > limit:
        raise error(
            f"{path}: is {size} bytes, larger than the limit of {limit} bytes "
            f"({limit / 1e6:g} MB) of an input file"
        )


def read_bytes(
    path: str | pathlib.Path,
    *,
    error: _Error = ConfigError,
    limit: int = MAX_INPUT_BYTES,
    what: str = "a YAML file",
) -> bytes:
    """The bytes of ``path`` after :func:`check_input_file`; opened non-blocking and checked
    again on the open file, and read to at most ``limit`` bytes, so a file swapped or grown
    after the check cannot block or fill memory."""
    check_input_file(path, error=error, limit=limit, what=what)
    try:
        fd = os.open(path, os.O_RDONLY | os.O_NONBLOCK | os.O_NOCTTY | os.O_CLOEXEC)
    except OSError as e:
        raise error(f"{path}: cannot read ({e.strerror or e})") from None
    with os.fdopen(fd, "rb") as file:
        mode = os.fstat(fd).st_mode
        if not stat.S_ISREG(mode):
            raise error(f"{path}: is not a regular file ({_kind(mode)}); give {what}")
        try:
            data = file.read(limit + 1)
        except OSError as e:
            raise error(f"{path}: cannot read ({e.strerror or e})") from None
    if len(data) > limit:
        raise error(
            f"{path}: grew past the limit of {limit} bytes ({limit / 1e6:g} MB) of an input "
            "file while it was read"
        )
    return data


def read_text(path: str | pathlib.Path, *, error: _Error = ConfigError) -> str:
    """The file's text: UTF-8 (with or without a BOM), from a regular file of at most
    MAX_INPUT_BYTES (:func:`read_bytes`); ``error`` naming the file otherwise."""
    return decode_text(read_bytes(path, error=error), str(path), error=error)


def decode_text(data: bytes, name: str, *, error: _Error = ConfigError) -> str:
    """``data`` decoded as UTF-8 text, or ``error`` saying where it is not."""
    bom = 3 if data.startswith(b"\xef\xbb\xbf") else 0
    try:
        text = data[bom:].decode("utf-8")
    except UnicodeDecodeError as e:
        raise error(
            f"{name}: not UTF-8 text (byte 0x{data[bom + e.start]:02x} at offset {bom + e.start}); "
            "a scenario or rule file must be a UTF-8 YAML text file"
        ) from None
    bad = _CONTROL.search(text)
    if bad:
        offset = bom + len(text[: bad.start()].encode())
        raise error(
            f"{name}: not a text file (control character {ord(bad.group()):#04x} at byte "
            f"offset {offset})"
        )
    return text


class _StrictLoader(yaml.SafeLoader):
    """SafeLoader that refuses duplicate keys and keeps tags as :class:`Tagged`."""

    def construct_mapping(self, node: yaml.MappingNode, deep: bool = False) -> dict:
        seen: dict[object, int] = {}
        merge: int | None = None
        for key_node, _ in node.value:
            if key_node.tag == "tag:yaml.org,2002:merge":
                # Two merge keys: the last one won silently (a fresh audit).
                line = key_node.start_mark.line + 1
                if merge is not None:
                    raise _DuplicateKeyError("<<", merge, line)
                merge = line
                continue
            key = self.construct_object(key_node, deep=True)
            try:
                hash(key)
            except TypeError:
                raise yaml.constructor.ConstructorError(
                    None, None, f"a mapping key must be a scalar, got {key!r}", key_node.start_mark
                ) from None
            line = key_node.start_mark.line + 1
            if key in seen:
                raise _DuplicateKeyError(key, seen[key], line)
            seen[key] = line
        return super().construct_mapping(node, deep=deep)


class _DuplicateKeyError(Exception):
    def __init__(self, key: object, first: int, second: int):
        self.key, self.first, self.second = key, first, second


def _tagged(loader: _StrictLoader, suffix: str, node: yaml.Node) -> Tagged:
    if isinstance(node, yaml.MappingNode):
        return Tagged(suffix, loader.construct_mapping(node, deep=True))
    if isinstance(node, yaml.SequenceNode):
        return Tagged(suffix, loader.construct_sequence(node, deep=True))
    return Tagged(suffix, loader.construct_scalar(node))


_StrictLoader.add_multi_constructor("!", _tagged)

# YAML 1.2 floats, as Drake's yaml-cpp reads them: PyYAML (YAML 1.1) takes ``1.0e9`` or
# ``1e-8`` (no sign, no dot) for strings. Plain scalars only: a quoted "1e9" stays a string.
_FLOAT_1_2 = re.compile(
    r"""^(?:[-+]?(?:\.[0-9]+|[0-9]+(?:\.[0-9]*)?)(?:[eE][-+]?[0-9]+)?
    |[-+]?\.(?:inf|Inf|INF)|\.(?:nan|NaN|NAN))$""",
    re.VERBOSE,
)
_StrictLoader.yaml_implicit_resolvers = {
    key: list(value) for key, value in yaml.SafeLoader.yaml_implicit_resolvers.items()
}
_StrictLoader.add_implicit_resolver("tag:yaml.org,2002:float", _FLOAT_1_2, list("-+0123456789."))


def _construct_float(loader: yaml.SafeLoader, node: yaml.ScalarNode) -> object:
    text = loader.construct_scalar(node)
    if re.fullmatch(r"[-+]?[0-9]+", text):
        return int(text)
    return yaml.SafeLoader.construct_yaml_float(loader, node)


_StrictLoader.add_constructor("tag:yaml.org,2002:float", _construct_float)

#: YAML 1.1 integers that a reader takes for something else: base 60 (``1:30`` is 90) and a
#: leading zero (``010`` is octal 8). A fresh audit found both loaded without a word.
_AMBIGUOUS_INT = re.compile(r"[-+]?(?:[0-9][0-9_]*(?::[0-5]?[0-9])+|0[0-7_]+)")


def _construct_int(loader: yaml.SafeLoader, node: yaml.ScalarNode) -> object:
    text = loader.construct_scalar(node)
    if _AMBIGUOUS_INT.fullmatch(text):
        value = yaml.SafeLoader.construct_yaml_int(loader, node)
        raise yaml.constructor.ConstructorError(
            None,
            None,
            f"{text!r} is a YAML 1.1 {'base-60' if ':' in text else 'octal'} integer "
            f"({value}); write the number in decimal, or quote it for a string",
            node.start_mark,
        )
    return yaml.SafeLoader.construct_yaml_int(loader, node)


_StrictLoader.add_constructor("tag:yaml.org,2002:int", _construct_int)


#: Deepest nesting of mappings and lists a document may have. The deepest built-in file
#: (the cell's directives) nests 7 levels; past ~330 PyYAML's recursive composer raised
#: RecursionError, a traceback (a fresh audit: a 1 kB scenario of nested lists), and every
#: typed loader recurses too.
MAX_NESTING = 64


#: Largest integer a document may hold (int64): a 400-digit integer overflowed the float
#: conversion of the field rules, a traceback (a fresh audit).
MAX_INTEGER = 2**63 - 1


def _nesting_depth(document: object) -> tuple[int, tuple[str, int] | None]:
    """(levels of mappings and lists, (key path, value) of the first integer above
    :data:`MAX_INTEGER` or None) of a parsed document; iterative, no recursion limit."""
    deepest, huge, stack = 0, None, [(document, 1, "")]
    while stack:
        node, depth, path = stack.pop()
        if isinstance(node, Tagged):
            stack.append((node.value, depth, path))
            continue
        if isinstance(node, bool):
            continue
        if isinstance(node, int):
            if abs(node) > MAX_INTEGER and huge is None:
                huge = (path, node)
            continue
        if isinstance(node, dict):
            children = [(v, f"{path}.{k}" if path else str(k)) for k, v in node.items()]
            children += [(k, path) for k in node]
        elif isinstance(node, list):
            children = [(v, f"{path}[{i}]") for i, v in enumerate(node)]
        else:
            continue
        deepest = max(deepest, depth)
        if depth <= MAX_NESTING:
            stack.extend((child, depth + 1, where) for child, where in children)
    return deepest, huge


def parse(text: str, name: str, *, error: _Error = ConfigError) -> object:
    """The YAML document in ``text``; ``error`` naming ``name`` and the line if it is malformed,
    or if it nests mappings and lists deeper than :data:`MAX_NESTING`."""
    try:
        document = _parse(text, name, error=error)
    except RecursionError:
        document, depth, huge = None, math.inf, None
    else:
        depth, huge = _nesting_depth(document)
    if depth > MAX_NESTING:
        raise error(
            f"{name}: mappings and lists nested more than {MAX_NESTING} levels deep (no "
            "avic-drake file needs more than a few)"
        )
    if huge is not None:
        where, value = huge
        digits = str(abs(value))
        raise error(
            f"{name}: {where or 'the document'}: the integer {'-' if value < 0 else ''}"
            f"{digits[:6]}... ({len(digits)} digits) is too large (at most 2**63 - 1)"
        )
    return document


def _parse(text: str, name: str, *, error: _Error) -> object:
    try:
        return yaml.load(text, Loader=_StrictLoader)  # noqa: S506 - _StrictLoader is a SafeLoader
    except _DuplicateKeyError as e:
        raise error(
            f"{name}: line {e.second}: the key {e.key!r} appears twice (first on line {e.first})"
        ) from None
    except yaml.YAMLError as e:
        mark = getattr(e, "problem_mark", None)
        where = f"line {mark.line + 1}: " if mark is not None else ""
        problem = getattr(e, "problem", None) or str(e).splitlines()[0]
        raise error(f"{name}: {where}invalid YAML ({problem})") from None


def load_file(path: str | pathlib.Path, *, error: _Error = ConfigError) -> tuple[str, object]:
    """(text, document) of a YAML file, strictly (see the module docstring)."""
    text = read_text(path, error=error)
    return text, parse(text, str(path), error=error)


def check_keys(
    mapping: object,
    allowed: Iterable[str],
    where: str,
    *,
    required: Iterable[str] = (),
    error: _Error = ConfigError,
) -> None:
    """``mapping`` is a dict whose keys are all in ``allowed`` and include ``required``."""
    allowed = tuple(allowed)
    if not isinstance(mapping, dict):
        raise error(
            f"{where}: expected a mapping with keys {', '.join(allowed)}, got "
            f"{type(mapping).__name__}"
        )
    for key in mapping:
        if key not in allowed:
            raise error(f"{where}: unknown key {key!r} (expected {', '.join(allowed)})")
    for key in required:
        if key not in mapping:
            raise error(f"{where}: missing key {key!r}")


def schema_fields(schema: type) -> dict[str, object] | None:
    """Field name -> type of a dataclass or of a Drake bound struct (``__fields__``)."""
    if dataclasses.is_dataclass(schema):
        return typing.get_type_hints(schema)
    drake_fields = getattr(schema, "__fields__", None)
    if isinstance(drake_fields, tuple) and all(hasattr(f, "name") for f in drake_fields):
        return {f.name: f.type for f in drake_fields}
    return None


def _type_name(schema: object) -> str:
    return getattr(schema, "__name__", str(schema))


def _yaml_kind(value: object) -> str:
    if isinstance(value, bool):
        return f"the boolean {str(value).lower()}"
    if isinstance(value, str):
        return f"the string {value!r}"
    if isinstance(value, (int, float)):
        return f"the number {value!r}"
    if value is None:
        return "null"
    if isinstance(value, list):
        return "a list"
    if isinstance(value, dict):
        return "a mapping"
    return repr(value)


#: Unions whose values must carry their tag (:func:`require_tag`).
_TAG_REQUIRED: set[frozenset] = set()


def require_tag(union: object) -> None:
    """Values of ``union`` (a ``A | B | ...`` of dataclasses) must name their alternative
    by tag in a document: Drake's yaml_load_typed reads an untagged mapping as the first
    alternative, which for a list of controllers silently ran ``{name: AVIC}`` as IC."""
    _TAG_REQUIRED.add(frozenset(typing.get_args(union)))


def check_schema(
    schema: object, value: object, where: str = "", *, error: _Error = ConfigError
) -> None:
    """Raise ``error`` at the first value of the parsed document ``value`` that does not
    have the YAML type of its ``schema`` field, or at the first unknown key.

    ``where`` is the dotted path so far (``controllers[1].pi.kp``). Floats take YAML ints
    and floats (``.inf`` and ``.nan`` included: finiteness is the validators' job), not
    strings or bools; ints take ints only; strings take strings only; bools take bools only.
    """
    name = where or "top level"
    origin = typing.get_origin(schema)
    if origin in (typing.Union, types.UnionType):
        options = typing.get_args(schema)
        if value is None and type(None) in options:
            return
        options = tuple(o for o in options if o is not type(None))
        if isinstance(value, Tagged):
            match = [o for o in options if _type_name(o) == value.tag]
            if not match:
                names = ", ".join(f"!{_type_name(o)}" for o in options)
                raise error(f"{name}: the tag !{value.tag} is not one of {names}")
            check_schema(match[0], value.value, where, error=error)
            return
        if frozenset(options) in _TAG_REQUIRED:
            names = ", ".join(f"!{_type_name(o)}" for o in options)
            raise error(f"{name}: a tag is needed to say which one it is ({names})")
        # Untagged: Drake's yaml_load_typed reads it as the first alternative.
        check_schema(options[0], value, where, error=error)
        return
    if isinstance(value, Tagged):
        if value.tag != _type_name(schema):
            raise error(f"{name}: the tag !{value.tag} does not fit {_type_name(schema)}")
        value = value.value
    fields = schema_fields(schema)  # type: ignore[arg-type]
    if fields is not None:
        if not isinstance(value, dict):
            raise error(
                f"{name}: expected a mapping of {_type_name(schema)} fields, "
                f"got {_yaml_kind(value)}"
            )
        for key, item in value.items():
            if key not in fields:
                known = ", ".join(fields)
                raise error(
                    f"{where + '.' if where else ''}{key}: unknown field of "
                    f"{_type_name(schema)} (fields: {known})"
                )
            check_schema(fields[key], item, f"{where}.{key}" if where else str(key), error=error)
        return
    if origin is list:
        if not isinstance(value, list):
            raise error(f"{name}: expected a list, got {_yaml_kind(value)}")
        (item_type,) = typing.get_args(schema)
        for index, item in enumerate(value):
            check_schema(item_type, item, f"{where}[{index}]", error=error)
        return
    if origin is dict:
        if not isinstance(value, dict):
            raise error(f"{name}: expected a mapping, got {_yaml_kind(value)}")
        key_type, item_type = typing.get_args(schema)
        for key, item in value.items():
            check_schema(key_type, key, f"{where} key", error=error)
            check_schema(item_type, item, f"{where}.{key}", error=error)
        return
    if schema is float:
        if isinstance(value, bool) or not isinstance(value, (int, float)):
            raise error(f"{name}: expected a number, got {_yaml_kind(value)}")
    elif schema is int:
        if isinstance(value, bool) or not isinstance(value, int):
            raise error(f"{name}: expected an integer, got {_yaml_kind(value)}")
    elif schema is bool:
        if not isinstance(value, bool):
            raise error(f"{name}: expected true or false, got {_yaml_kind(value)}")
    elif schema is str and not isinstance(value, str):
        raise error(f"{name}: expected a string, got {_yaml_kind(value)}")


def load_typed_file(schema: type, path: str | pathlib.Path, *, error: _Error = ConfigError):
    """An instance of the dataclass ``schema`` from a YAML file, strictly: :func:`load_file`,
    a mapping at the top level, :func:`check_schema`, then Drake's ``yaml_load_typed`` with
    the default instance as defaults. Every failure is ``error`` naming the file (and the
    dotted key). The one typed loader of scenarios, sweep specs and comparison matrices.
    """
    from pydrake.common.yaml import yaml_load_typed

    text, raw = load_file(path, error=error)
    if not isinstance(raw, dict):
        raise error(f"{path}: the top level must be a mapping of {schema.__name__} fields")
    try:
        check_schema(schema, raw, error=error)
    except error as e:
        raise error(f"{path}: {e}") from None
    try:
        return yaml_load_typed(schema=schema, data=text, defaults=schema())
    except Exception as e:  # yaml_load_typed raises RuntimeError/ValueError/AssertionError
        detail = str(e).splitlines()[0] if str(e) else type(e).__name__
        raise error(f"{path}: {detail}") from None
