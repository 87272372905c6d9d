"""Write the explorer's screenshots in docs/figures/ (docs/explorer.md shows them).

    python docs/scripts/explorer_screenshots.py [--out docs/figures]

For unstable.json (nondimensional) and tug_barge.json (SI) it starts ``towfmu explore SCENARIO
--no-browser`` on a free port, opens the page in headless chromium (selenium), waits for the verdict
and the margins, presses Simulate, waits for the run to finish and saves
``explorer_<scenario>.png``. Needs chromium, chromium-driver and the extra ``explore``.
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parents[2]
sys.path.insert(0, str(ROOT))

from towfmu.explore.browser import browser_missing, external_requests, find, new_driver, serve, wait_for  # noqa: E402

#: The scenarios shown, each with the deep link it is opened with (empty: its own values).
SHOTS = {"unstable": "", "tug_barge": ""}
CLICK_JS = "arguments[0].shadowRoot.querySelector('button').click();"


def shoot(driver, scenario: str, query: str, out: Path) -> Path:
    """One screenshot of the explorer of ``scenario`` after a simulation."""
    with serve(scenario) as info:
        driver.get(info["url"] + (f"?{query}" if query else ""))
        wait_for(lambda: "computing" not in (find(driver, "#verdict").text or "computing"), 30)
        driver.execute_script(CLICK_JS, find(driver, ".simulate"))
        wait_for(lambda: find(driver, "#sim-status").text.startswith(("done", "stopped", "simulation failed")), 120)
        path = out / f"explorer_{scenario}.png"
        driver.save_screenshot(str(path))
        outside = external_requests(driver)
        if outside:
            raise SystemExit(f"error: the page requested {outside}")
    print(f"wrote {path.relative_to(ROOT) if path.is_relative_to(ROOT) else path}")
    return path


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--out", type=Path, default=ROOT / "docs" / "figures")
    args = parser.parse_args()
    missing = browser_missing()
    if missing:
        print(f"error: browser: {missing}", file=sys.stderr)
        return 2
    args.out.mkdir(parents=True, exist_ok=True)
    driver = new_driver(width=1500, height=1400)
    try:
        for scenario, query in SHOTS.items():
            shoot(driver, scenario, query, args.out)
    finally:
        driver.quit()
    return 0


if __name__ == "__main__":
    sys.exit(main())
