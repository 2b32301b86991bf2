"""Hostile FMUs and SSP packages (issue 22): zip bombs refused from the central directory
before anything is extracted, forged sizes caught while inflating, names and links, and
libraries that are none, of another architecture, or without the FMI functions; each is
exit 2 with one message naming the FMU (or package), never a traceback."""

from __future__ import annotations

import os
import zipfile
from pathlib import Path

import pytest

from orchestrate.fmi import archive, v2
from tests.orchestrate.hostile.corpus import (
    LIBRARY,
    elf_header,
    first_line,
    forge_size,
    partial_library,
    pe_header,
    rebuilt,
    run_cli,
    scenario,
)

BOMB = bytes(64 * 1024 * 1024)     # 64 MiB of zeros: deflates to 64 kB (ratio about 1000)


@pytest.fixture()
def warner(test_fmus: dict[str, Path]) -> Path:
    return test_fmus["Warner"]


def _run(tmp_path: Path, capsys: pytest.CaptureFixture[str], fmu: Path) -> tuple[int, str]:
    status, _, err = run_cli(capsys, "run", str(scenario(tmp_path, fmu)), "--out",
                             str(tmp_path / "out"), "--no-plot")
    return status, err


def test_zip_bomb_fmu_is_refused_from_the_central_directory(
        tmp_path: Path, capsys: pytest.CaptureFixture[str], warner: Path,
        monkeypatch: pytest.MonkeyPatch) -> None:
    fmu = rebuilt(warner, tmp_path / "bomb.fmu", add={"resources/big.bin": BOMB})
    assert fmu.stat().st_size < 1024 * 1024
    opened: list[str] = []
    real_open = zipfile.ZipFile.open
    monkeypatch.setattr(zipfile.ZipFile, "open",
                        lambda self, name, *a, **k: (opened.append(str(name)),
                                                     real_open(self, name, *a, **k))[1])
    status, err = _run(tmp_path, capsys, fmu)
    assert status == 2
    kib = f"{archive._size(zipfile.ZipFile(fmu).getinfo('resources/big.bin').compress_size)}"
    assert first_line(err) == (
        f"error: {tmp_path / 's.yaml'}:3:11: FMU {fmu} ({fmu}) the FMU's file "
        f"'resources/big.bin' inflates 64 MiB from {kib} (more than 200 times: a ZIP bomb?; "
        "ORCHESTRATE_ARCHIVE_MAX_RATIO)")
    assert "ORCHESTRATE_ARCHIVE" in err and "Traceback" not in err
    assert opened == []              # refused before any member was read


def test_a_raised_limit_lets_a_large_fmu_run_and_only_what_is_needed_is_extracted(
        tmp_path: Path, capsys: pytest.CaptureFixture[str], warner: Path,
        monkeypatch: pytest.MonkeyPatch) -> None:
    fmu = rebuilt(warner, tmp_path / "large.fmu",
                  add={"documentation/big.bin": BOMB, "resources/table.txt": b"1 2 3\n"})
    status, _ = _run(tmp_path, capsys, fmu)
    assert status == 2
    monkeypatch.setenv("ORCHESTRATE_ARCHIVE_MAX_RATIO", "2000")
    extracted: list[Path] = []
    real = archive.extract

    def spy(path: Path, folder: Path, *args: object, **kwargs: object) -> None:
        real(path, folder, *args, **kwargs)  # type: ignore[arg-type]
        extracted.extend(p.relative_to(folder) for p in folder.rglob("*") if p.is_file())

    monkeypatch.setattr(archive, "extract", spy)
    status, err = _run(tmp_path, capsys, fmu)
    assert status == 0, err
    assert sorted(p.as_posix() for p in extracted) == [LIBRARY, "modelDescription.xml",
                                                       "resources/table.txt"]


def test_member_count_and_size_limits(tmp_path: Path, warner: Path) -> None:
    fmu = rebuilt(warner, tmp_path / "many.fmu",
                  add={f"documentation/{i}.txt": b"x" for i in range(40)})
    with pytest.raises(archive.ArchiveError, match=r"holds 56 files; the limit is 50 "
                       r"\(ORCHESTRATE_ARCHIVE_MAX_MEMBERS\)"):
        archive.check(fmu, "FMU", archive.Limits(members=50))
    library = zipfile.ZipFile(warner).getinfo("binaries/linux64/Warner.so").file_size
    with pytest.raises(archive.ArchiveError, match=rf"'binaries/linux64/Warner.so' is "
                       rf"{library / 1024:.3g} KiB uncompressed; the limit is 10 KiB"):
        archive.check(warner, "FMU", archive.Limits(member_bytes=10 * 1024))
    with pytest.raises(archive.ArchiveError, match=r"more than 50 KiB uncompressed"):
        archive.check(warner, "FMU", archive.Limits(total_bytes=50 * 1024))
    archive.check(warner, "FMU")    # the defaults let a real FMU through


