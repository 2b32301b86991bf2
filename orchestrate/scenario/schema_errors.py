"""The one layer between pydantic and the user, shared by every input file (scenario and
sweep files): the strict base model, and the translation of the first validation error into
one UserError at the file:line:col the source recorded, with the fix.

Each file type states what is its own in a :class:`FileSchema`: its root model, how to drop
the tags pydantic adds to locations for unions, which model holds the mapping at a location,
and the messages of its own union types; the rest (unknown and missing keys, the order of
errors, the wording of pydantic's messages, empty files) is written here once.
"""

from __future__ import annotations

import re
from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass
from typing import Any, Generic, TypeVar

from pydantic import BaseModel, ConfigDict, ValidationError

from orchestrate.errors import Location, UserError, close_matches
from orchestrate.scenario.source import Source

Loc = tuple[str | int, ...]
ErrorDict = Mapping[str, Any]
SCALAR_TAGS = ("bool", "int", "float", "str")   # member names of a bool|int|float|str union
_NAME = re.compile(r"[A-Za-z_][A-Za-z0-9_]*")


class Strict(BaseModel):
    """Unknown keys are errors, no type coercion, immutable."""

    model_config = ConfigDict(extra="forbid", strict=True, frozen=True)


def dotted(loc: Sequence[str | int], whole: str) -> str:
    """fmus.heli.parameters['a.b'], metrics[0]; whole for the empty location."""
    out = ""
    for element in loc:
        if isinstance(element, int):
            out += f"[{element}]"
        elif _NAME.fullmatch(element):
            out += ("." if out else "") + element
        else:
            out += f"[{element!r}]"
    return out or whole


def pydantic_text(err: ErrorDict) -> str:
    """pydantic's message without the alternatives that only concern Python callers."""
    return re.sub(r" or (instance of \w+|object to extract fields from)", "", err["msg"])


def shown_input(err: ErrorDict) -> str:
    """' (got 3)' for a scalar input, '' for a mapping or list."""
    got = err.get("input")
    return f" (got {got!r})" if not isinstance(got, dict | list) else ""


def description(model: type[BaseModel] | None, name: object) -> str | None:
    """The description of field name of model, if both exist."""
    if model is None or not isinstance(name, str) or name not in model.model_fields:
        return None
    return model.model_fields[name].description


M = TypeVar("M", bound=BaseModel)
# (raw location, location without union tags, the data) -> something about that place
Locator = Callable[[Loc, Loc, Any], Any]
Special = Callable[[ErrorDict, Loc, Source, Any], UserError | None]


@dataclass(frozen=True)
class FileSchema(Generic[M]):
    """What one kind of input file adds to the shared translation."""

    model: type[M]
    what: str                                    # "scenario", "sweep file"
    whole: str                                   # how messages name the top level
    example: str                                 # the file a user starts from
    strip: Callable[[Loc], Loc]                  # drop pydantic's union tags
    model_at: Locator                            # the model of the mapping at a location
    field_fix: Locator                           # the fix of a value's error (or None)
    special: Special                             # the file's own messages (or None)

    def validate(self, data: object, src: Source) -> M:
        """Validate parsed data; raise the first problem as a UserError."""
        if data is None:
            raise UserError(f"the {self.what} is empty", Location(src.file),
                            f"start from {self.example}")
        if not isinstance(data, dict):
            raise UserError(f"the {self.what} must be a mapping (key: value lines) at the "
                            "top level", src.where(()), f"start from {self.example}")
        try:
            return self.model.model_validate(data)
        except ValidationError as exc:
            raise self.message(self.first_error(exc, src), src, data) from None

    def first_error(self, exc: ValidationError, src: Source) -> ErrorDict:
        """The first problem in document order; an unknown key wins over a missing key of
        the same mapping (it is usually the missing key misspelt)."""
        def order(err: ErrorDict) -> tuple[int, int]:
            where = src.where(self.strip(tuple(err["loc"])),
                              key=err["type"] == "extra_forbidden")
            return (where.line or 0, where.col or 0)

        errors = sorted(exc.errors(), key=order)
        first = errors[0]
        if first["type"] == "missing":
            parent = tuple(first["loc"][:-1])
            for err in errors:
                if err["type"] == "extra_forbidden" and tuple(err["loc"][:-1]) == parent:
                    return err
        return first

    def message(self, err: ErrorDict, src: Source, data: Any) -> UserError:
        raw_loc: Loc = tuple(err["loc"])
        loc = self.strip(raw_loc)
        kind = err["type"]
        if kind == "extra_forbidden":
            model = self.model_at(raw_loc[:-1], loc[:-1], data)
            allowed = list(model.model_fields) if _is_model(model) else []
            key = str(loc[-1])
            hint = close_matches(key, allowed)
            present = src.keys_at(loc[:-1])
            missing = [k for k in allowed if k not in present
                       and model.model_fields[k].is_required()]
            fix = (hint + " " if hint else "") + "allowed keys here: " + ", ".join(allowed)
            if missing:
                fix += "; missing: " + ", ".join(missing)
            return UserError(f"unknown key {key!r} in {dotted(loc[:-1], self.whole)}",
                             src.where(loc, key=True), fix)
        if kind == "missing":
            model = self.model_at(raw_loc[:-1], loc[:-1], data)
            what = description(model if _is_model(model) else None, loc[-1])
            return UserError(f"missing key {loc[-1]!r} in {dotted(loc[:-1], self.whole)}",
                             src.where(loc[:-1]),
                             f"add {loc[-1]}: ..." + (f" ({what})" if what else ""))
        own = self.special(err, loc, src, data)
        if own is not None:
            return own
        return UserError(f"{dotted(loc, self.whole)}: {pydantic_text(err)}{shown_input(err)}",
                         src.where(loc), self.field_fix(raw_loc, loc, data))


def _is_model(tp: Any) -> bool:
    return isinstance(tp, type) and issubclass(tp, BaseModel)
