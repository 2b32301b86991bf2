"""The connection graph (as OMSimulator's DirectedGraph, one home for it): variable
references, connections, the Gauss-Seidel order of the instances and the detection of
algebraic loops through direct feedthrough."""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from dataclasses import dataclass

from orchestrate.errors import Location


@dataclass(frozen=True, order=True)
class VarRef:
    instance: str
    variable: str

    def __str__(self) -> str:
        return f"{self.instance}.{self.variable}"


@dataclass(frozen=True)
class Connection:
    src: VarRef
    dst: VarRef
    type: str
    index: int           # position in the scenario's connection list
    where: Location


def gauss_seidel_order(names: Sequence[str], connections: Sequence[Connection],
                       feedthrough: set[VarRef]) -> list[str]:
    """Kahn's algorithm over the instance graph, taking the first ready instance in listing
    order; on a cycle, the first remaining instance none of whose inputs from remaining
    instances is a direct-feedthrough input (else simply the first remaining one)."""
    edges = [(c.src.instance, c.dst.instance, c.dst in feedthrough) for c in connections
             if c.src.instance != c.dst.instance]
    remaining = list(names)
    order: list[str] = []
    while remaining:
        left = set(remaining)
        ready = [n for n in remaining if not any(s in left and d == n for s, d, _ in edges)]
        if not ready:
            ready = [n for n in remaining
                     if not any(hard and s in left and d == n for s, d, hard in edges)]
        pick = ready[0] if ready else remaining[0]
        order.append(pick)
        remaining.remove(pick)
    return order


def find_algebraic_loop(depends: Mapping[str, Mapping[str, Sequence[str]]],
                        connections: Sequence[Connection]) -> list[VarRef] | None:
    """A cycle in the variable graph (connections plus each FMU's input -> output direct
    dependencies: depends[instance][output] = the inputs it depends on), as
    [v0, v1, ..., v0] starting at the source of the earliest connection on it; None when
    there is none."""
    succ: dict[VarRef, list[VarRef]] = {}
    for c in connections:
        succ.setdefault(c.src, []).append(c.dst)
    for name, outputs in depends.items():
        for out, deps in outputs.items():
            for dep in deps:
                succ.setdefault(VarRef(name, dep), []).append(VarRef(name, out))
    state: dict[VarRef, int] = {}   # 1 on the stack, 2 done
    for c in connections:
        if state.get(c.src):
            continue
        stack: list[tuple[VarRef, int]] = [(c.src, 0)]
        path: list[VarRef] = [c.src]
        state[c.src] = 1
        while stack:
            node, i = stack[-1]
            nexts = succ.get(node, [])
            if i >= len(nexts):
                stack.pop()
                path.pop()
                state[node] = 2
                continue
            stack[-1] = (node, i + 1)
            nxt = nexts[i]
            if state.get(nxt) == 1:
                cycle = path[path.index(nxt):]
                return _rotate(cycle, connections)
            if not state.get(nxt):
                state[nxt] = 1
                stack.append((nxt, 0))
                path.append(nxt)
    return None


def _rotate(cycle: list[VarRef], connections: Sequence[Connection]) -> list[VarRef]:
    on_cycle = {(cycle[i], cycle[(i + 1) % len(cycle)]) for i in range(len(cycle))}
    for c in connections:
        if (c.src, c.dst) in on_cycle:
            i = cycle.index(c.src)
            rotated = cycle[i:] + cycle[:i]
            return [*rotated, rotated[0]]
    return [*cycle, cycle[0]]  # pragma: no cover - every cycle contains a connection
