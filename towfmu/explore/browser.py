"""Drive the explorer in a real browser: Debian's chromium through chromedriver and selenium.

Used by the browser tests (tests/test_explore_browser.py) and by the script that makes the docs'
screenshots (docs/scripts/explorer_screenshots.py). Bokeh renders each widget in a shadow DOM, so
elements are found by a small script that walks every ``shadowRoot`` (:data:`FIND_JS`).
"""

from __future__ import annotations

import contextlib
import os
import shutil
import signal
import socket
import subprocess
import sys
import time
from collections.abc import Iterator
from pathlib import Path
from typing import Any, Optional
from urllib.parse import urlparse

__all__ = ["FIND_JS", "browser_missing", "external_requests", "find", "new_driver", "serve", "wait_for"]

#: Find the first element matching a CSS selector in the document or any shadow root under it.
FIND_JS = """
const sel = arguments[0];
function find(root) {
  const e = root.querySelector(sel);
  if (e) return e;
  for (const el of root.querySelectorAll('*')) {
    if (el.shadowRoot) { const r = find(el.shadowRoot); if (r) return r; }
  }
  return null;
}
return find(document);
"""


def browser_missing() -> Optional[str]:
    """Why the browser cannot be driven here (None: chromium, chromedriver and selenium are present)."""
    for exe in ("chromium", "chromedriver"):
        if shutil.which(exe) is None:
            return f"{exe} is not installed (apt-get install chromium chromium-driver)"
    try:
        import selenium  # noqa: F401
    except ImportError:
        return "selenium is not installed (pip install 'towfmu[explore]')"
    return None


def new_driver(download_dir: Optional[Path] = None, width: int = 1500, height: int = 1500) -> Any:
    """A headless chromium (``--headless=new --no-sandbox``) with its performance log on and
    downloads going to ``download_dir``."""
    from selenium import webdriver
    from selenium.webdriver.chrome.service import Service

    opts = webdriver.ChromeOptions()
    opts.binary_location = shutil.which("chromium") or "chromium"
    for arg in ("--headless=new", "--no-sandbox", "--disable-gpu", "--disable-dev-shm-usage",
                f"--window-size={width},{height}", "--no-first-run", "--disable-extensions",
                "--disable-background-networking", "--disable-component-update", "--disable-sync"):  # fmt: skip
        opts.add_argument(arg)
    opts.set_capability("goog:loggingPrefs", {"performance": "ALL"})
    if download_dir is not None:
        opts.add_experimental_option("prefs", {"download.default_directory": str(download_dir),
                                               "download.prompt_for_download": False})  # fmt: skip
    driver = webdriver.Chrome(options=opts, service=Service(shutil.which("chromedriver") or "chromedriver"))
    if download_dir is not None:
        driver.execute_cdp_cmd("Browser.setDownloadBehavior", {"behavior": "allow", "downloadPath": str(download_dir)})
    return driver


def find(driver: Any, selector: str) -> Any:
    """The first element matching ``selector`` anywhere in the page (shadow roots included), or None."""
    return driver.execute_script(FIND_JS, selector)


def wait_for(condition: Any, timeout: float = 15.0, every: float = 0.05) -> Any:
    """Call ``condition()`` until it returns something truthy (returned) or ``timeout`` s pass
    (TimeoutError)."""
    end = time.monotonic() + timeout
    last: Any = None
    while time.monotonic() < end:
        try:
            last = condition()
        except Exception as exc:  # noqa: BLE001 - the page is still loading
            last = exc
        if last and not isinstance(last, Exception):
            return last
        time.sleep(every)
    raise TimeoutError(f"condition not met in {timeout:g} s (last: {last!r})")


def external_requests(driver: Any, allowed: tuple[str, ...] = ("127.0.0.1",)) -> list[str]:
    """The URLs the page requested (the performance log since the last call) whose host is not
    one of ``allowed`` (data: and blob: URLs are local)."""
    import json

    out = []
    for entry in driver.get_log("performance"):
        msg = json.loads(entry["message"])["message"]
        if msg.get("method") not in ("Network.requestWillBeSent", "Network.webSocketCreated"):
            continue
        url = msg["params"].get("request", {}).get("url") or msg["params"].get("url", "")
        u = urlparse(url)
        if u.scheme in ("data", "blob", "about", "chrome", "devtools"):
            continue
        if u.hostname not in allowed:
            out.append(url)
    return out


def free_port() -> int:
    """A free TCP port on 127.0.0.1."""
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return int(s.getsockname()[1])


@contextlib.contextmanager
def serve(scenario: str, port: Optional[int] = None, extra: tuple[str, ...] = (),
          timeout: float = 60.0) -> Iterator[dict[str, Any]]:  # fmt: skip
    """Run ``towfmu explore SCENARIO --port P --no-browser`` in a child process until the block
    ends (then Ctrl-C). Yields {"url", "process", "returncode" (set after the block)}."""
    port = port or free_port()
    env = dict(os.environ, PYTHONUNBUFFERED="1")
    cmd = [sys.executable, "-m", "towfmu", "explore", scenario, "--port", str(port), "--no-browser", *extra]
    proc = subprocess.Popen(cmd, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True, env=env)
    info: dict[str, Any] = {"process": proc, "returncode": None}
    try:
        assert proc.stdout is not None
        end = time.monotonic() + timeout
        line = ""
        while time.monotonic() < end:
            line = proc.stdout.readline()
            if line.startswith("serving on ") or not line:
                break
        if not line.startswith("serving on "):
            err = proc.stderr.read() if proc.stderr else ""
            raise RuntimeError(f"towfmu explore did not start: {line!r} {err[-2000:]}")
        info["url"] = line.split("serving on ", 1)[1].strip()
        info["line"] = line.strip()
        yield info
    finally:
        if proc.poll() is None:
            proc.send_signal(signal.SIGINT)
            try:
                proc.wait(timeout=15)
            except subprocess.TimeoutExpired:
                proc.kill()
                proc.wait()
        info["returncode"] = proc.returncode
