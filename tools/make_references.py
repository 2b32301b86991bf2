"""Regenerate the helicopter reference trajectories in references/ (FMI cross-check layout).

    python tools/make_references.py [--check]

For each case of tools/reference_cases.py it writes
  references/<name>_in.csv   the inputs, one row per communication step (held in between)
  references/<name>_ref.csv  the states, integrated by tools/reference_model.py (DOP853, 1e-12)
  references/<name>_ref.opt  StartTime, StopTime, StepSize, RelTol
and references/MANIFEST.json, a digest per case of everything its trajectory depends on (the
input table, parameters, initial state, and the reference model's source).

With --check nothing is written: the script exits 1 when a checked-in reference is stale --
its digest or input table differs (fast); with --check --full also when a fresh integration
differs from the checked-in trajectory beyond 1e-9 relative (libm and scipy may differ in the
last bits between machines).
"""

from __future__ import annotations

import argparse
import bisect
import csv
import hashlib
import io
import json
import sys
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parent.parent
if str(ROOT) not in sys.path:
    sys.path.insert(0, str(ROOT))

from tools import reference_model as rm  # noqa: E402
from tools.reference_cases import CASES, ReferenceCase  # noqa: E402

REFERENCES = ROOT / "references"
MANIFEST = "MANIFEST.json"
REL_TOL = 1e-12


def csv_text(names: list[str], rows: np.ndarray) -> str:
    """Cross-check CSV: quoted header, time first, full-precision values."""
    out = io.StringIO()
    writer = csv.writer(out, quoting=csv.QUOTE_NONNUMERIC, lineterminator="\n")
    writer.writerow(names)
    for row in rows:
        out.write(",".join(repr(float(v)) for v in row) + "\n")
    return out.getvalue()


def read_csv(path: Path) -> tuple[list[str], np.ndarray]:
    with path.open(newline="", encoding="utf-8") as f:
        header = next(csv.reader(f))
    return header, np.loadtxt(path, delimiter=",", skiprows=1, ndmin=2)


def _times(case: ReferenceCase) -> np.ndarray:
    n = round(case.stop / case.step)
    return np.array([k * case.step for k in range(n + 1)])


def inputs_table(case: ReferenceCase) -> np.ndarray:
    times = _times(case)
    return np.array([[t, *case.inputs(t)] for t in times])


def integrate(case: ReferenceCase) -> np.ndarray:
    """The states at every communication point, the inputs held over each step exactly as
    the table says (the reference restarts wherever the held value changes)."""
    table = inputs_table(case)
    times = table[:, 0]
    changes = [k for k in range(1, len(times)) if np.any(table[k, 1:] != table[k - 1, 1:])]
    breakpoints = [float(times[k]) for k in changes]
    held = [tuple(table[0, 1:])] + [tuple(table[k, 1:]) for k in changes]

    def u(t: float) -> tuple[float, float]:
        return held[bisect.bisect_right(breakpoints, t)]

    p = rm.Params().replace(**case.parameters)
    x0 = [case.start.get(name, 0.0) for name in rm.STATE_NAMES]
    states = rm.simulate(p, x0, times, u, breakpoints=breakpoints, rtol=REL_TOL, atol=REL_TOL)
    return np.column_stack([times, states])


def files(case: ReferenceCase) -> dict[str, str]:
    opt = (f"StartTime,{0.0!r}\nStopTime,{case.stop!r}\nStepSize,{case.step!r}\n"
           f"RelTol,{REL_TOL!r}\n")
    return {f"{case.name}_in.csv": csv_text(["time", "u1", "u2"], inputs_table(case)),
            f"{case.name}_ref.csv": csv_text(["time", *rm.STATE_NAMES], integrate(case)),
            f"{case.name}_ref.opt": opt}


def digest(case: ReferenceCase) -> str:
    """What the case's trajectory depends on, hashed."""
    model = (ROOT / "tools" / "reference_model.py").read_bytes()
    definition = json.dumps({"inputs": csv_text(["time", "u1", "u2"], inputs_table(case)),
                             "parameters": case.parameters, "start": case.start,
                             "stop": case.stop, "step": case.step, "rel_tol": REL_TOL},
                            sort_keys=True)
    return hashlib.sha256(model + definition.encode()).hexdigest()


def manifest_text() -> str:
    return json.dumps({case.name: digest(case) for case in CASES}, indent=2) + "\n"


def stale(directory: Path = REFERENCES, full: bool = False) -> list[str]:
    """Problems of the checked-in references: missing files, changed definitions, and with
    full=True trajectories that differ from a fresh integration."""
    manifest_path = directory / MANIFEST
    manifest = json.loads(manifest_path.read_text()) if manifest_path.is_file() else {}
    problems = []
    for case in CASES:
        if manifest.get(case.name) != digest(case):
            problems.append(f"{case.name}: its definition or the reference model changed")
        expected = files(case) if full else {
            f"{case.name}_in.csv": csv_text(["time", "u1", "u2"], inputs_table(case)),
            f"{case.name}_ref.csv": None}
        for name, text in expected.items():
            path = directory / name
            if not path.is_file():
                problems.append(f"{name}: missing")
            elif text is None:
                continue
            elif name.endswith((".opt", "_in.csv")):
                if path.read_text(encoding="utf-8") != text:
                    problems.append(f"{name}: differs")
            else:
                header, on_disk = read_csv(path)
                fresh = np.loadtxt(io.StringIO(text), delimiter=",", skiprows=1, ndmin=2)
                expected_header = next(csv.reader(io.StringIO(text)))
                if header != expected_header or on_disk.shape != fresh.shape or not np.allclose(
                        on_disk, fresh, rtol=1e-9, atol=1e-12):
                    problems.append(f"{name}: differs")
    return problems


def main(argv: list[str]) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--check", action="store_true",
                        help="write nothing; exit 1 when a checked-in reference is stale")
    parser.add_argument("--full", action="store_true",
                        help="with --check: also re-integrate every case and compare")
    args = parser.parse_args(argv)
    if args.check:
        problems = stale(full=args.full)
        for line in problems:
            print(f"stale: references/{line}")
        return 1 if problems else 0
    REFERENCES.mkdir(exist_ok=True)
    for case in CASES:
        for name, text in files(case).items():
            (REFERENCES / name).write_text(text, encoding="utf-8")
            print(f"wrote references/{name}")
    (REFERENCES / MANIFEST).write_text(manifest_text(), encoding="utf-8")
    print(f"wrote references/{MANIFEST}")
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))
