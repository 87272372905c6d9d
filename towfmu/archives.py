"""Opening .fmu and .ssp archives (zip files) with limits, and extracting them leaving nothing behind.

Every archive towfmu opens (an FMU the master, a pool worker or an engine loads; an .ssp the
reader or an engine opens) goes through :func:`check_archive` first, and every extraction through
:func:`extract_archive`. The limits are read from the zip's central directory, which bounds what
:mod:`zipfile` will ever write (it stops each member at its declared size and checks its CRC):

- total uncompressed size: :data:`DEFAULT_MAX_BYTES` (512 MiB), ``$TOWFMU_ARCHIVE_MAX_BYTES``;
- number of members: :data:`DEFAULT_MAX_MEMBERS` (10,000), ``$TOWFMU_ARCHIVE_MAX_MEMBERS``;
- compression ratio of a member (uncompressed / compressed size, members above 4 KiB):
  :data:`DEFAULT_MAX_RATIO` (200), ``$TOWFMU_ARCHIVE_MAX_RATIO``.

towfmu's own FMUs, .ssp packages and whole-tow FMUs are each under 10 MB, under 200 members and
compressed less than 20 to 1 (tests/test_hostile.py checks).
A refusal is an :class:`ArchiveError`: one line naming the archive and the member.

Standard library only.
"""

from __future__ import annotations

import os
import shutil
import tempfile
import zipfile
from pathlib import Path

from towfmu.errors import TowfmuError

__all__ = [
    "DEFAULT_MAX_BYTES",
    "DEFAULT_MAX_MEMBERS",
    "DEFAULT_MAX_RATIO",
    "ArchiveError",
    "ArchiveLimits",
    "check_archive",
    "extract_archive",
    "limits",
]

DEFAULT_MAX_BYTES = 512 * 1024 * 1024
DEFAULT_MAX_MEMBERS = 10_000
DEFAULT_MAX_RATIO = 200.0
#: Members this small are not held to the ratio (a few zeros compress a hundredfold).
RATIO_MIN_SIZE = 4096
_ENV = {"max_bytes": "TOWFMU_ARCHIVE_MAX_BYTES", "max_members": "TOWFMU_ARCHIVE_MAX_MEMBERS",
        "max_ratio": "TOWFMU_ARCHIVE_MAX_RATIO"}  # fmt: skip


class ArchiveError(TowfmuError):
    """An archive is refused (over a limit, not a zip, a damaged member); ``path`` is the archive,
    ``member`` the member concerned (None: the archive as a whole)."""

    def __init__(self, path: str | os.PathLike, member: str | None, reason: str) -> None:
        self.path, self.member, self.reason = str(path), member, reason
        where = f"{self.path}" if member is None else f"{self.path}: member {member!r}"
        super().__init__(f"{where}: {reason}")

    def __reduce__(self):  # picklable across worker processes
        return (type(self), (self.path, self.member, self.reason))


class ArchiveLimits:
    """The limits in force: max_bytes (total uncompressed), max_members, max_ratio."""

    def __init__(self, max_bytes: int, max_members: int, max_ratio: float) -> None:
        self.max_bytes, self.max_members, self.max_ratio = int(max_bytes), int(max_members), float(max_ratio)


def limits() -> ArchiveLimits:
    """The defaults, each raised (or lowered) by its environment variable; a variable that is not a
    positive number is refused (ArchiveError naming it)."""
    values = {"max_bytes": DEFAULT_MAX_BYTES, "max_members": DEFAULT_MAX_MEMBERS, "max_ratio": DEFAULT_MAX_RATIO}
    for key, var in _ENV.items():
        text = os.environ.get(var)
        if text:
            try:
                value = float(text)
            except ValueError:
                value = -1.0
            if not value > 0:
                raise ArchiveError(f"${var}", None, f"expected a positive number, got {text!r}")
            values[key] = value
    return ArchiveLimits(**values)


def _hint(var: str) -> str:
    return f"(raise the limit with ${var})"


def check_infos(path: str | os.PathLike, infos: list[zipfile.ZipInfo], lim: ArchiveLimits | None = None) -> None:
    """Raise ArchiveError if the members (a zip's infolist) exceed a limit."""
    lim = lim or limits()
    if len(infos) > lim.max_members:
        raise ArchiveError(
            path, infos[lim.max_members].filename,
            f"more than {lim.max_members} members ({len(infos)}) {_hint(_ENV['max_members'])}",
        )  # fmt: skip
    total = 0
    for info in infos:
        total += info.file_size
        if total > lim.max_bytes:
            raise ArchiveError(
                path, info.filename,
                f"the archive unpacks to more than {lim.max_bytes} bytes {_hint(_ENV['max_bytes'])}",
            )  # fmt: skip
        if info.file_size > RATIO_MIN_SIZE and info.file_size > lim.max_ratio * max(info.compress_size, 1):
            ratio = info.file_size / max(info.compress_size, 1)
            raise ArchiveError(
                path, info.filename,
                f"compressed {ratio:.0f} to 1 (more than {lim.max_ratio:g}) {_hint(_ENV['max_ratio'])}",
            )  # fmt: skip


def _open(path: str | os.PathLike) -> zipfile.ZipFile:
    try:
        return zipfile.ZipFile(path)
    except (OSError, zipfile.BadZipFile, zipfile.LargeZipFile, ValueError) as exc:
        raise ArchiveError(path, None, f"not a readable zip archive ({exc})") from None


def check_archive(path: str | os.PathLike, nested: bool = False) -> None:
    """Raise ArchiveError if the archive is not a zip or exceeds a limit; ``nested``: also check
    the .fmu members inside it (an .ssp handed whole to an engine)."""
    lim = limits()
    with _open(path) as z:
        infos = z.infolist()
        check_infos(path, infos, lim)
        if nested:
            for info in infos:
                if info.filename.endswith(".fmu"):
                    try:
                        with z.open(info) as member, zipfile.ZipFile(member) as inner:
                            check_infos(f"{path}:{info.filename}", inner.infolist(), lim)
                    except (zipfile.BadZipFile, OSError, ValueError) as exc:
                        raise ArchiveError(path, info.filename, f"not a readable FMU ({exc})") from None


def extract_archive(path: str | os.PathLike, dest: str | os.PathLike | None = None, prefix: str = "towfmu_") -> Path:
    """Extract the archive into ``dest`` (default: a new temporary folder) after check_archive;
    returns the folder. On any failure (a limit, a bad CRC, a full disk) the folder is removed
    (``dest`` only if this call created it) and ArchiveError says which member."""
    lim = limits()
    created = dest is None or not Path(dest).exists()
    folder = Path(tempfile.mkdtemp(prefix=prefix)) if dest is None else Path(dest)
    try:
        with _open(path) as z:
            infos = z.infolist()
            check_infos(path, infos, lim)
            folder.mkdir(parents=True, exist_ok=True)
            for info in infos:
                try:
                    z.extract(info, folder)  # zipfile drops absolute paths, drive letters and '..'
                except (zipfile.BadZipFile, OSError, ValueError, EOFError, NotImplementedError) as exc:
                    reason = exc.strerror if isinstance(exc, OSError) and exc.strerror else str(exc)
                    raise ArchiveError(path, info.filename, f"cannot extract into {folder}: {reason}") from None
    except BaseException:
        if created:
            shutil.rmtree(folder, ignore_errors=True)
        raise
    return folder
