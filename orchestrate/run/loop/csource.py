"""The writer of the step loop in C: the vocabulary of loopsource.LoopWriter (copy a value,
make a checked FMI call, run a part only when a condition holds, copy a recorder row), so
that the emitters (algorithms.py, staging.py, recorder.py) write C through it unchanged.

What the emitters bind becomes part of the source only when it is structure (the value
count of a call); everything a run has of its own becomes an argument of the generated
function: components, value-reference arrays and pointers into the buses and the recorder's
rows (``ptr``), the FMUs' functions (``fn``; their C names and function-pointer types come
from the instance's version module, ``Instance.version``), step sizes (``dp``) and macro-step
indices (``ip``). So one source, and one compiled library, serves every run of a system.

Names in the generated code: ``k`` the macro-step index, ``j`` its position in the chunk,
``real`` / ``ints`` / ``wide`` the Real, Integer/Boolean and wide-integer bus (output bus,
then input bus), ``stim_real`` / ``stim_int`` / ``stim_wide`` the chunk's stimuli (a row per
macro step), ``t`` the start of the step, ``s`` the status of the last FMI call, ``warn`` per
call site the Warnings it returned in the chunk.
"""

from __future__ import annotations

import ctypes
from dataclasses import dataclass, field

import numpy as np

from orchestrate.fmi.names import FAILED_ABOVE
from orchestrate.run.plan import Plan
from orchestrate.run.recorder import PRE

_BUS = {"real": "real", "int": "ints", "wide": "wide"}
_SCRATCH = {ctypes.c_bool: "_Bool", ctypes.c_float: "float", ctypes.c_int8: "signed char",
            ctypes.c_uint8: "unsigned char", ctypes.c_int16: "short",
            ctypes.c_uint16: "unsigned short",
            ctypes.c_int64: "long long",
            ctypes.c_uint32: "unsigned int"}   # the C element type of a call's array
# (where ctypes.c_uint32 is ctypes.c_uint, a UInt32 call's array is bound as the
# value-reference arrays are: unsigned int, writable)


def _address(value: object) -> int:
    return int(ctypes.cast(value, ctypes.c_void_p).value or 0)  # type: ignore[arg-type]


@dataclass
class Arguments:
    """What the writer and its parts bound: the declarations at the top of the function
    and the values the run passes."""

    declarations: list[str] = field(default_factory=list)
    pointers: list[int] = field(default_factory=list)      # ptr[]
    functions: list[int] = field(default_factory=list)     # fn[]
    doubles: list[float] = field(default_factory=list)     # dp[2:] (dp[0] start, dp[1] h)
    longs: list[int] = field(default_factory=list)         # ip[1:] (ip[0] n_steps)
    sites: list[tuple[int, str]] = field(default_factory=list)   # FAIL(n): (instance, call)
    names: dict[str, str] = field(default_factory=dict)    # bound name -> C expression
    declared: set[str] = field(default_factory=set)        # functions declared
    typedefs: dict[str, str] = field(default_factory=dict)  # function-pointer types used
    objects: dict[str, object] = field(default_factory=dict)
    keep: list[object] = field(default_factory=list)       # alive while the loop is

    def declare(self, text: str) -> None:
        self.declarations.append(f"    {text}")


