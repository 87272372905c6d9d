"""Output folders: one writer at a time, and files written without following links.

- :class:`FolderLock`: an exclusive ``fcntl.flock`` on ``<folder>/.towfmu.lock`` (holding the
  holder's pid), taken by every command that writes a results folder (run, sweep, region,
  limit-cycle, uncertainty, design). A second one into the same folder is refused at once
  (:class:`FolderBusy`, exit 2), naming the folder and the holder's pid. The holder removes the
  file as it leaves (while it still holds the lock; a newcomer's lock counts only on the file still
  at the name), and the kernel drops the lock however the holder ends (a killed holder leaves the
  file, unlocked: the next command takes it).
- :func:`replacing`, :func:`write_text`, :func:`write_bytes`, :func:`open_in_place`: a result file
  is created new (``mkstemp``: O_CREAT | O_EXCL, never through a link) beside its final name and
  renamed over it, so a symbolic link planted at that name is replaced, never followed, and a
  reader never sees half a file (:func:`open_in_place` renames at once: ``timeseries.csv`` grows
  in place as the run goes).

Standard library only.
"""

from __future__ import annotations

import contextlib
import errno
import os
import tempfile
from collections.abc import Iterator
from pathlib import Path
from typing import IO, Any

from towfmu.errors import FieldError, TowfmuError

__all__ = [
    "LOCK_NAME",
    "FolderBusy",
    "FolderLock",
    "FolderUnwritable",
    "open_in_place",
    "replacing",
    "save_figure",
    "write_bytes",
    "write_text",
]

LOCK_NAME = ".towfmu.lock"


class FolderBusy(FieldError):
    """Another process writes into the folder (exit 2); ``pid`` is the holder's, if known."""

    def __init__(self, folder: Path, pid: int | None, option: str = "--out") -> None:
        self.folder, self.pid = Path(folder), pid
        holder = f"pid {pid}" if pid else "a process whose pid is not recorded"
        super().__init__(option, f"{folder} is being written by another towfmu command ({holder}); "
                         "wait for it to end or choose another folder")  # fmt: skip


class FolderUnwritable(TowfmuError):
    """The folder cannot be created or written (exit 1); names the folder and why."""


def _mode() -> int:
    """The permissions a new file gets from the umask (mkstemp's own are 0600)."""
    mask = os.umask(0o022)
    os.umask(mask)
    return 0o666 & ~mask


_MODE = _mode()


def _why(exc: OSError) -> str:
    return exc.strerror or str(exc)


