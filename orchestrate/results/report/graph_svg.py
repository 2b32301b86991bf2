"""The system graph as an SVG picture: instances as boxes in a row (in the order given, e.g.
the Gauss-Seidel order), their connected and stimulated inputs on the left edge and connected
outputs on the right, connections as arrows (to the next instance directly, otherwise routed
above the row for forward and below it for feedback connections), stimuli as labelled
arrows into their inputs. Plain text in, SVG text out (no files, no dependencies)."""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from xml.sax.saxutils import escape

BOX_W, GAP, PORT, HEAD, MARGIN, LANE = 180, 150, 18, 30, 24, 12


@dataclass(frozen=True)
class Node:
    name: str            # instance name
    model: str = ""      # the FMU's model name, shown under it
    outputs: int = 0     # number of outputs in all (those not connected are counted)


def _split(ref: str) -> tuple[str, str]:
    instance, _, variable = ref.partition(".")
    return instance, variable


def system_svg(nodes: Sequence[Node], connections: Sequence[tuple[str, str]],
               stimuli: Mapping[str, str] | None = None) -> str:
    """SVG text of the graph. connections: (source 'inst.var', destination 'inst.var');
    stimuli: destination 'inst.var' -> short label (e.g. 'square')."""
    stimuli = dict(stimuli or {})
    index = {n.name: i for i, n in enumerate(nodes)}
    inputs: dict[str, list[str]] = {n.name: [] for n in nodes}
    outputs: dict[str, list[str]] = {n.name: [] for n in nodes}
    for src, dst in connections:
        (si, sv), (di, dv) = _split(src), _split(dst)
        if si in outputs and sv not in outputs[si]:
            outputs[si].append(sv)
        if di in inputs and dv not in inputs[di]:
            inputs[di].append(dv)
    for dst in stimuli:
        di, dv = _split(dst)
        if di in inputs and dv not in inputs[di]:
            inputs[di].append(dv)
    rows = {n.name: max(len(inputs[n.name]), len(outputs[n.name]), 1) for n in nodes}
    n_above = sum(1 for s, d in connections if index.get(_split(d)[0], 0)
                  - index.get(_split(s)[0], 0) > 1)
    n_below = sum(1 for s, d in connections if index.get(_split(d)[0], 0)
                  <= index.get(_split(s)[0], 0))
    stim_w = 90 if stimuli else 0
    top = MARGIN + LANE * n_above + (8 if n_above else 0)
    box_h = {name: HEAD + PORT * r + 10 for name, r in rows.items()}
    tallest = max(box_h.values(), default=HEAD)
    bottom = top + tallest
    width = 2 * MARGIN + stim_w + len(nodes) * BOX_W + max(0, len(nodes) - 1) * GAP
    height = bottom + LANE * n_below + MARGIN + (8 if n_below else 0)
    x0 = {n.name: MARGIN + stim_w + i * (BOX_W + GAP) for i, n in enumerate(nodes)}

    def port_y(slot: int) -> float:
        return top + HEAD + PORT * slot + PORT / 2

    out = [f'<svg xmlns="http://www.w3.org/2000/svg" viewBox="0 0 {width} {height}" '
           f'width="{width}" height="{height}" role="img" aria-label="system graph" '
           f'font-family="sans-serif" font-size="12">',
           '<defs><marker id="arrow" viewBox="0 0 10 10" refX="9" refY="5" markerWidth="7" '
           'markerHeight="7" orient="auto-start-reverse"><path d="M0,0 L10,5 L0,10 z" '
           'fill="#345"/></marker></defs>']
    for n in nodes:
        x, h = x0[n.name], box_h[n.name]
        out.append(f'<g class="instance"><rect x="{x}" y="{top}" width="{BOX_W}" height="{h}" '
                   f'rx="6" fill="#eef3f8" stroke="#345"/>')
        label = escape(n.name) + (f' <tspan fill="#667" font-size="10">({escape(n.model)})'
                                  '</tspan>' if n.model else "")
        out.append(f'<text x="{x + BOX_W / 2}" y="{top + 18}" text-anchor="middle" '
                   f'font-weight="bold">{label}</text>')
        for slot, var in enumerate(inputs[n.name]):
            out.append(f'<text x="{x + 6}" y="{port_y(slot) + 4}">{escape(var)}</text>')
        for slot, var in enumerate(outputs[n.name]):
            out.append(f'<text x="{x + BOX_W - 6}" y="{port_y(slot) + 4}" '
                       f'text-anchor="end">{escape(var)}</text>')
        others = n.outputs - len(outputs[n.name])
        if others > 0:
            out.append(f'<text x="{x + BOX_W - 6}" y="{top + h - 4}" text-anchor="end" '
                       f'font-size="9" fill="#667">+{others} more output{"s" if others > 1 else ""}'
                       '</text>')
        out.append("</g>")
    above = below = 0
    for src, dst in connections:
        (si, sv), (di, dv) = _split(src), _split(dst)
        if si not in index or di not in index:
            continue
        x1 = x0[si] + BOX_W
        y1 = port_y(outputs[si].index(sv))
        x2 = x0[di]
        y2 = port_y(inputs[di].index(dv))
        step = index[di] - index[si]
        if step == 1:
            path = f"M{x1},{y1} C{x1 + GAP / 2},{y1} {x2 - GAP / 2},{y2} {x2},{y2}"
        else:
            if step > 1:
                above += 1
                lane = top - 8 - LANE * above
                bend = 10 + 4 * above
            else:
                below += 1
                lane = bottom + 8 + LANE * below
                bend = 10 + 4 * below
            path = (f"M{x1},{y1} H{x1 + bend} V{lane} H{x2 - bend} V{y2} H{x2}")
        title = escape(f"{src} -> {dst}")
        out.append(f'<path d="{path}" fill="none" stroke="#345" stroke-width="1.3" '
                   f'marker-end="url(#arrow)"><title>{title}</title></path>')
    for dst, label in stimuli.items():
        di, dv = _split(dst)
        if di not in index:
            continue
        x2, y2 = x0[di], port_y(inputs[di].index(dv))
        x1 = x2 - (36 if index[di] else stim_w - 6)
        out.append(f'<path d="M{x1},{y2} H{x2}" fill="none" stroke="#a52" stroke-width="1.2" '
                   f'stroke-dasharray="4 2" marker-end="url(#arrow)"/>')
        out.append(f'<text x="{x1 - 3}" y="{y2 + 4}" text-anchor="end" fill="#a52" '
                   f'font-size="10">{escape(label)}</text>')
    out.append("</svg>")
    return "\n".join(out)