def test_limits_from_the_environment(monkeypatch: pytest.MonkeyPatch) -> None:
    monkeypatch.setenv("ORCHESTRATE_ARCHIVE_MAX_BYTES", "8GiB")
    monkeypatch.setenv("ORCHESTRATE_ARCHIVE_MAX_MEMBER_BYTES", "3 GB")
    monkeypatch.setenv("ORCHESTRATE_ARCHIVE_MAX_MEMBERS", "20000")
    limits = archive.Limits.from_environment()
    assert (limits.total_bytes, limits.member_bytes, limits.members) == (
        8 * 1024 ** 3, 3 * 1000 ** 3, 20000)
    monkeypatch.setenv("ORCHESTRATE_ARCHIVE_MAX_BYTES", "lots")
    with pytest.raises(archive.UserError, match="ORCHESTRATE_ARCHIVE_MAX_BYTES='lots' is "
                       "not a size"):
        archive.Limits.from_environment()


def test_a_forged_size_stops_the_extraction(tmp_path: Path,
                                            capsys: pytest.CaptureFixture[str],
                                            warner: Path) -> None:
    fmu = rebuilt(warner, tmp_path / "forged.fmu", add={"resources/big.bin": bytes(4 << 20)})
    forge_size(fmu, "resources/big.bin", 100)   # the directory says 100 bytes
    assert zipfile.ZipFile(fmu).getinfo("resources/big.bin").file_size == 100
    status, err = _run(tmp_path, capsys, fmu)
    assert status == 2 and "Traceback" not in err
    assert f"{fmu}: is a damaged ZIP archive: Bad CRC-32 for file 'resources/big.bin'" in err


@pytest.mark.parametrize(("name", "expected"), [
    ("../evil.txt", "the FMU holds a file outside itself: '../evil.txt'"),
    ("/etc/evil", "the FMU holds a file outside itself: '/etc/evil'"),
    ("resources\\..\\evil", "the FMU names a file with backslashes: 'resources\\\\..\\\\evil' "
     "(ZIP archives separate folders with '/')"),
])
def test_names_outside_the_fmu(tmp_path: Path, capsys: pytest.CaptureFixture[str],
                               warner: Path, name: str, expected: str) -> None:
    fmu = rebuilt(warner, tmp_path / "names.fmu", add={name: b"x"})
    status, err = _run(tmp_path, capsys, fmu)
    assert status == 2 and first_line(err).endswith(expected)


def test_symbolic_links_are_refused(tmp_path: Path, warner: Path) -> None:
    fmu = rebuilt(warner, tmp_path / "link.fmu")
    with zipfile.ZipFile(fmu, "a") as zf:
        info = zipfile.ZipInfo("resources/passwd")
        info.external_attr = (0o120777 << 16)
        zf.writestr(info, "/etc/passwd")
    with pytest.raises(archive.ArchiveError, match="symbolic link: 'resources/passwd'"):
        archive.check(fmu, "FMU")