class FolderLock:
    """Exclusive lock on an output folder (created if missing); use as a context manager."""

    def __init__(self, folder: str | os.PathLike, option: str = "--out") -> None:
        self.folder = Path(folder)
        self.option = option
        self._fd: int | None = None
        self._created = False

    def acquire(self) -> FolderLock:
        import fcntl

        path = self.folder / LOCK_NAME
        try:
            self._created = not self.folder.exists()
            self.folder.mkdir(parents=True, exist_ok=True)
        except OSError as exc:
            raise FolderUnwritable(f"cannot write the results to {self.folder}: {_why(exc)}") from None
        flags = os.O_RDWR | os.O_CREAT | getattr(os, "O_NOFOLLOW", 0) | getattr(os, "O_CLOEXEC", 0)
        for _attempt in range(20):
            try:
                fd = os.open(path, flags, 0o644)
            except OSError as exc:
                if exc.errno == errno.ELOOP:  # a link planted at the lock's name
                    raise FolderUnwritable(f"cannot lock {self.folder}: {path} is a symbolic link") from None
                raise FolderUnwritable(f"cannot write the results to {self.folder}: {_why(exc)}") from None
            try:
                fcntl.flock(fd, fcntl.LOCK_EX | fcntl.LOCK_NB)
            except OSError as exc:
                try:
                    text = os.pread(fd, 32, 0).decode("ascii", "replace").strip()
                except OSError:
                    text = ""
                os.close(fd)
                if exc.errno in (errno.EWOULDBLOCK, errno.EAGAIN, errno.EACCES):
                    raise FolderBusy(self.folder, int(text) if text.isdigit() else None, self.option) from None
                raise FolderUnwritable(f"cannot lock {self.folder}: {_why(exc)}") from None
            # the holder before us removes the file as it leaves: the lock counts only on the file
            # that is still at the name
            try:
                same = os.path.samestat(os.fstat(fd), os.stat(path, follow_symlinks=False))
            except OSError:
                same = False
            if same:
                break
            os.close(fd)
        else:
            raise FolderUnwritable(f"cannot lock {self.folder}: {path} keeps changing")
        try:
            os.ftruncate(fd, 0)
            os.pwrite(fd, f"{os.getpid()}\n".encode(), 0)
        except OSError:
            pass  # a full disk: the lock holds all the same, without the pid
        self._fd = fd
        return self

    def release(self) -> None:
        """Remove the lock file (still holding the lock, so no one else holds it) and drop the
        lock; a folder this lock made and nothing else was written to is removed too."""
        if self._fd is None:
            return
        with contextlib.suppress(OSError):
            if os.path.samestat(os.fstat(self._fd), os.stat(self.folder / LOCK_NAME, follow_symlinks=False)):
                os.unlink(self.folder / LOCK_NAME)
        if self._created:
            with contextlib.suppress(OSError):
                os.rmdir(self.folder)  # only if empty
        os.close(self._fd)  # closing drops the flock
        self._fd = None

    @property
    def held(self) -> bool:
        return self._fd is not None

    def __enter__(self) -> FolderLock:
        return self.acquire()

    def __exit__(self, *exc: object) -> None:
        self.release()


def _new_beside(path: Path) -> tuple[int, str]:
    fd, tmp = tempfile.mkstemp(dir=path.parent, prefix=f".{path.name}.", suffix=".tmp")
    try:
        os.fchmod(fd, _MODE)
    except OSError:
        pass
    return fd, tmp


@contextlib.contextmanager
def replacing(path: str | os.PathLike, mode: str = "w", **kwargs: Any) -> Iterator[IO[Any]]:
    """Open a new file beside ``path`` for writing (``mode`` "w" or "wb", open()'s keywords) and,
    when the block ends without an error, rename it over ``path``; on an error it is removed and
    ``path`` is left as it was."""
    path = Path(path)
    fd, tmp = _new_beside(path)
    try:
        with os.fdopen(fd, mode, **kwargs) as fh:
            yield fh
        os.replace(tmp, path)
    except BaseException:
        with contextlib.suppress(OSError):
            os.unlink(tmp)
        raise


def write_text(path: str | os.PathLike, text: str, encoding: str = "utf-8") -> Path:
    """Path.write_text through :func:`replacing`."""
    with replacing(path, "w", encoding=encoding, newline="") as fh:
        fh.write(text)
    return Path(path)


def write_bytes(path: str | os.PathLike, data: bytes) -> Path:
    """Path.write_bytes through :func:`replacing`."""
    with replacing(path, "wb") as fh:
        fh.write(data)
    return Path(path)


def open_in_place(path: str | os.PathLike, mode: str = "w", **kwargs: Any) -> IO[Any]:
    """A new, empty file at ``path``, open for writing: created beside it and renamed over it at
    once (a link at ``path`` is replaced, not followed), so what is written shows at ``path``."""
    path = Path(path)
    fd, tmp = _new_beside(path)
    try:
        os.replace(tmp, path)
        return os.fdopen(fd, mode, **kwargs)
    except BaseException:
        os.close(fd)
        with contextlib.suppress(OSError):
            os.unlink(tmp)
        raise


def save_figure(fig: Any, path: str | os.PathLike, **kwargs: Any) -> Path:
    """``fig.savefig`` (a matplotlib Figure) through :func:`replacing`; the format from the suffix."""
    path = Path(path)
    with replacing(path, "wb") as fh:
        fig.savefig(fh, format=path.suffix.lstrip(".") or "png", **kwargs)
    return path
