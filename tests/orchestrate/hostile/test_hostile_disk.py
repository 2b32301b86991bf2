"""Results on a failing disk (issue 22): a full disk (a real tmpfs of 64 KiB where this
process may mount one), a folder not writable, a folder gone: exit 1 naming the file and the
cause, no truncated file under a result's name, no temporary file left, run.log saying the
same where it can still be written."""

from __future__ import annotations

import errno
import os
import stat
import subprocess
from collections.abc import Iterator
from pathlib import Path

import pytest

from orchestrate.results import atomic, formats
from orchestrate.run.recorder import read_csv
from tests.orchestrate.hostile.corpus import first_line, run_cli, scenario


@pytest.fixture()
def small_disk(tmp_path: Path) -> Iterator[Path]:
    """A tmpfs of 64 KiB (skipped where this process cannot mount)."""
    mount = tmp_path / "disk"
    mount.mkdir()
    done = subprocess.run(["mount", "-t", "tmpfs", "-o", "size=64k", "tmpfs", str(mount)],
                          capture_output=True, text=True)
    if done.returncode != 0:
        pytest.skip(f"cannot mount a tmpfs here: {done.stderr.strip()}")
    try:
        yield mount
    finally:
        subprocess.run(["umount", str(mount)], check=False)


def test_a_full_disk(tmp_path: Path, small_disk: Path, capsys: pytest.CaptureFixture[str],
                     test_fmus: dict[str, Path]) -> None:
    out = small_disk / "out"
    path = scenario(tmp_path, test_fmus["Warner"], experiment={"stop": 50.0, "step": 0.01})
    status, _, err = run_cli(capsys, "run", str(path), "--out", str(out), "--no-plot",
                             "--loop", "python")
    assert status == 1, err
    expected = f"error: cannot keep the result file {out / 's.csv'}: No space left on device " \
               "(ENOSPC)"
    assert first_line(err) == expected and "Traceback" not in err
    assert sorted(p.name for p in out.iterdir()) == ["run.log"]   # no s.csv, no temporary
    assert expected.removeprefix("error: ") in (out / "run.log").read_text()


@pytest.mark.parametrize(("code", "cause"), [
    (errno.ENOSPC, "No space left on device (ENOSPC)"),
    (errno.EACCES, "Permission denied (EACCES)"),
    (errno.ENOENT, "No such file or directory (ENOENT)"),
])
def test_write_failures_are_exit_1_with_the_file_and_the_cause(
        tmp_path: Path, capsys: pytest.CaptureFixture[str], test_fmus: dict[str, Path],
        monkeypatch: pytest.MonkeyPatch, code: int, cause: str) -> None:
    out = tmp_path / "out"
    real = formats.write_csv

    def half_then_fail(path: Path, data: object) -> None:   # a disk that fills mid-file
        real(path, data)  # type: ignore[arg-type]
        with path.open("r+") as handle:
            handle.truncate(path.stat().st_size // 2)
        raise OSError(code, os.strerror(code))

    monkeypatch.setattr(formats, "write_csv", half_then_fail)
    path = scenario(tmp_path, test_fmus["Warner"])
    status, _, err = run_cli(capsys, "run", str(path), "--out", str(out), "--no-plot")
    assert status == 1
    assert first_line(err) == f"error: cannot keep the result file {out / 's.csv'}: {cause}"
    assert not (out / "s.csv").exists() and not list(out.glob(".*tmp*"))
    assert f"cannot keep the result file {out / 's.csv'}: {cause}" in \
        (out / "run.log").read_text()


def test_result_files_are_complete_and_readable(tmp_path: Path,
                                                capsys: pytest.CaptureFixture[str],
                                                test_fmus: dict[str, Path]) -> None:
    out = tmp_path / "out"
    path = scenario(tmp_path, test_fmus["Warner"], output={"plot": True})
    status, _, err = run_cli(capsys, "run", str(path), "--out", str(out))
    assert status == 0, err
    assert sorted(p.name for p in out.iterdir()) == ["run.log", "s.csv", "s.json", "s.png"]
    assert len(read_csv(out / "s.csv")) == 6
    umask = os.umask(0)
    os.umask(umask)
    for name in ("s.csv", "s.json", "s.png"):
        assert stat.S_IMODE((out / name).stat().st_mode) == 0o666 & ~umask


def test_the_helper_keeps_the_old_file_when_a_write_fails(tmp_path: Path) -> None:
    target = tmp_path / "table.csv"
    atomic.write_text(target, "old\n")

    def fails(tmp: Path) -> None:
        tmp.write_text("half")
        raise OSError(errno.ENOSPC, os.strerror(errno.ENOSPC))

    with pytest.raises(atomic.OutputError, match=r"table\.csv: No space left on device"):
        atomic.write_with(target, fails)
    assert target.read_text() == "old\n"
    assert sorted(p.name for p in tmp_path.iterdir()) == ["table.csv"]
