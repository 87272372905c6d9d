"""``towfmu <command> ...``: one entry point for every command.

Each command is a module of :mod:`towfmu.cli` with ``main(argv=None) -> int``; it is imported only
when it runs, so ``towfmu --help`` stays fast. ``python -m towfmu.<module>`` runs the same code.
"""

from __future__ import annotations

import sys
from collections.abc import Sequence

from towfmu.cli.common import EXIT_BAD_INPUT, EXIT_CODES, EXIT_OK

__all__ = ["COMMANDS", "main"]

#: command -> (module under towfmu.cli, one-line summary)
COMMANDS: dict[str, tuple[str, str]] = {
    "run": ("run", "co-simulate a scenario (or an .ssp), print its stability verdict, write the results"),
    "build": ("build", "build the four FMUs (and the bundled scenarios' .ssp packages)"),
    "sweep": ("sweep", "degree of stability against one parameter (a study spec)"),
    "region": ("region", "stability regions: where the degree of stability changes sign"),
    "design": ("design", "design the leading ship's autopilot gains for the tow over an envelope"),
    "limit-cycle": ("limit_cycle", "how stability is lost: limit cycles, Hopf type, basin edges"),
    "uncertainty": ("uncertainty", "probability of instability under uncertain coefficients, Sobol indices"),
    "rudder": ("rudder", "rudder coefficients from a turning test (thesis Appendix F)"),
    "ship": ("ship", "a ship's prime coefficients from its main particulars (Clarke et al. 1983)"),
    "export-ssp": ("export_ssp", "write a scenario as an SSP 1.0 package for other FMI/SSP tools"),
    "export-tow": ("export_pair", "write a scenario, a pair or a chain, as one FMU (its FMUs in one container)"),
    "export-pair": ("export_pair", "the same as export-tow (its name from when every tow was a pair)"),
}


def _usage() -> str:
    width = max(map(len, COMMANDS))
    lines = ["usage: towfmu <command> [options]   (towfmu <command> --help for each)", "", "commands:"]
    lines += [f"  {name:<{width}}  {summary}" for name, (_, summary) in COMMANDS.items()]
    lines += [
        "",
        "examples:",
        "  towfmu build                                  build the FMUs (once; see towfmu build --help)",
        "  towfmu run unstable                           a bundled scenario, by name",
        "  towfmu run scenarios/unstable.json --stop-time 50 --out results/short",
        "  towfmu region appendix_l                      a bundled study spec, by name",
    ]
    lines += ["", "exit codes:"] + [f"  {code:<3d} {text}" for code, text in EXIT_CODES]
    return "\n".join(lines)


def main(argv: Sequence[str] | None = None) -> int:
    """Dispatch ``argv`` (default sys.argv[1:]) to its command; returns the exit code."""
    args = list(sys.argv[1:] if argv is None else argv)
    if not args or args[0] in ("-h", "--help", "help"):
        print(_usage())
        return EXIT_OK
    if args[0] == "--version":
        from towfmu._version import __version__

        print(f"towfmu {__version__}")
        return EXIT_OK
    name, rest = args[0], args[1:]
    if name not in COMMANDS:
        known = ", ".join(COMMANDS)
        print(f"error: command: unknown command {name!r}; known: {known} (see towfmu --help)", file=sys.stderr)
        return EXIT_BAD_INPUT
    from towfmu.interrupts import run_module_main

    return run_module_main(f"towfmu.cli.{COMMANDS[name][0]}", rest)


if __name__ == "__main__":
    sys.exit(main())
