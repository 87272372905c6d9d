"""What every towfmu command shares: the exit codes, the argument parser, the error printer.

Every command is a module of :mod:`towfmu.cli` with ``main(argv=None) -> int``. Its parser is a
:class:`CommandParser` (usage errors are one line and exit 2; ``--help`` lists examples and the exit
codes) and its body runs under :func:`run_command`, which turns the errors towfmu raises on purpose
into one line on stderr and an exit code:

=====  =====================================================================================
code   meaning
=====  =====================================================================================
0      done
1      stopped: the run had to stop (an FMU failed, the towline passed 90 degrees, the FMUs
       are missing, a file cannot be written); what was computed up to then is on disk
2      bad input: one line ``error: <field>: <reason>`` before anything runs
130    interrupted by SIGINT (Ctrl-C); 143 by SIGTERM
=====  =====================================================================================
"""

from __future__ import annotations

import argparse
import contextlib
import importlib.util
import os
import sys
import warnings
from collections.abc import Callable, Sequence
from pathlib import Path
from typing import NoReturn

import towfmu.interrupts as interrupts
from towfmu.errors import FieldError, FmuMissingError, Interrupted, SimulationError, TowfmuError

__all__ = [
    "EXIT_BAD_INPUT",
    "EXIT_CODES",
    "EXIT_OK",
    "EXIT_SIGINT",
    "EXIT_SIGTERM",
    "EXIT_STOPPED",
    "CommandParser",
    "check_extras",
    "claim_output",
    "command_name",
    "require_extra",
    "positive_int",
    "whole_number",
    "print_error",
    "quiet_warnings",
    "run_command",
    "run_study",
]

EXIT_OK = 0
#: The run had to stop (or could not start); every result computed up to then is kept.
EXIT_STOPPED = 1
#: Bad input (a scenario, a spec or an option), reported as one line before anything runs.
EXIT_BAD_INPUT = 2
#: 128 + the signal number, as shells report it.
EXIT_SIGINT = 130
EXIT_SIGTERM = 143

#: The exit codes as ``--help`` lists them.
EXIT_CODES = (
    (EXIT_OK, "done"),
    (EXIT_STOPPED, "stopped (FMU failure, towline past 90 degrees, FMUs missing, ...): results so far are kept"),
    (EXIT_BAD_INPUT, "bad input, one line 'error: <field>: <reason>'"),
    (EXIT_SIGINT, "interrupted (SIGINT); 143: terminated (SIGTERM)"),
)


class CommandParser(argparse.ArgumentParser):
    """argparse for a towfmu command: one-line usage errors (exit 2) and an epilog with
    ``examples`` (command lines) and the exit codes; ``extras``: the optional dependencies the
    command needs, checked before it runs (see check_extras)."""

    def __init__(self, prog: str, description: str, examples: Sequence[str] = (), extras: Sequence = (),
                 **kwargs) -> None:  # fmt: skip
        #: Optional dependencies: (module, option dest or None) pairs, checked by check_extras.
        self.extras = tuple(extras)
        given = kwargs.pop("epilog", None)
        lines = [given, ""] if given else []
        if examples:
            lines += ["examples:"] + [f"  {e}" for e in examples] + [""]
        lines += ["exit codes:"] + [f"  {code:<3d} {text}" for code, text in EXIT_CODES]
        kwargs.setdefault("formatter_class", argparse.RawDescriptionHelpFormatter)
        super().__init__(prog=prog, description=description, epilog="\n".join(lines), **kwargs)

    def error(self, message: str) -> NoReturn:
        self.exit(EXIT_BAD_INPUT, f"error: {message} (see {self.prog} --help)\n")


def whole_number(minimum: int) -> Callable[[str], int]:
    """An argparse type: a whole number >= ``minimum`` (a one-line usage error otherwise)."""

    def parse(text: str) -> int:
        try:
            n = int(text)
        except ValueError:
            raise argparse.ArgumentTypeError(f"expected a whole number, got {text!r}") from None
        if n < minimum:
            raise argparse.ArgumentTypeError(f"must be >= {minimum}, got {n}")
        return n

    return parse


