"""Reading a user's input files: the text of a file (a missing or unreadable file is a
UserError) and YAML parsed into plain values while remembering where every node is, so that
each message can say ``scenario.yaml:12:5`` (scenario and sweep files alike).
"""

from __future__ import annotations

import math
import re
from collections.abc import Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import yaml

from orchestrate.errors import Location, UserError

Position = tuple[int, int]
NodePath = tuple[str | int, ...]


@dataclass
class Source:
    """Where a scenario came from: file, folder for relative paths, node positions."""

    file: Path | None
    base_dir: Path
    name: str
    values: dict[NodePath, Position] = field(default_factory=dict)
    keys: dict[NodePath, Position] = field(default_factory=dict)

    def where(self, path: Sequence[str | int], key: bool = False) -> Location:
        found: NodePath = ()
        for element in path:
            if (*found, element) in self.values:
                found = (*found, element)
        table = self.keys if key and found in self.keys and len(found) == len(path) else None
        pos = (table or self.values).get(found)
        if pos is None:
            return Location(self.file)
        return Location(self.file, pos[0], pos[1])


    def keys_at(self, path: Sequence[str | int]) -> set[str]:
        """Keys present in the mapping at path."""
        n = len(path)
        return {str(k[n]) for k in self.keys
                if len(k) == n + 1 and tuple(k[:n]) == tuple(path)}

    @classmethod
    def of_data(cls, base_dir: str | Path | None, name: str) -> Source:
        """The source of input given as Python data (paths relative to base_dir)."""
        return cls(file=None, base_dir=Path(base_dir) if base_dir else Path.cwd(), name=name)


def read_input_file(file: Path, what: str) -> str:
    """The text of a user's input file; a missing or unreadable file is a UserError."""
    try:
        return file.read_text(encoding="utf-8")
    except FileNotFoundError:
        raise UserError(f"{what} file not found", Location(file),
                        "check the path (it is relative to the current directory)") from None
    except (OSError, UnicodeDecodeError) as exc:
        raise UserError(f"cannot read the {what} file: {exc}", Location(file)) from None


# ---- YAML with positions ---------------------------------------------------------------------


class _Resolver(yaml.resolver.BaseResolver):
    """YAML 1.2 core schema: true/false only, 1e-10 is a number, no yes/no/on/off."""


_Resolver.add_implicit_resolver(
    "tag:yaml.org,2002:bool", re.compile(r"^(?:true|True|TRUE|false|False|FALSE)$"),
    list("tTfF"))
_Resolver.add_implicit_resolver(
    "tag:yaml.org,2002:int", re.compile(r"^(?:[-+]?[0-9]+|0o[0-7]+|0x[0-9a-fA-F]+)$"),
    list("-+0123456789"))
_Resolver.add_implicit_resolver(
    "tag:yaml.org,2002:float",
    re.compile(r"^(?:[-+]?(?:\.[0-9]+|[0-9]+(?:\.[0-9]*)?)(?:[eE][-+]?[0-9]+)?"
               r"|[-+]?\.(?:inf|Inf|INF)|\.(?:nan|NaN|NAN))$"),
    list("-+0123456789."))
_Resolver.add_implicit_resolver(
    "tag:yaml.org,2002:null", re.compile(r"^(?:~|null|Null|NULL|)$"), ["~", "n", "N", ""])


class _Loader(yaml.reader.Reader, yaml.scanner.Scanner, yaml.parser.Parser,
              yaml.composer.Composer, _Resolver):
    def __init__(self, stream: str):
        yaml.reader.Reader.__init__(self, stream)
        yaml.scanner.Scanner.__init__(self)
        yaml.parser.Parser.__init__(self)
        yaml.composer.Composer.__init__(self)
        _Resolver.__init__(self)


def _mark(node: yaml.Node) -> Position:
    return node.start_mark.line + 1, node.start_mark.column + 1


def _scalar(node: yaml.ScalarNode, file: Path | None) -> object:
    tag, text = node.tag, node.value
    if tag == "tag:yaml.org,2002:str":
        return text
    if tag == "tag:yaml.org,2002:null":
        return None
    if tag == "tag:yaml.org,2002:bool":
        return text.lower() == "true"
    try:
        if tag == "tag:yaml.org,2002:int":
            return int(text, 0) if text[:2] in ("0o", "0x") else int(text)
        if tag == "tag:yaml.org,2002:float":
            low = text.lower()
            if low.endswith(".inf"):
                return -math.inf if low.startswith("-") else math.inf
            return math.nan if low == ".nan" else float(text)
    except ValueError:
        raise UserError(f"{text!r} is not a valid {tag.rsplit(':', 1)[-1]}",
                        Location(file, *_mark(node))) from None
    raise UserError(f"unsupported YAML tag {tag}", Location(file, *_mark(node)),
                    "remove the tag; scenario files hold plain mappings, lists, numbers, "
                    "true/false and text")


def _to_python(node: yaml.Node, path: NodePath, src: Source) -> object:
    src.values[path] = _mark(node)
    if isinstance(node, yaml.MappingNode):
        out: dict[Any, object] = {}
        for key_node, value_node in node.value:
            if not isinstance(key_node, yaml.ScalarNode):
                raise UserError("a mapping key must be a plain word or number",
                                Location(src.file, *_mark(key_node)))
            key = _scalar(key_node, src.file)
            if not isinstance(key, str):
                key = key_node.value  # numbers or true/false as keys: keep the text
            if key in out:
                first = src.keys[(*path, key)]
                raise UserError(f"duplicate key {key!r} (first at line {first[0]})",
                                Location(src.file, *_mark(key_node)),
                                "keep one of the two entries")
            src.keys[(*path, key)] = _mark(key_node)
            out[key] = _to_python(value_node, (*path, key), src)
        return out
    if isinstance(node, yaml.SequenceNode):
        return [_to_python(item, (*path, i), src) for i, item in enumerate(node.value)]
    assert isinstance(node, yaml.ScalarNode)
    return _scalar(node, src.file)


def parse_yaml(text: str, file: Path | None) -> tuple[object, Source]:
    """Parse YAML text into plain Python values plus the positions of every node."""
    base = file.parent if file is not None else Path.cwd()
    src = Source(file=file, base_dir=base, name=file.stem if file is not None else "scenario")
    try:
        loader = _Loader(text)
        try:
            node = loader.get_single_node()
        finally:
            loader.dispose()
    except yaml.MarkedYAMLError as exc:
        mark = exc.problem_mark or exc.context_mark
        where = Location(file, mark.line + 1, mark.column + 1) if mark else Location(file)
        problem = str(exc.problem or exc.context or "invalid YAML")
        raise UserError(f"YAML syntax error: {problem}", where,
                        "check indentation, colons and quotes near this place") from None
    except yaml.YAMLError as exc:
        raise UserError(f"YAML error: {exc}", Location(file)) from None
    if node is None:
        return None, src
    return _to_python(node, (), src), src

