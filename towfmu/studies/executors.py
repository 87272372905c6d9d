"""Where a study's tasks run: in this process, in a local process pool, or on a Dask cluster.

A study splits its work into *tasks* (chunks of points) whose boundaries depend only on the study
(never on the executor), and every task is a pure function of its arguments; so the results are
bit-for-bit the same whichever executor ran them. Each executor's :meth:`Executor.map` keeps the
order of the tasks and shows a tqdm progress bar (on stderr, when it is a terminal).

* :class:`InlineExecutor`: this process (``--workers 1``).
* :class:`ProcessExecutor`: a local process pool (the default, ``--workers N``, default the number
  of CPUs); a worker process keeps its models (a co-simulation worker: its loaded FMUs) for every
  task it runs (:func:`towfmu.studies.parameters.get_model`).
* :class:`DaskExecutor`: a ``dask.distributed`` cluster at ``--dask ADDRESS`` (``tcp://host:8786``),
  or an existing ``distributed.Client``; towfmu must be importable on the workers.
"""

from __future__ import annotations

import contextlib
import multiprocessing
import os
import sys
import threading
from abc import ABC, abstractmethod
from collections.abc import Callable, Sequence
from concurrent.futures import FIRST_COMPLETED, ProcessPoolExecutor, wait
from types import TracebackType
from typing import Any, Optional, TextIO, TypeVar, Union

import towfmu.interrupts as interrupts
from towfmu.errors import ClusterLost, Interrupted, MissingDependencyError

__all__ = ["DaskExecutor", "Executor", "InlineExecutor", "ProcessExecutor", "make_executor"]

R = TypeVar("R")
#: What ``progress`` may be: a bar when on a terminal (True), none (False), a bar always ("always"), or
#: a callable ``fn(done, total)`` called after each task.
ProgressLike = Union[bool, str, Callable[[int, int], Any]]


class _CallbackBar:
    """A progress "bar" that calls ``fn(done, total)`` after each task (the API's ``progress=callable``)."""

    def __init__(self, total: int, fn: Callable[[int, int], Any]) -> None:
        self.total, self.fn, self.n = total, fn, 0

    def __enter__(self) -> _CallbackBar:
        return self

    def __exit__(self, *exc: object) -> None:
        return None

    def update(self, n: int = 1) -> None:
        self.n += n
        self.fn(self.n, self.total)


def _bar(total: int, desc: str, enabled: Any, stream: Optional[TextIO]) -> Any:
    """A tqdm bar on ``stream`` (default stderr) when ``enabled`` and it is a terminal (or always, for
    ``enabled == "always"``, the API's ``progress=True``); a callable ``enabled`` is called instead."""
    if callable(enabled):
        return _CallbackBar(total, enabled)
    from tqdm import tqdm

    class _Bar(tqdm):  # no monitor thread: a live thread would make forking the pool unsafe
        monitor_interval = 0

    out = stream if stream is not None else sys.stderr
    tty = bool(getattr(out, "isatty", lambda: False)())
    show = enabled == "always" or (bool(enabled) and tty)
    return _Bar(total=total, desc=desc, file=out, disable=not show, leave=False, unit="task",
                mininterval=0.2)  # fmt: skip


def _check(out: list, desc: str) -> None:
    """Between tasks: a pending signal stops the map, the results so far in ``partial``
    (a list in the tasks' order, None where a task did not finish)."""
    if interrupts.pending() is not None:
        done = sum(r is not None for r in out)
        try:
            interrupts.check(f"{desc}: {done} of {len(out)} tasks done")
        except Interrupted as exc:
            exc.partial = out
            raise


class Executor(ABC):
    """Runs ``fn(*args)`` for each task's argument tuple; a context manager (closes its resources)."""

    #: A short description for reports ("inline", "2 local processes", "dask tcp://...").
    description = "executor"

    def __init__(self, progress: ProgressLike = True, stream: Optional[TextIO] = None) -> None:
        self.progress = progress
        self.stream = stream

    @abstractmethod
    def map(self, fn: Callable[..., R], tasks: Sequence[tuple], desc: str = "tasks") -> list[R]:
        """``[fn(*t) for t in tasks]``, in the tasks' order."""

    def close(self) -> None:  # noqa: B027 - optional hook, nothing to release by default
        """Release the executor's resources (processes, client)."""

    def __enter__(self) -> Executor:
        return self

    def __exit__(self, exc_type: type[BaseException] | None, exc: BaseException | None,
                 tb: TracebackType | None) -> None:  # fmt: skip
        self.close()


class InlineExecutor(Executor):
    """Every task in this process, one after the other."""

    description = "inline (this process)"

    def map(self, fn: Callable[..., R], tasks: Sequence[tuple], desc: str = "tasks") -> list[R]:
        out: list[Any] = [None] * len(tasks)
        with _bar(len(tasks), desc, self.progress, self.stream) as bar:
            for i, t in enumerate(tasks):
                _check(out, desc)
                try:
                    out[i] = fn(*t)
                except Interrupted as exc:
                    exc.partial = out
                    raise
                bar.update(1)
        return out


def _mp_context() -> multiprocessing.context.BaseContext:
    """fork where it is safe (POSIX, no other thread alive: fast start, no re-import), else spawn."""
    if sys.platform != "win32" and "fork" in multiprocessing.get_all_start_methods():
        others = [t for t in threading.enumerate() if t is not threading.main_thread()]
        if not [t for t in others if type(t).__name__ != "TMonitor"]:  # tqdm's monitor only sleeps
            return multiprocessing.get_context("fork")
        return multiprocessing.get_context("forkserver")
    return multiprocessing.get_context("spawn")