#: An argparse type: a whole number >= 1.
positive_int = whole_number(1)


def print_error(message: object) -> None:
    """One line ``error: <message>`` on stderr (a FieldError prints as ``<field>: <reason>``)."""
    text = " ".join(str(message).split())  # never more than one line
    print(f"error: {text}", file=sys.stderr)


def quiet_warnings() -> None:
    """Keep numpy's, scipy's and matplotlib's warnings (overflow in a closed form at an absurd
    coefficient, an inaccurate logm, ...) off stderr: a command reports in its own words.
    ``TOWFMU_WARNINGS=1`` shows them (for debugging)."""
    if os.environ.get("TOWFMU_WARNINGS"):
        return
    warnings.simplefilter("ignore", RuntimeWarning)
    for module in ("numpy", "scipy", "matplotlib", "fmpy", "tqdm", "distributed", "dask"):
        warnings.filterwarnings("ignore", module=rf"{module}(\..*)?$")


#: The output-folder locks of the running commands, one ExitStack per run_command (closed when it ends).
_HELD: list[contextlib.ExitStack] = []


def claim_output(folder: str | os.PathLike, option: str = "--out") -> Path:
    """Take the command's output folder (created if missing): an exclusive lock on it
    (towfmu.outdir.FolderLock) held until the command ends. Another towfmu command writing there
    is refused at once: FolderBusy, one line naming the folder and the holder's pid, exit 2.
    Returns the folder as a Path."""
    from towfmu.outdir import FolderLock

    folder = Path(folder)
    if not _HELD:  # outside run_command: held until the process ends
        _HELD.append(contextlib.ExitStack())
    _HELD[-1].enter_context(FolderLock(folder, option))
    return folder


#: Optional extras: the import that must succeed -> (what needs it, the extra).
EXTRAS = {
    "SALib": "uncertainty",
    "jinja2": "report",
    "dask": "dask",
    "distributed": "dask",
    "fmu_manipulation_toolbox": "interop",
    "libcosimpy": "engines",
    "ecospy": "engines",
}


def require_extra(module: str, needed_by: str, field: str = "") -> None:
    """Check, before any work, that an optional dependency can be found; else raise
    MissingDependencyError, printed as one line with the pip command (exit 2):
    ``error: towfmu uncertainty needs SALib: pip install 'towfmu[uncertainty]'``, or with
    ``field`` (the option that asks for it): ``error: --dask: needs distributed: pip install ...``."""
    from towfmu.errors import MissingDependencyError

    try:
        found = importlib.util.find_spec(module) is not None
    except (ImportError, ValueError):
        found = False
    if not found:
        extra = EXTRAS.get(module, module.lower())
        raise MissingDependencyError(field or needed_by, f"needs {module}: pip install 'towfmu[{extra}]'")


def command_name(prog: str) -> str:
    """``towfmu run`` for the prog ``python -m towfmu.run`` (as the user types the command)."""
    if prog.startswith("python -m towfmu."):
        return "towfmu " + prog.removeprefix("python -m towfmu.").replace("_", "-")
    return prog


def check_extras(parser: argparse.ArgumentParser, args: argparse.Namespace) -> None:
    """The optional dependencies the parsed command needs, checked before any work: --dask needs
    distributed, --report Jinja2, and whatever the parser lists in its ``extras``
    ((module, option dest or None for always) pairs, e.g. uncertainty's ("SALib", "sobol"))."""
    name = command_name(parser.prog)
    if getattr(args, "dask", None) is not None:
        require_extra("distributed", name, "--dask")
    if getattr(args, "report", False):
        require_extra("jinja2", name, "--report")
    for module, when in getattr(parser, "extras", ()):
        if when is None or getattr(args, when, None):
            require_extra(module, name)


