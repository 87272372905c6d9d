"""The stability explorer in the browser: controls, live verdict, eigenvalues, a stability map.

    towfmu explore SCENARIO [--port P] [--host 127.0.0.1] [--no-browser] [--fmu-dir DIR]

Serves a local page (a Bokeh server) where the autopilot's time constant, the towline's tension,
length and attachment points (and the speed of an SI scenario) are sliders or typed values; every
change redraws, from the closed form, the verdict, the eigenvalues, the path of the least-damped
mode, a stability map of two controls (click it to set them), the margins and the least-damped
mode. Simulate runs the co-simulation of the FMUs for the current values (as towfmu run); the URL
carries the current values (``?tc=1.05&length=1.3``, in the scenario's units), and Export downloads
the scenario with them. The page binds 127.0.0.1 only unless --host says otherwise and needs no
network (Bokeh serves its own scripts). Ctrl-C stops it. Needs the extra: pip install 'towfmu[explore]'.
"""

from __future__ import annotations

import argparse
import sys
import time
from pathlib import Path
from typing import Optional, Sequence

import towfmu.interrupts as interrupts
from towfmu.cli.common import EXIT_OK, CommandParser, run_command
from towfmu.errors import ScenarioError

#: How often the server looks at the interrupt flag (Ctrl-C) [ms].
POLL_MS = 200


def build_parser() -> CommandParser:
    """The argument parser of ``towfmu explore``."""
    parser = CommandParser(
        prog="towfmu explore",
        description=__doc__,
        examples=["towfmu explore unstable", "towfmu explore scenarios/tug_barge.json --port 5007 --no-browser"],
        extras=[("bokeh", None)],
    )
    parser.add_argument("scenario", metavar="SCENARIO", help="scenario JSON file or bundled name (e.g. unstable)")
    parser.add_argument("--port", type=int, default=0, help="the port (default: a free one)")
    parser.add_argument("--host", default=None, help="the address to bind (default 127.0.0.1, this machine only)")
    parser.add_argument("--no-browser", action="store_true", help="do not open a browser")
    parser.add_argument("--fmu-dir", type=Path, default=None, help="folder of the built FMUs (for Simulate)")
    return parser


def _explore(args: argparse.Namespace) -> int:
    from towfmu.explore.server import LOCAL_HOST, make_server
    from towfmu.explore.state import Explorer
    from towfmu.scenario import load_scenario

    if not 0 <= args.port <= 65535:
        raise ScenarioError("--port", f"must be in 0..65535, got {args.port}")
    host = args.host or LOCAL_HOST
    if args.host is not None and args.host not in (LOCAL_HOST, "localhost"):
        print(f"warning: --host {host}: the explorer is reachable from other machines", file=sys.stderr)
    base = Explorer(load_scenario(args.scenario))
    try:
        server = make_server(base, args.port, host, None if args.fmu_dir is None else str(args.fmu_dir))
    except OSError as exc:
        raise ScenarioError("--port", f"cannot listen on {host}:{args.port}: {exc.strerror or exc}") from None
    shown = LOCAL_HOST if host in (LOCAL_HOST, "0.0.0.0", "localhost") else host
    url = f"http://{shown}:{server.port}/"
    print(f"serving on {url}", flush=True)
    loop = server.io_loop

    def watch() -> None:
        if interrupts.pending() is not None:
            interrupts.acknowledge()
            server.stop()
            loop.stop()

    from tornado.ioloop import PeriodicCallback

    PeriodicCallback(watch, POLL_MS).start()
    if not args.no_browser:
        import webbrowser

        loop.add_callback(lambda: webbrowser.open(url))
    started = time.monotonic()
    try:
        loop.start()
    finally:
        from towfmu.explore.simulation import SimulationRun

        SimulationRun.cancel_all()  # a simulation still running stops at its next macro step
    signum = interrupts.pending()
    if signum is not None:
        from towfmu.errors import Interrupted

        exc = Interrupted(signum, None, "serving the explorer")
        exc.summary = f"the explorer stopped after serving {url} for {time.monotonic() - started:.0f} s"
        raise exc
    return EXIT_OK


def main(argv: Optional[Sequence[str]] = None) -> int:
    """Run ``towfmu explore`` with ``argv``; 0 (or 130 on Ctrl-C) when stopped, 2 bad input."""
    return run_command(build_parser(), argv, _explore)


if __name__ == "__main__":
    sys.exit(main())
