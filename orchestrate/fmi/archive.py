"""Checked extraction of the ZIP archives users hand in: FMUs and SSP packages.

An archive is data from anyone (docs/security.md). Before anything is read from it, its
central directory is checked (``check``): at most ``members`` entries; no name outside the
archive (absolute, ``..``, a drive, a backslash or NUL), twice, a symbolic link or
encrypted; no entry larger than ``member_bytes`` uncompressed, no archive larger than
``total_bytes`` in all, and no entry of more than 1 MiB that inflates more than ``ratio``
times its compressed size (a zip bomb: 6 GiB from 6 MB). ``extract`` then unpacks the
members asked for (an FMU's model description, its binary for this platform and its
resources; every member of an SSP package), counting the bytes as they inflate: an entry
that inflates beyond the size its directory entry declares (the central directory can lie)
stops the extraction.

The limits are documented in docs/security.md; the environment variables
ORCHESTRATE_ARCHIVE_MAX_MEMBERS, ORCHESTRATE_ARCHIVE_MAX_MEMBER_BYTES,
ORCHESTRATE_ARCHIVE_MAX_BYTES and ORCHESTRATE_ARCHIVE_MAX_RATIO raise them for a
legitimately large FMU (bytes may be written with a suffix: 3GiB, 500MB).
"""

from __future__ import annotations

import os
import re
import stat
import zipfile
import zlib
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path, PurePosixPath

from orchestrate.errors import Location, UserError

KIB, MIB, GIB = 1024, 1024 ** 2, 1024 ** 3
RATIO_FROM = 1 * MIB           # entries smaller than this are not checked for their ratio
CHUNK = 1 * MIB                # bytes inflated per read
ENV = {"members": "ORCHESTRATE_ARCHIVE_MAX_MEMBERS",
       "member_bytes": "ORCHESTRATE_ARCHIVE_MAX_MEMBER_BYTES",
       "total_bytes": "ORCHESTRATE_ARCHIVE_MAX_BYTES",
       "ratio": "ORCHESTRATE_ARCHIVE_MAX_RATIO"}
_UNITS = {"": 1, "b": 1, "k": 1000, "kb": 1000, "kib": KIB, "m": 1000 ** 2, "mb": 1000 ** 2,
          "mib": MIB, "g": 1000 ** 3, "gb": 1000 ** 3, "gib": GIB, "t": 1000 ** 4,
          "tb": 1000 ** 4, "tib": 1024 ** 4}


_EXAMPLES = {"members": "20000", "member_bytes": "4GiB", "total_bytes": "8GiB", "ratio": "1000"}


class ArchiveError(UserError):
    """The archive is refused: the message names the archive and the member."""


@dataclass(frozen=True)
class Limits:
    members: int = 10_000
    member_bytes: int = 1 * GIB
    total_bytes: int = 2 * GIB
    ratio: float = 200.0

    @classmethod
    def from_environment(cls) -> Limits:
        """The defaults, raised (or lowered) by the ORCHESTRATE_ARCHIVE_MAX_* variables."""
        values: dict[str, float] = {}
        for field, name in ENV.items():
            text = os.environ.get(name)
            if text is None or not text.strip():
                continue
            match = re.fullmatch(r"\s*([0-9]+(?:\.[0-9]*)?)\s*([a-zA-Z]*)\s*", text)
            unit = _UNITS.get(match.group(2).lower()) if match else None
            if match is None or unit is None or (field in ("members", "ratio") and unit != 1):
                raise UserError(f"environment variable {name}={text!r} is not a "
                                f"{'number' if field in ('members', 'ratio') else 'size'}",
                                None, f"write e.g. {name}={_EXAMPLES[field]}")
            values[field] = float(match.group(1)) * unit
        return cls(members=int(values.get("members", cls.members)),
                   member_bytes=int(values.get("member_bytes", cls.member_bytes)),
                   total_bytes=int(values.get("total_bytes", cls.total_bytes)),
                   ratio=values.get("ratio", cls.ratio))


def _size(n: float) -> str:
    for unit, scale in (("GiB", GIB), ("MiB", MIB), ("KiB", KIB)):
        if n >= scale:
            return f"{n / scale:.3g} {unit}"
    return f"{int(n)} bytes"


def _raise_fix(what: str) -> str:
    return (f"if the {what} is genuine, raise the limit with the environment variable named "
            "here (see docs/security.md); otherwise do not use it")


def _bad_name(name: str) -> bool:
    parts = PurePosixPath(name).parts
    return (name.startswith("/") or "\x00" in name or ".." in parts
            or (bool(parts) and ":" in parts[0]))