def _interrupted(exc: Interrupted) -> int:
    print(exc.describe(), file=sys.stderr)
    status = getattr(exc, "exit_status", None)  # a ClusterLost: a failure, not a signal
    return int(status) if status is not None else interrupts.exit_code(exc.signum)


def run_command(
    parser: argparse.ArgumentParser,
    argv: Sequence[str] | None,
    body: Callable[[argparse.Namespace], int],
) -> int:
    """Parse ``argv`` (default sys.argv[1:]) with ``parser``, run ``body(args)`` and return its exit
    code; the errors towfmu raises on purpose become one line on stderr and their exit code.

    While it runs, SIGINT and SIGTERM only set a flag (:mod:`towfmu.interrupts`) that the
    master checks at every macro step: the body stops there, keeps its partial results and
    raises Interrupted, printed as one line ``interrupted at t = ...`` with exit 130 / 143.
    The previous signal handlers and warning filters are restored afterwards."""
    with interrupts.deferred_signals(), warnings.catch_warnings():
        quiet_warnings()
        try:
            args = parser.parse_args(None if argv is None else list(argv))
        except SystemExit as exc:  # --help (0) or a usage error (2), already printed
            return exc.code if isinstance(exc.code, int) else EXIT_BAD_INPUT
        with contextlib.ExitStack() as held:  # the output folders' locks, released at the end
            _HELD.append(held)
            try:
                return _body(args, body, parser)
            finally:
                _HELD.remove(held)


def _body(args: argparse.Namespace, body: Callable[[argparse.Namespace], int], parser: argparse.ArgumentParser) -> int:
    """body(args) with towfmu's errors turned into one line and an exit code (see run_command)."""
    try:
        interrupts.check()
        check_extras(parser, args)  # a missing optional dependency: one line, exit 2, before any work
        code = body(args)
        if interrupts.pending() is not None:  # a signal after the last safe point: all is written
            exc = Interrupted(interrupts.pending(), interrupts.last_time(), "after the results were written")
            if exc.time is None:
                exc.summary = "after the command had finished; its results are complete"
            return _interrupted(exc)
        return code
    except Interrupted as exc:
        return _interrupted(exc)
    except KeyboardInterrupt:  # only before the handlers were installed
        return _interrupted(Interrupted(interrupts.pending() or 2, None))
    except FieldError as exc:
        if getattr(exc, "unnamed", False):  # a chain given to a pair-only command: name the command
            exc = type(exc)(exc.field, f"a chain of {exc.n_ships} ships: {parser.prog} supports a pair (2 ships) "
                            "only for now")  # fmt: skip
        print_error(exc)
        return EXIT_BAD_INPUT
    except FmuMissingError as exc:
        from towfmu.fmu.catalog import build_command

        hint = "" if "build" in str(exc) else f" (build them with: {build_command()})"
        print_error(f"{exc}{hint}")
        return EXIT_STOPPED
    except SimulationError as exc:
        print_error(f"simulation failed: {exc}")
        return EXIT_STOPPED
    except (TowfmuError, OSError) as exc:
        print_error(exc)
        return EXIT_STOPPED


def run_study(
    parser: argparse.ArgumentParser,
    argv: Sequence[str] | None,
    run: Callable[[argparse.Namespace], tuple[str, list]],
) -> int:
    """:func:`run_command` for a study (sweep, region, limit-cycle): ``run(args)`` returns
    (summary, files written); both go to stdout unless ``args.quiet``. An interrupted study
    writes its partial table and says so in its one line ``interrupted: ...``."""

    def body(args: argparse.Namespace) -> int:
        summary, files = run(args)
        if not getattr(args, "quiet", False):
            print(summary)
            for f in files:
                print(f"wrote {f}")
        return EXIT_OK

    return run_command(parser, argv, body)