def test_zip_bomb_ssp_package(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    package = tmp_path / "bomb.ssp"
    with zipfile.ZipFile(package, "w", zipfile.ZIP_DEFLATED) as zf:
        zf.writestr("SystemStructure.ssd", "<x/>")
        zf.writestr("resources/big.bin", BOMB)
    status, _, err = run_cli(capsys, "run", str(package), "--out", str(tmp_path / "out"),
                             "--no-plot")
    assert status == 2 and not list(tmp_path.glob("out/*"))
    assert first_line(err).startswith(f"error: {package}: the package's file "
                                      "'resources/big.bin' inflates 64 MiB from ")
    assert first_line(err).endswith("KiB (more than 200 times: a ZIP bomb?; "
                                    "ORCHESTRATE_ARCHIVE_MAX_RATIO)")


# ---- libraries ------------------------------------------------------------------------------


@pytest.mark.parametrize(("library", "reason"), [
    (b"this is not a library\n" * 20,
     "is not a shared library (it starts with b'this'), not a Linux shared library (ELF)"),
    (pe_header(), "is a Windows DLL (PE), not a Linux shared library (ELF)"),
    (elf_header(183), "is built for AArch64; this machine is x86-64"),
    (elf_header(3, bits=32), "is a 32-bit ELF library (i386); linux64 needs 64-bit"),
    (elf_header(62) + os.urandom(256), "does not load: "),
])
def test_libraries_that_are_none_or_of_another_machine(
        tmp_path: Path, capsys: pytest.CaptureFixture[str], warner: Path, library: bytes,
        reason: str) -> None:
    if "machine" in reason and os.uname().machine != "x86_64":
        pytest.skip("the expectation names an x86-64 host")
    fmu = rebuilt(warner, tmp_path / "bad.fmu", replace={LIBRARY: library})
    status, err = _run(tmp_path, capsys, fmu)
    assert status == 2 and "Traceback" not in err
    assert f"error: {fmu}: FMU bad.fmu: the library {LIBRARY} {reason}" in first_line(err)
    assert "fix: rebuild the FMU with a binary for linux64" in err


def test_a_library_without_the_fmi_functions(tmp_path: Path,
                                             capsys: pytest.CaptureFixture[str],
                                             warner: Path) -> None:
    have = [f for f in v2.required_functions(True) if f not in (
        "fmi2CancelStep", "fmi2GetStringStatus", "fmi2SetRealInputDerivatives")]
    library = partial_library(tmp_path, have)
    fmu = rebuilt(warner, tmp_path / "partial.fmu", replace={LIBRARY: library})
    status, err = _run(tmp_path, capsys, fmu)
    assert status == 2 and "Traceback" not in err
    assert first_line(err) == (
        f"error: {fmu}: FMU partial.fmu: the library {LIBRARY} does not export 3 FMI 2.0 "
        "functions: fmi2CancelStep, fmi2GetStringStatus, fmi2SetRealInputDerivatives")


def test_a_missing_library_is_named(tmp_path: Path, capsys: pytest.CaptureFixture[str],
                                    warner: Path) -> None:
    fmu = rebuilt(warner, tmp_path / "renamed.fmu")
    with zipfile.ZipFile(warner) as src, zipfile.ZipFile(fmu, "w") as out:
        for info in src.infolist():
            name = info.filename.replace("Warner.so", "Other.so")
            out.writestr(name, src.read(info))
    status, err = _run(tmp_path, capsys, fmu)
    assert status == 2
    assert (f"FMU renamed.fmu: no library {LIBRARY} (modelIdentifier 'Warner'; the folder "
            "holds: Other.so)") in first_line(err)


def test_a_sweep_checks_its_fmus_once_before_the_workers(
        tmp_path: Path, capsys: pytest.CaptureFixture[str], warner: Path) -> None:
    fmu = rebuilt(warner, tmp_path / "arm.fmu", replace={LIBRARY: elf_header(183)})
    scenario(tmp_path, fmu, "base")
    sweep = tmp_path / "sw.yaml"
    sweep.write_text("base: base.yaml\ngrid:\n  w.u_max: [1.0, 2.0]\nmetrics:\n"
                     "  - {name: y_end, kind: final_value, signal: w.y}\n")
    status, _, err = run_cli(capsys, "sweep", str(sweep), "--workers", "2", "--out",
                             str(tmp_path / "out"))
    assert status == 2
    assert first_line(err).startswith(f"error: {fmu}: FMU arm.fmu: the library {LIBRARY} ")


def test_an_entity_bomb_in_the_model_description(tmp_path: Path,
                                                 capsys: pytest.CaptureFixture[str],
                                                 warner: Path) -> None:
    text = zipfile.ZipFile(warner).read("modelDescription.xml").decode()
    entities = "".join(f'<!ENTITY a{i} "{f"&a{i - 1};" * 10}">' for i in range(1, 10))
    at = text.index("<fmiModelDescription")
    bomb = (text[:at] + f'<!DOCTYPE fmiModelDescription [<!ENTITY a0 "xxxxxxxxxx">{entities}]>'
            + text[at:].replace('description="', 'description="&a9;', 1))
    fmu = rebuilt(warner, tmp_path / "laughs.fmu", replace={"modelDescription.xml": bomb.encode()})
    status, err = _run(tmp_path, capsys, fmu)
    assert status == 2
    assert "is not a valid FMU: Maximum entity amplification factor exceeded" in first_line(err)
