"""Where each run of a sweep starts (the sweep file's ``start_from``): at the base scenario's
start values (no ``start_from``), at the run's own trim point (``trim``: the instance trimmed
with the run's parameter values, by orchestrate.control.trim, inside the worker before the
run) or at rest on the lower end stop with the rotors still (``rest``: ``end_stops = true``,
``theta = theta_min``, ``dtheta = omega1 = omega2 = 0``; a take-off, as on the rig).

The start is a set of further overrides of the run (instance.variable -> value) applied on
top of the run's drawn values. docs/sweeps.md describes the keys.
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass, field, replace

from orchestrate.control.target import Target, target_in_system
from orchestrate.control.trim import _index, trim
from orchestrate.errors import Location, UserError
from orchestrate.run.graph import VarRef
from orchestrate.run.system import System
from orchestrate.scenario.schema import ScalarValue
from orchestrate.scenario.source import Source
from orchestrate.sweep.spec import SweepFile

REST_STATES = ("theta", "dtheta", "omega1", "omega2")
REST_PARAMETERS = ("end_stops", "theta_min")


@dataclass(frozen=True)
class StartFrom:
    """The start of every run: kind 'trim' (with fix, free, bounds, tolerance) or 'rest'."""

    kind: str
    instance: str
    fix: dict[str, float] = field(default_factory=dict)
    free: tuple[str, ...] = ()
    bounds: dict[str, tuple[float, float]] = field(default_factory=dict)
    tolerance: float = 1e-9

    def key(self) -> str:
        """Its part of the job's content hash."""
        return repr((self.kind, self.instance, sorted(self.fix.items()), self.free,
                     sorted(self.bounds.items()), self.tolerance))


def _target(system: System, instance: str, where: Location) -> Target:
    if instance not in system.instances:
        names = ", ".join(system.instances)
        raise UserError(f"instance: the base scenario has no instance {instance!r}", where,
                        f"instances: {names}")
    try:
        return target_in_system(system, instance)
    except UserError as exc:
        raise UserError(f"instance: {exc.message}", where, exc.fix) from None


def check_start(spec: SweepFile, system: System, src: Source) -> StartFrom | None:
    """The sweep's start, its names checked against the instance's FMU; UserError (with the
    sweep file's place and the fix) for a mistake."""
    for key in ("trim", "rest"):
        if getattr(spec, key) is not None and spec.start_from != key:
            raise UserError(f"{key}: given, but start_from is "
                            f"{spec.start_from or 'not set'}", src.where((key,), key=True),
                            f"add start_from: {key}, or remove {key}:")
    if spec.start_from is None:
        return None
    block = spec.trim if spec.start_from == "trim" else spec.rest
    if block is None:
        example = ("trim: {instance: heli, fix: {theta: 0.0}, free: [u1, omega1]}"
                   if spec.start_from == "trim" else "rest: {instance: heli}")
        raise UserError(f"start_from: {spec.start_from} needs a {spec.start_from}: mapping",
                        src.where(("start_from",)), f"add {example}")
    where = src.where((spec.start_from, "instance"))
    tgt = _target(system, block.instance, where)
    if spec.trim is not None:
        for option, names in (("fix", list(spec.trim.fix)), ("free", spec.trim.free),
                              ("bound", list(spec.trim.bound))):
            for name in names:
                place = src.where(("trim", option, name) if option != "free"
                                  else ("trim", "free", spec.trim.free.index(name)),
                                  key=option != "free")
                try:
                    _index(tgt, name, "--fix" if option == "fix" else "--free")
                except UserError as exc:
                    said = exc.message.partition(": ")[2] or exc.message
                    raise UserError(f"trim.{option}: {said}", place, exc.fix) from None
                if option == "bound" and name not in spec.trim.free:
                    raise UserError(f"trim.bound: {name} is not a free unknown", place,
                                    "bound free unknowns only: " + ", ".join(spec.trim.free))
                if option == "fix" and name in spec.trim.free:
                    raise UserError(f"trim.fix: {name} is both fixed and free", place,
                                    "give it to one of fix and free")
        for name, (lo, hi) in spec.trim.bound.items():
            if not lo <= hi:
                raise UserError(f"trim.bound.{name}: low {lo!r} exceeds high {hi!r}",
                                src.where(("trim", "bound", name)),
                                "write [low, high] with low <= high")
        if len(set(spec.trim.free)) != len(spec.trim.free):
            raise UserError("trim.free: an unknown is named twice", src.where(("trim", "free")),
                            "name each free unknown once")
        return StartFrom("trim", block.instance, dict(spec.trim.fix), tuple(spec.trim.free),
                         {k: (v[0], v[1]) for k, v in spec.trim.bound.items()},
                         spec.trim.tolerance)
    model = tgt.definition.model
    missing = [n for n in (*REST_STATES, *REST_PARAMETERS) if n not in model.variables]
    if missing:
        raise UserError(f"rest: {block.instance} ({tgt.fmu_name}) has no "
                        f"{', '.join(missing)}", where,
                        "start_from: rest needs an FMU with end stops (end_stops, theta_min) "
                        "and the states theta, dtheta, omega1, omega2, like Helicopter.fmu")
    return StartFrom("rest", block.instance)


def _value(system: System, instance: str, name: str,
           values: Mapping[str, ScalarValue]) -> ScalarValue:
    key = f"{instance}.{name}"
    if key in values:
        return values[key]
    for var, value in system.instances[instance].values:
        if var.name == name:
            return value
    var = system.instances[instance].model.variables[name]
    return float(var.start) if var.start is not None else 0.0


def start_overrides(start: StartFrom | None, system: System,
                    values: Mapping[str, ScalarValue]) -> dict[str, ScalarValue]:
    """The run's overrides: its drawn values and, on top, where it starts. UserError when
    its trim fails (the run's row then says why)."""
    if start is None:
        return dict(values)
    inst = start.instance
    if start.kind == "rest":
        theta_min = _value(system, inst, "theta_min", values)
        return {**values, f"{inst}.end_stops": True, f"{inst}.theta": float(theta_min),
                f"{inst}.dtheta": 0.0, f"{inst}.omega1": 0.0, f"{inst}.omega2": 0.0}
    drawn = system.with_values(values)
    instances = {name: replace(d, values=drawn[name]) for name, d in system.instances.items()}
    tgt = target_in_system(replace(system, instances=instances), inst)
    try:
        result = trim(tgt, start.fix, list(start.free), start.bounds, start.tolerance)
    except UserError as exc:
        raise UserError(f"start_from trim: {exc.message}", None, exc.fix) from None
    out = dict(values)
    out.update({f"{inst}.{name}": value for name, value in result.point.states.items()})
    for name, value in result.point.inputs.items():
        if VarRef(inst, name) not in system.inputs_set:   # neither connected nor stimulated
            out[f"{inst}.{name}"] = value
    return out