def check(path: Path, what: str, limits: Limits | None = None) -> list[zipfile.ZipInfo]:
    """The archive's central directory, checked against the limits (see the module doc);
    ArchiveError naming the member otherwise. what: "FMU" or "package"."""
    limits = limits or Limits.from_environment()
    where = Location(path)
    try:
        with zipfile.ZipFile(path) as archive:
            infos = archive.infolist()
    except (zipfile.BadZipFile, ValueError, EOFError) as exc:
        raise ArchiveError(f"is a damaged ZIP archive: {exc}", where,
                           f"export the {what} again") from None
    except OSError as exc:
        raise ArchiveError(f"cannot read the {what}: {exc}", where) from None
    if len(infos) > limits.members:
        raise ArchiveError(f"the {what} holds {len(infos):,} files; the limit is "
                           f"{limits.members:,} ({ENV['members']})", where, _raise_fix(what))
    seen: set[str] = set()
    total = 0
    for info in infos:
        name = info.filename
        if _bad_name(name):
            raise ArchiveError(f"the {what} holds a file outside itself: {name!r}", where,
                               f"rebuild the {what}")
        if "\\" in name:
            raise ArchiveError(f"the {what} names a file with backslashes: {name!r} (ZIP "
                               "archives separate folders with '/')", where,
                               f"rebuild the {what} with a ZIP tool that writes '/'")
        if name in seen:
            raise ArchiveError(f"the {what} holds {name!r} twice", where, f"rebuild the {what}")
        seen.add(name)
        if stat.S_ISLNK(info.external_attr >> 16):
            raise ArchiveError(f"the {what} holds a symbolic link: {name!r}", where,
                               f"rebuild the {what} with the file itself in place of the link")
        if info.flag_bits & 0x1:
            raise ArchiveError(f"the {what} holds an encrypted file: {name!r}", where,
                               f"rebuild the {what} without encryption")
        size = info.file_size
        if size > limits.member_bytes:
            raise ArchiveError(f"the {what}'s file {name!r} is {_size(size)} uncompressed; "
                               f"the limit is {_size(limits.member_bytes)} "
                               f"({ENV['member_bytes']})", where, _raise_fix(what))
        if size >= RATIO_FROM and size > limits.ratio * max(info.compress_size, 1):
            raise ArchiveError(f"the {what}'s file {name!r} inflates {_size(size)} from "
                               f"{_size(info.compress_size)} (more than {limits.ratio:g} "
                               f"times: a ZIP bomb?; {ENV['ratio']})", where, _raise_fix(what))
        total += size
        if total > limits.total_bytes:
            raise ArchiveError(f"the {what} is more than {_size(limits.total_bytes)} "
                               f"uncompressed (at {name!r}; {ENV['total_bytes']})", where,
                               _raise_fix(what))
    return infos


def extract(path: Path, folder: Path, what: str,
            wanted: Callable[[str], bool] = lambda name: True,
            limits: Limits | None = None) -> None:
    """Check the archive and unpack the members `wanted` accepts into folder (which
    exists), counting the bytes as they inflate (see the module doc)."""
    limits = limits or Limits.from_environment()
    where = Location(path)
    infos = check(path, what, limits)
    root = folder.resolve()
    total = 0
    try:
        with zipfile.ZipFile(path) as archive:
            for info in infos:
                if not wanted(info.filename):
                    continue
                target = (root / info.filename).resolve()
                if root != target and root not in target.parents:  # pragma: no cover
                    raise ArchiveError(f"the {what} holds a file outside itself: "
                                       f"{info.filename!r}", where, f"rebuild the {what}")
                if info.is_dir():
                    target.mkdir(parents=True, exist_ok=True)
                    continue
                target.parent.mkdir(parents=True, exist_ok=True)
                with archive.open(info) as source, target.open("xb") as out:
                    written = 0
                    while chunk := source.read(CHUNK):
                        written += len(chunk)
                        total += len(chunk)
                        if written > info.file_size or total > limits.total_bytes:
                            raise ArchiveError(
                                f"the {what}'s file {info.filename!r} inflates beyond the "
                                f"{_size(info.file_size)} its directory entry declares",
                                where, f"the {what} is damaged or forged; do not use it")
                        out.write(chunk)
    except (zipfile.BadZipFile, EOFError, ValueError, zlib.error) as exc:
        raise ArchiveError(f"is a damaged ZIP archive: {exc}", where,
                           f"export the {what} again") from None
    except NotImplementedError as exc:
        raise ArchiveError(f"cannot be unpacked: {exc}", where,
                           f"export the {what} again with deflate compression") from None
    except OSError as exc:
        raise ArchiveError(f"cannot extract the {what} into {folder}: {exc.strerror or exc}",
                           where, "free space in the temporary folder (or set TMPDIR to "
                           "another one)") from None