class ProcessExecutor(Executor):
    """A local process pool of ``workers`` processes (default: the number of CPUs).

    The pool starts at the first :meth:`map` with more than one task and lives until
    :meth:`close`, so the workers keep their models between maps. One task (or one worker) runs
    inline, with no pool at all.
    """

    def __init__(
        self, workers: Optional[int] = None, progress: ProgressLike = True, stream: Optional[TextIO] = None
    ) -> None:
        super().__init__(progress, stream)
        self.workers = max(1, int(workers if workers is not None else (os.cpu_count() or 1)))
        self._pool: Optional[ProcessPoolExecutor] = None
        self.description = f"{self.workers} local process{'es' if self.workers > 1 else ''}"

    def map(self, fn: Callable[..., R], tasks: Sequence[tuple], desc: str = "tasks") -> list[R]:
        if self.workers == 1 or len(tasks) <= 1:
            return InlineExecutor(self.progress, self.stream).map(fn, tasks, desc)
        if self._pool is None:
            self._pool = ProcessPoolExecutor(max_workers=self.workers, mp_context=_mp_context())
        futures = {self._pool.submit(fn, *t): i for i, t in enumerate(tasks)}
        out: list[Any] = [None] * len(tasks)
        left = set(futures)
        with _bar(len(tasks), desc, self.progress, self.stream) as bar:
            try:
                while left:
                    _check(out, desc)
                    done, left = wait(left, timeout=0.2, return_when=FIRST_COMPLETED)
                    for fut in done:
                        out[futures[fut]] = fut.result()
                        bar.update(1)
            except BaseException as exc:
                for fut in futures:
                    fut.cancel()
                if isinstance(exc, Interrupted):
                    exc.partial = out
                    self._kill()
                raise
        return out

    def _kill(self) -> None:
        """Stop the workers now (an interrupt: the running tasks are not waited for)."""
        pool, self._pool = self._pool, None
        if pool is None:
            return
        for proc in list(getattr(pool, "_processes", {}).values()):
            proc.terminate()
        pool.shutdown(wait=True, cancel_futures=True)

    def close(self) -> None:
        if self._pool is not None:
            self._pool.shutdown(wait=True, cancel_futures=True)
            self._pool = None


class DaskExecutor(Executor):
    """Tasks on a ``dask.distributed`` cluster: ``address`` ("tcp://host:8786") or a ``Client``."""

    def __init__(self, address: Any, progress: ProgressLike = True, stream: Optional[TextIO] = None) -> None:
        super().__init__(progress, stream)
        try:
            from distributed import Client
        except ImportError:
            raise MissingDependencyError(
                "--dask", "needs the package 'distributed', not installed here: pip install 'towfmu[dask]'"
            ) from None

        if isinstance(address, Client):
            self.client, self._own = address, False
        else:
            self.client, self._own = Client(address, set_as_default=False), True
        self.description = f"dask {self.client.scheduler.address}"
        self._lost = False

    def map(self, fn: Callable[..., R], tasks: Sequence[tuple], desc: str = "tasks") -> list[R]:
        from concurrent.futures import CancelledError

        from distributed import as_completed as dask_completed
        from distributed.comm.core import CommClosedError

        if not tasks:
            return []
        futures = [self.client.submit(fn, *t, pure=False) for t in tasks]
        index = {f.key: i for i, f in enumerate(futures)}
        out: list[Any] = [None] * len(tasks)
        with _bar(len(tasks), desc, self.progress, self.stream) as bar:
            try:
                try:
                    for fut in dask_completed(futures, loop=self.client.loop):
                        _check(out, desc)
                        out[index[fut.key]] = fut.result()
                        bar.update(1)
                except (CancelledError, CommClosedError) as exc:  # the scheduler went away
                    done = sum(r is not None for r in out)
                    self._lost = True
                    lost = ClusterLost(f"the Dask scheduler {self.description.removeprefix('dask ')} was lost "
                                       f"after {done} of {len(out)} tasks ({type(exc).__name__})", desc)  # fmt: skip
                    raise lost from None
            except BaseException as exc:
                with contextlib.suppress(Exception):
                    self.client.cancel(futures)
                if isinstance(exc, Interrupted):
                    exc.partial = out
                raise
        return out

    def close(self) -> None:
        if self._lost:  # the scheduler is gone: closing the client only logs its failed reconnection
            import logging

            for name in ("distributed", "distributed.client", "distributed.core", "distributed.comm"):
                logging.getLogger(name).setLevel(logging.CRITICAL + 1)
        if self._own:
            with contextlib.suppress(Exception):
                self.client.close()


def make_executor(workers: Optional[int] = None, dask: Any = None, progress: ProgressLike = True,
                  stream: Optional[TextIO] = None) -> Executor:  # fmt: skip
    """The executor the command-line options ask for: Dask if ``dask`` (an address or a Client) is
    given, else a local pool of ``workers`` processes (1: inline)."""
    if dask is not None:
        return DaskExecutor(dask, progress, stream)
    if workers == 1:
        return InlineExecutor(progress, stream)
    return ProcessExecutor(workers, progress, stream)