class CLoopWriter:
    """Collects lines of C (with the depth of each) and the run's values they use."""

    time = "t"
    true = "1"
    one_by_one = True     # no gathers: every value is copied on its own

    def __init__(self, plan: Plan, args: Arguments | None = None) -> None:
        self.plan = plan
        self.args = Arguments() if args is None else args
        self.lines: list[tuple[int, str, bool]] = []    # (indent, text, opens a block)
        self._columns: dict[int, tuple[str, int, int]] = {}
        for kind, slots in plan.stimuli.slots.items():   # the column order of staging.py
            for n in range(len(slots)):
                self._columns[len(self._columns)] = (kind, n, len(slots))

    def part(self) -> CLoopWriter:
        """A writer for a part emitted out of order: its own lines, the same arguments."""
        return CLoopWriter(self.plan, self.args)

    def extend(self, part: CLoopWriter) -> None:
        self.lines.extend(part.lines)

    def bind(self, name: str, value: object) -> str:
        """The C expression through which the loop uses value."""
        args = self.args
        if name in args.names:
            assert args.objects[name] is value, name
            return args.names[name]
        args.objects[name] = value
        args.keep.append(value)
        if isinstance(value, ctypes.c_size_t):          # a value count: structure
            expr = str(value.value)
        elif isinstance(value, ctypes.c_double):
            args.declare(f"const double {name} = dp[{2 + len(args.doubles)}];")
            args.doubles.append(value.value)
            expr = name
        elif hasattr(value, "restype"):                 # a C function: declared at its call
            expr = name
        elif isinstance(value, np.ndarray):
            args.declare(f"char *const {name} = (char *)ptr[{len(args.pointers)}];")
            args.pointers.append(int(value.ctypes.data))
            expr = name
        elif isinstance(value, ctypes.Array) and value._type_ is ctypes.c_uint:
            # value references, or the values of a UInt32 call (c_uint32 is c_uint)
            args.declare(f"unsigned int *const {name} = (unsigned int *)ptr[{len(args.pointers)}];")
            args.pointers.append(ctypes.addressof(value))
            expr = name
        elif isinstance(value, ctypes.Array) and value._type_ in _SCRATCH:  # a call's values
            c_type = _SCRATCH[value._type_]
            args.declare(f"{c_type} *const {name} = ({c_type} *)ptr[{len(args.pointers)}];")
            args.pointers.append(ctypes.addressof(value))
            expr = name
        elif isinstance(value, ctypes.c_void_p):        # a component, a pointer into a bus
            args.declare(f"void *const {name} = ptr[{len(args.pointers)}];")
            args.pointers.append(value.value or 0)
            expr = name
        else:
            raise TypeError(f"the C step loop cannot bind {name} = {value!r}")
        args.names[name] = expr
        return expr

    def add(self, indent: int, text: str) -> None:
        self.lines.append((indent, text, False))

    # ---- the vocabulary of the emitters -------------------------------------------------

    def output(self, kind: str, slot: int) -> str:
        return f"{_BUS[kind]}[{slot}]"

    def input(self, kind: str, slot: int) -> str:
        return f"{_BUS[kind]}[{self.plan.buses[(PRE, kind)].size + slot}]"

    def stimulus(self, column: int) -> str:
        kind, n, width = self._columns[column]
        return f"stim_{kind}[j * {width} + {n}]"

    def copy(self, indent: int, target: str, source: str) -> None:
        self.add(indent, f"{target} = {source};")

    def call(self, indent: int, function: str, args: list[str]) -> None:
        raise NotImplementedError("the C step loop copies values one by one")

    def checked_call(self, indent: int, index: int, name: str, function: str,
                     args: list[str]) -> None:
        """An FMI call of instance `index`; a status worse than Warning stops the loop, a
        Warning is counted in warn[call site] (cloop.py adds them to the instance's
        Counter after the chunk)."""
        a = self.args
        if function not in a.declared:
            version = self.plan.instances[index].slave.version
            c_type = version.c_types[name]
            a.typedefs.setdefault(c_type, version.c_typedefs[c_type])
            a.declared.add(function)
            a.declare(f"const {c_type} {function} = ({c_type})fn[{len(a.functions)}];")
            a.functions.append(_address(a.objects[function]))
        site = len(a.sites)
        self.add(indent, f"s = {function}({', '.join(args)});")
        self.add(indent, f"if (s) {{ if (s > {int(FAILED_ABOVE)}) FAIL({site}); warn[{site}]++; }}")
        a.sites.append((index, name))

    def stop_if(self, indent: int, index: int, name: str, flag_name: str, flag: object,
                status: int) -> None:
        """Stop the loop as a call of instance `index` that returned `status` when the
        C bool `flag` (a ctypes.c_bool the FMU set through a step argument) is true."""
        a = self.args
        if flag_name not in a.names:
            a.objects[flag_name] = flag
            a.keep.append(flag)
            a.declare(f"const _Bool *const {flag_name} = (const _Bool *)ptr[{len(a.pointers)}];")
            a.pointers.append(ctypes.addressof(flag))  # type: ignore[arg-type]
            a.names[flag_name] = flag_name
        site = len(a.sites)
        self.add(indent, f"if (*{flag_name}) {{ s = {status}; FAIL({site}); }}")
        a.sites.append((index, name))

    def value(self, name: str, obj: object) -> str:
        """The value of a ctypes scalar (c_bool, c_double) the FMU writes through a pointer
        argument, as an expression."""
        a = self.args
        if name not in a.names:
            c_type = "_Bool" if isinstance(obj, ctypes.c_bool) else "double"
            a.objects[name] = obj
            a.keep.append(obj)
            a.declare(f"const {c_type} *const {name} = (const {c_type} *)ptr[{len(a.pointers)}];")
            a.pointers.append(ctypes.addressof(obj))  # type: ignore[arg-type]
            a.names[name] = name
        return f"(*{name})"

    def repeat(self, indent: int) -> int:
        """What follows at indent + 1 runs again and again, until ``until_not`` stops it."""
        self.lines.append((indent, "for (;;) {", True))
        return indent + 1

    def until_not(self, indent: int, condition: str) -> None:
        """Inside ``repeat``: leave the repetition when condition is false."""
        self.add(indent, f"if (!({condition})) break;")

    @staticmethod
    def all_of(*conditions: str) -> str:
        return " && ".join(f"({c})" for c in conditions)

    @staticmethod
    def absolute(x: str) -> str:
        return f"fabs({x})"

    def when(self, indent: int, condition: str) -> int:
        """What follows at indent + 1 runs only when condition holds."""
        self.lines.append((indent, f"if ({condition}) {{", True))
        return indent + 1

    @staticmethod
    def any_of(*conditions: str) -> str:
        return " || ".join(f"({c})" for c in conditions)

    @staticmethod
    def quotient(a: str, b: int) -> str:
        """a // b for a >= 0."""
        return f"({a}) / {b}"

    def step_size(self, h: str, k_last_full: int) -> str:
        """h, or for a step that would pass the stop time the rest up to it."""
        a = self.args
        last = f"k_last{len(a.longs)}"
        a.declare(f"const long long {last} = ip[{1 + len(a.longs)}];")
        a.longs.append(k_last_full)
        return f"(k <= {last} ? {h} : (double)(n_steps - k) * h)"

    def copy_row(self, indent: int, rows: str, row: str, bus: str) -> None:
        """Row `row` of the bound 2-D array `rows` becomes a copy of the bound array `bus`."""
        rows_array = self.args.objects[rows]
        bus_array = self.args.objects[bus]
        assert isinstance(rows_array, np.ndarray) and isinstance(bus_array, np.ndarray)
        assert rows_array.strides[1] == bus_array.strides[0] == bus_array.itemsize
        self.add(indent, f"memcpy({rows} + (size_t)({row}) * {rows_array.strides[0]}, {bus}, "
                         f"{bus_array.nbytes});")

    # ---- the text -----------------------------------------------------------------------

    def text(self, base: int = 0) -> list[str]:
        """The lines, indented, with every block closed where its depth ends."""
        out: list[str] = []
        open_at: list[int] = []
        for indent, text, opens in self.lines:
            while open_at and indent <= open_at[-1]:
                out.append("    " * (base + open_at.pop()) + "}")
            out.append("    " * (base + indent) + text)
            if opens:
                open_at.append(indent)
        while open_at:
            out.append("    " * (base + open_at.pop()) + "}")
        return out
