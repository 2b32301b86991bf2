"""A :class:`helirig.interop.case.Case` as an orchestrate scenario, and its run with the
project's master.
"""

from __future__ import annotations

from collections.abc import Sequence
from pathlib import Path

import numpy as np
from fmpy import read_model_description

from helirig.interop.case import Case, Trajectory, split
from helirig.interop.replay import Algorithm
from orchestrate import run_scenario, scenario_from_dict


def orchestrate_scenario(case: Case, outputs: Sequence[str], algorithm: Algorithm,
                         out_dir: Path) -> dict[str, object]:
    """The Case as an orchestrate scenario (docs/scenario.md): parameters and start values
    by causality, each stepped input as a step stimulus (several steps: a hold table
    written to out_dir), instances in case order (the Gauss-Seidel order)."""
    fmus: dict[str, object] = {}
    start_of: dict[str, float] = {}
    stepped = {s.variable for s in case.inputs}
    for inst in case.instances:
        md = read_model_description(str(inst.fmu))
        variables = {v.name: v for v in md.modelVariables}
        params = {k: v for k, v in inst.values.items() if variables[k].causality == "parameter"}
        start = {k: v for k, v in inst.values.items() if variables[k].causality != "parameter"
                 and f"{inst.name}.{k}" not in stepped}
        for name in stepped:
            i, var = split(name)
            if i == inst.name:
                default = variables[var].start
                start_of[name] = float(inst.values.get(var, default if default else 0.0))
        fmus[inst.name] = {"path": str(Path(inst.fmu).resolve()), "parameters": params,
                           "start": start}
    stimuli: dict[str, object] = {}
    out_dir.mkdir(parents=True, exist_ok=True)
    for name in dict.fromkeys(s.variable for s in case.inputs):
        steps = sorted((s for s in case.inputs if s.variable == name), key=lambda s: s.time)
        if len(steps) == 1:
            stimuli[name] = {"type": "step", "time": steps[0].time, "before": start_of[name],
                             "after": steps[0].value}
        else:
            table = out_dir / f"{name.replace('.', '_')}.csv"
            lines = ["time,value", f"0.0,{start_of[name]!r}"]
            lines += [f"{s.time!r},{s.value!r}" for s in steps]
            table.write_text("\n".join(lines) + "\n", encoding="utf-8")
            stimuli[name] = {"type": "table", "file": str(table), "interpolation": "hold"}
    return {
        "fmus": fmus,
        "connections": [f"{c.source} -> {c.target}" for c in case.connections],
        "experiment": {"start": 0.0, "stop": case.stop, "step": case.step},
        "algorithm": algorithm,
        "order": [inst.name for inst in case.instances],
        "stimuli": stimuli,
        "output": {"record": list(outputs), "plot": False},
    }


def run_orchestrate(case: Case, outputs: Sequence[str], algorithm: Algorithm, out_dir: Path,
                    loop: str = "c") -> Trajectory:
    """Run case with orchestrate.run_scenario (its step loop in C or Python); its result
    files go to out_dir."""
    scenario = scenario_from_dict(orchestrate_scenario(case, outputs, algorithm, out_dir),
                                  base_dir=out_dir, name="interop")
    result = run_scenario(scenario, out_dir=out_dir, plot=False, loop=loop)
    if not result.ok:
        raise RuntimeError(f"orchestrate: {result.summary()}")
    data = np.column_stack([result.data["time"], *(result.data[o] for o in outputs)])
    return Trajectory(tuple(outputs), data.astype(np.float64))
