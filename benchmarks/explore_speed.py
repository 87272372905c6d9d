"""Speed of the explorer's server side (towfmu explore): a control change and a stability map.

For each scenario (unstable.json, nondimensional; tug_barge.json, SI) it times, median of R repeats:

* a control change to the updated verdict and eigenvalues: ``Explorer.set_values`` (the scenario
  re-read with the new value) + ``Explorer.verdict`` (the closed form's 8x8 and its eigenvalues) +
  ``Explorer.path`` (the least-damped mode's path along the control, 80 points), what the page redraws
  at once (target < 50 ms);
* a 40 x 40 stability map of TC against the towline length with the classical criteria (the page
  redraws it next; target < 300 ms);
* the margins (``compute_margins`` without the normal form, redrawn once the controls rest; no target).

With ``--browser`` (chromium, chromium-driver and selenium) it also measures the whole loop in the
page: ``towfmu explore`` serving, a TC typed into its box, until the verdict element shows the new
degree of stability (a MutationObserver in the page times it: websocket both ways, the server's
callback and the redraw; the margins follow when the controls rest).

    python benchmarks/explore_speed.py [--repeats R] [--browser] [--json results/explore_speed.json]
"""

from __future__ import annotations

import argparse
import json
import os
import statistics
import sys
import time
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

from towfmu.api import load_scenario  # noqa: E402
from towfmu.explore.state import Explorer  # noqa: E402

TARGET_CHANGE_MS, TARGET_MAP_MS = 50.0, 300.0


def _median_ms(fn, repeats: int) -> float:
    times = []
    for _ in range(repeats):
        t = time.perf_counter()
        fn()
        times.append((time.perf_counter() - t) * 1e3)
    return statistics.median(times)


def measure(name: str, repeats: int) -> dict:
    """The medians [ms] of one scenario."""
    ex = Explorer(load_scenario(name))
    tc0 = ex.values["tc"]
    k = [0]

    def change() -> None:
        k[0] += 1
        ex.set_values({"tc": tc0 * (1.0 + 0.01 * (k[0] % 7))})
        ex.verdict()
        ex.path("tc")

    return {
        "change_ms": _median_ms(change, repeats),
        "map_ms": _median_ms(lambda: ex.stability_map("tc", "length", 40), repeats),
        "margins_ms": _median_ms(ex.margins, max(3, repeats // 4)),
    }


#: Time a typed TC until the verdict element changes, in the page (resolves with the milliseconds).
BROWSER_JS = """
const done = arguments[arguments.length - 1];
function find(root, sel) {
  const e = root.querySelector(sel);
  if (e) return e;
  for (const el of root.querySelectorAll('*')) {
    if (el.shadowRoot) { const r = find(el.shadowRoot, sel); if (r) return r; }
  }
  return null;
}
const v = find(document, '#verdict');
const root = v.getRootNode();
const input = find(document, '.input-tc').shadowRoot.querySelector('input');
const before = v.textContent;
const t0 = performance.now();
const obs = new MutationObserver(() => {
  const n = root.querySelector('#verdict');
  if (n && n.textContent !== before) { obs.disconnect(); done(performance.now() - t0); }
});
obs.observe(root, {subtree: true, childList: true, characterData: true});
input.value = arguments[0];
input.dispatchEvent(new Event('change', {bubbles: true}));
"""


def measure_browser(name: str, repeats: int) -> float:
    """The median [ms] of a typed TC to the redrawn verdict in headless chromium."""
    from towfmu.explore.browser import find, new_driver, serve, wait_for

    def rested(d) -> bool:
        el = find(d, "#verdict")
        return el is not None and bool(el.text) and "computing" not in el.text

    tc0 = Explorer(load_scenario(name)).values["tc"]
    times = []
    with serve(name) as info:
        d = new_driver()
        try:
            d.set_script_timeout(20)
            d.get(info["url"])
            wait_for(lambda: rested(d), 30)
            for i in range(repeats):
                times.append(d.execute_async_script(BROWSER_JS, f"{tc0 * (0.9 + 0.02 * (i % 10)):.6g}"))
                wait_for(lambda: rested(d), 20)
        finally:
            d.quit()
    return statistics.median(times)


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--repeats", type=int, default=21)
    parser.add_argument("--browser", action="store_true", help="also the typed-TC-to-verdict loop in chromium")
    parser.add_argument("--json", type=Path, default=None, help="write the figures to this JSON file")
    args = parser.parse_args()
    out = {"scenarios": {}, "targets": {"change_ms": TARGET_CHANGE_MS, "map_ms": TARGET_MAP_MS}}
    ok = True
    for name in ("unstable", "tug_barge"):
        r = measure(name, args.repeats)
        out["scenarios"][name] = r
        ok &= r["change_ms"] < TARGET_CHANGE_MS and r["map_ms"] < TARGET_MAP_MS
        if args.browser:
            r["browser_change_ms"] = measure_browser(name, min(args.repeats, 15))
        print(f"{name:10s} control change -> verdict + eigenvalues + path: median {r['change_ms']:6.2f} ms "
              f"(target < {TARGET_CHANGE_MS:g}); 40 x 40 map: {r['map_ms']:6.1f} ms (target < {TARGET_MAP_MS:g}); "
              f"margins: {r['margins_ms']:6.1f} ms")  # fmt: skip
        if "browser_change_ms" in r:
            print(f"{name:10s} in chromium: typed TC -> verdict redrawn: median {r['browser_change_ms']:6.1f} ms")
    out["load_average"] = os.getloadavg()[0]
    print("targets met" if ok else "targets MISSED")
    if args.json is not None:
        args.json.parent.mkdir(parents=True, exist_ok=True)
        args.json.write_text(json.dumps(out, indent=2) + "\n")
    return 0 if ok else 1


if __name__ == "__main__":
    sys.exit(main())
