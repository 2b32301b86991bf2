"""Partial derivatives of the derived helicopter model, and its dependency structure.

Both come from the one sympy derivation (helirig/codegen/lagrangian.py):

- ``jacobian(d)``: d(xdot, y)/d(x, u), the rows the six state derivatives then the further
  outputs, the columns the six states then the two inputs. It is what the FMU's generated
  fmi2GetDirectionalDerivative evaluates (fmu_src/helicopter/jacobian.c).
- ``dependencies(d)``: for every state derivative and output, the states and inputs it
  depends on (the structurally non-zero entries of the Jacobian), and for the initial
  unknowns also the parameters. fmubuild writes them into modelDescription.xml's
  <ModelStructure>; nobody types them.
"""

from __future__ import annotations

import sympy as sp

from helirig.codegen.lagrangian import (
    INPUT_NAMES,
    LUMPED_NAMES,
    OUTPUT_NAMES,
    PARAMETER_NAMES,
    STATE_NAMES,
    Derivation,
)

# The FMU variable behind the erratum symbol kappa (docs/model.md, "Two errata").
KAPPA_VARIABLE = "corrected"
# The end stops (fmu_src/helicopter/model.c): their parameters and discrete outputs.
END_STOP_PARAMETERS = ("end_stops", "theta_min", "theta_max", "restitution")
END_STOP_OUTPUTS = ("on_stop", "stop_impacts")


def derivative_name(state: str) -> str:
    """The FMU variable of d(state)/dt."""
    return f"der({state})"


def _smooth_abs_derivatives(expr: sp.Expr, d: Derivation) -> sp.Expr:
    """d(w|w|)/dw = |w| + w sign(w) = 2|w|: print it without sign(), which is exact."""
    out = expr.replace(sp.sign, lambda a: sp.Abs(a) / a)
    for name in ("omega1", "omega2"):
        w = d.states[name]
        if out.has(1 / w):
            raise AssertionError(f"sign({name}) not multiplied by {name} in {expr}")
    return out


def rows(d: Derivation) -> tuple[sp.Expr, ...]:
    """The differentiated functions: the state derivatives, then the further outputs."""
    return (*d.derivatives, *(d.outputs[n] for n in OUTPUT_NAMES))


def row_names() -> tuple[str, ...]:
    return (*(derivative_name(s) for s in STATE_NAMES), *OUTPUT_NAMES)


def column_names() -> tuple[str, ...]:
    return (*STATE_NAMES, *INPUT_NAMES)


def _columns(d: Derivation) -> tuple[sp.Symbol, ...]:
    return (*(d.states[n] for n in STATE_NAMES), *(d.inputs[n] for n in INPUT_NAMES))


def jacobian(d: Derivation) -> list[list[sp.Expr]]:
    """d(row)/d(column) for every row and column (exact zeros where a row does not depend
    on a column)."""
    return [[_smooth_abs_derivatives(sp.diff(f, c), d) if f.has(c) else sp.Integer(0)
             for c in _columns(d)] for f in rows(d)]


def _parameters_of(expr: sp.Expr, d: Derivation) -> set[str]:
    """The FMU parameters expr depends on, the lumped quantities resolved to theirs."""
    names: set[str] = set()
    by_symbol = {d.params[n]: n for n in PARAMETER_NAMES}
    by_symbol[d.kappa] = KAPPA_VARIABLE
    lumped = {d.lumped_symbols[n]: d.lumped[n] for n in LUMPED_NAMES}
    for sym in expr.free_symbols:
        if sym in lumped:
            names |= _parameters_of(lumped[sym], d)
        elif sym in by_symbol:
            names.add(by_symbol[sym])
    return names


def dependencies(d: Derivation) -> dict[str, dict[str, list[str]]]:
    """{"continuous": {unknown: [states and inputs]}, "initial": {unknown: [states, inputs
    and parameters]}} for the state derivatives, the outputs (the states are outputs too,
    each depending on itself) and, in "initial", the calculated parameters. Lists keep the
    order of the interface table (states, inputs, then PARAMETER_NAMES, then corrected)."""
    order = {n: i for i, n in enumerate((*column_names(), *PARAMETER_NAMES, KAPPA_VARIABLE))}
    jac = jacobian(d)
    continuous: dict[str, list[str]] = {}
    initial: dict[str, list[str]] = {}
    for name, f, row in zip(row_names(), rows(d), jac, strict=True):
        known = [c for c, entry in zip(column_names(), row, strict=True) if entry != 0]
        continuous[name] = known
        initial[name] = sorted(set(known) | _parameters_of(f, d), key=order.__getitem__)
    for state in STATE_NAMES:
        continuous[state] = [state]
    for name in LUMPED_NAMES:
        initial[name] = sorted(_parameters_of(d.lumped_symbols[name], d), key=order.__getitem__)
    # The end stops' discrete outputs (not part of the derivation; docs/model.md#end-stops):
    # constant between events; at initialisation the arm may start resting on a stop, which
    # the elevation acceleration there decides (everything but phi and the inputs).
    for name in END_STOP_OUTPUTS:
        continuous[name] = []
        initial[name] = [*(s for s in STATE_NAMES if s != "phi"), *PARAMETER_NAMES,
                         KAPPA_VARIABLE, *END_STOP_PARAMETERS]
    return {"continuous": dict(sorted(continuous.items())),
            "initial": dict(sorted(initial.items()))}
