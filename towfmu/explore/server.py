"""Serve the explorer: a Bokeh server (tornado) in this process, on 127.0.0.1 unless told otherwise.

Bokeh serves BokehJS and its styles from its own package (``/static/``), so the page loads with no
network; the page's session talks to the server over a websocket on the same address.
"""

from __future__ import annotations

from typing import Any, Optional

from towfmu.explore.app import application, check_scenario
from towfmu.explore.state import Explorer

__all__ = ["LOCAL_HOST", "make_server"]

#: The address the explorer binds unless ``--host`` says otherwise.
LOCAL_HOST = "127.0.0.1"


def make_server(base: Explorer, port: int = 0, host: str = LOCAL_HOST, fmu_dir: Optional[str] = None) -> Any:
    """A started-but-not-running Bokeh ``Server`` of the explorer of ``base`` at ``host``:``port``
    (0: a free port; ``server.port`` says which). Run it with ``server.io_loop.start()``; stop it with
    ``server.stop()`` and ``server.io_loop.stop()``."""
    from bokeh.application import Application
    from bokeh.application.handlers.function import FunctionHandler
    from bokeh.server.server import Server

    check_scenario(base)
    if port == 0:
        port = _free_port(host)
    origins = sorted({f"{LOCAL_HOST}:{port}", f"localhost:{port}", f"{host}:{port}"})
    app = Application(FunctionHandler(application(base, fmu_dir)))
    server = Server({"/": app}, address=host, port=port, allow_websocket_origin=origins, num_procs=1)
    server.start()
    return server


def _free_port(host: str) -> int:
    import socket

    with socket.socket(socket.AF_INET, socket.SOCK_STREAM) as s:
        s.bind((host if host != "0.0.0.0" else "", 0))
        return int(s.getsockname()[1])
