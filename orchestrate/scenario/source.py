"""Reading a user's input files: the text of a file (a missing or unreadable file is a
UserError) and YAML parsed into plain values while remembering where every node is, so that
each message can say ``scenario.yaml:12:5`` (scenario, sweep and estimation files alike).

Input files are data from anyone (docs/security.md): a file is at most MAX_BYTES, its
nesting at most MAX_DEPTH levels, and the values it expands to, aliases included, at most
MAX_NODES; beyond that the file is refused with the place (an alias bomb of a few hundred
bytes stops at the alias that passes the bound, before anything is expanded).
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

MAX_BYTES = 256 * 1024        # an input file's size (scenarios are a few kB)
MAX_DEPTH = 50                # nested mappings and lists (scenarios nest 6 deep)
MAX_NODES = 100_000           # values after expanding aliases (keys and values counted)
LIMITS_DOC = "see 'Limits' in docs/scenario.md"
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
        size = file.stat().st_size
        if size > MAX_BYTES:
            raise UserError(f"the {what} file is {size:,} bytes; input files are limited to "
                            f"{MAX_BYTES:,} bytes", Location(file),
                            f"keep large data in CSV files the {what} refers to "
                            f"({LIMITS_DOC})")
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
    """PyYAML's loader up to the node graph, bounded: every node's expanded size (nodes,
    aliases expanded) and height are known when it is composed, so an alias that would
    make the document expand beyond MAX_NODES or nest beyond MAX_DEPTH is refused where it
    stands, and so is nesting beyond MAX_DEPTH, before the composer recurses into it."""

    def __init__(self, stream: str, file: Path | None):
        yaml.reader.Reader.__init__(self, stream)
        yaml.scanner.Scanner.__init__(self)
        yaml.parser.Parser.__init__(self)
        yaml.composer.Composer.__init__(self)
        _Resolver.__init__(self)
        self.file = file
        self.depth = 0                           # collections open around the next node
        self.nodes = 0                           # nodes of the expanded document so far
        self.sizes: dict[int, tuple[int, int]] = {}   # id(node) -> (expanded size, height)

    def _where(self) -> Location:
        mark = self.peek_event().start_mark
        return Location(self.file, mark.line + 1, mark.column + 1)

    def _count(self, size: int, where: Location) -> None:
        self.nodes += size
        if self.nodes > MAX_NODES:
            raise UserError(f"the YAML expands to more than {MAX_NODES:,} values "
                            "(aliases expanded)", where,
                            f"write the values out instead of nesting aliases ({LIMITS_DOC})")

    def compose_node(self, parent: yaml.Node | None, index: object) -> yaml.Node:
        if self.check_event(yaml.AliasEvent):
            where = self._where()
            node = super().compose_node(parent, index)
            known = self.sizes.get(id(node))
            if known is None:
                raise UserError("a YAML alias refers to the mapping or list it is in", where,
                                "remove the alias (a value cannot contain itself)")
            if self.depth + known[1] > MAX_DEPTH:
                raise UserError(f"the YAML nests deeper than {MAX_DEPTH} levels here (aliases "
                                "expanded)", where, f"flatten the file ({LIMITS_DOC})")
            self._count(known[0], where)
            return node
        if self.depth >= MAX_DEPTH:
            raise UserError(f"the YAML nests deeper than {MAX_DEPTH} levels", self._where(),
                            f"flatten the file ({LIMITS_DOC})")
        where = self._where()
        self.depth += 1
        try:
            node = super().compose_node(parent, index)
        finally:
            self.depth -= 1
        children: list[yaml.Node] = (
            [n for pair in node.value for n in pair] if isinstance(node, yaml.MappingNode)
            else node.value if isinstance(node, yaml.SequenceNode) else [])
        size, height = 1, 1
        for child in children:
            child_size, child_height = self.sizes[id(child)]
            size += child_size
            height = max(height, child_height + 1)
        self.sizes[id(node)] = (size, height)
        self._count(1, where)
        return node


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


_BRACKETS = re.compile(r"""[\[\]{}\n"']|(?:^|(?<=\s))#""")
_QUOTED_END = {'"': re.compile(r'(?:[^"\\]|\\.)*"', re.S), "'": re.compile(r"(?:[^']|'')*'")}


def _flow_depth_at(text: str) -> Location | None:
    """Where flow brackets ([ and {; comments and quoted scalars skipped) first open
    MAX_DEPTH + 1 deep, when they go on to open 4 * MAX_DEPTH deep: PyYAML's scanner reads
    such a run ahead (50,000 brackets take it a second), so it is refused before the
    scanner sees it; the composer refuses what is between (``_Loader``)."""
    if text.count("[") + text.count("{") <= 4 * MAX_DEPTH:
        return None
    depth, first, line, line_start, pos = 0, None, 1, 0, 0
    while (match := _BRACKETS.search(text, pos)) is not None:
        char, pos = match.group(), match.end()
        if char == "\n":
            line, line_start = line + 1, pos
        elif char == "#":
            newline = text.find("\n", pos)
            pos = len(text) if newline < 0 else newline
        elif char in "\"'":
            before = text[line_start:match.start()].rstrip()
            if before and before[-1] not in ":-[{,?":
                continue                      # an apostrophe inside a plain scalar
            end = _QUOTED_END[char].match(text, pos)
            skipped = text[pos:end.end()] if end else text[pos:]
            line += skipped.count("\n")
            if "\n" in skipped:
                line_start = pos + skipped.rindex("\n") + 1
            pos += len(skipped)
        elif char in "[{":
            depth += 1
            if depth == MAX_DEPTH + 1 and first is None:
                first = (line, match.start() - line_start + 1)
            if depth >= 4 * MAX_DEPTH:
                assert first is not None
                return Location(None, *first)
        else:
            depth = max(0, depth - 1)
            if depth <= MAX_DEPTH:
                first = None
    return None


def parse_yaml(text: str, file: Path | None) -> tuple[object, Source]:
    """Parse YAML text into plain Python values plus the positions of every node."""
    base = file.parent if file is not None else Path.cwd()
    src = Source(file=file, base_dir=base, name=file.stem if file is not None else "scenario")
    if len(text) > MAX_BYTES:
        raise UserError(f"the YAML text is {len(text):,} characters; input files are limited "
                        f"to {MAX_BYTES:,} bytes", Location(file), LIMITS_DOC)
    deep = _flow_depth_at(text)
    if deep is not None:
        raise UserError(f"the YAML nests deeper than {MAX_DEPTH} levels",
                        Location(file, deep.line, deep.col), f"flatten the file ({LIMITS_DOC})")
    try:
        loader = _Loader(text, file)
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

