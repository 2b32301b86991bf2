"""benchmarks/run.py keeps working: its short mode runs every benchmark once on the freshly
built FMUs and prints each one's line. No timing is asserted (docs/performance.md has the
numbers); what is checked is that each benchmark ran (a ratio, or the one allowed skip of
(d) while orchestrate.ssp does not exist) and that the runs compared agree."""

from __future__ import annotations

import re
import subprocess
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parent.parent


@pytest.mark.slow
def test_short_benchmarks_print_every_line(fmus: dict[str, Path]) -> None:
    if "Controller" not in fmus:
        pytest.skip("Controller.fmu is not part of this build")
    folder = fmus["Helicopter"].parent
    proc = subprocess.run([sys.executable, "-m", "benchmarks.run", "--short",
                           "--fmus", str(folder)], capture_output=True, text=True,
                          timeout=300, cwd=ROOT)
    assert proc.returncode == 0, proc.stdout + proc.stderr
    out = proc.stdout
    assert out.startswith("python -m benchmarks.run --short: "), out
    for tag in ("(a)", "(b)", "(c)", "(d)", "(e)", "(f)", "(g)", "(h)", "(i)", "(j)"):
        block = re.search(rf"^{re.escape(tag)} .*\n(.*)\n", out, re.MULTILINE)
        assert block is not None, f"no line for {tag}:\n{out}"
        line = block.group(1)
        if tag == "(d)" and "skipped: orchestrate.ssp not available" in line:
            continue
        assert re.match(r"\s+\d+\.\d\dx\s+\(", line), f"{tag}: {line}\n{out}"
    assert out.count("trajectories identical") == 2  # (a), (c): the floors replay the calls
    assert "results identical" in out               # (c): compiled and Python loop
    assert "rows identical" in out                  # (b): every 10th row of the C floor
    assert "tables identical" in out                # (g): 1 and 2 workers, both loops
