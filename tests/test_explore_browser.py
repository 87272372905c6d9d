"""towfmu explore in a real browser: headless chromium driven by selenium against the running server.

One server per scenario (started by the test on a free port, ``towfmu explore ... --no-browser``),
one browser: deep links on each side of the closed form's critical TC, a typed control and the
redraw, a click on the map, Simulate (the plot fills), Export (the file equals the explorer's
scenario with the current values), screenshots, no request outside 127.0.0.1, Ctrl-C stops it.
Skipped, saying why, without chromium, chromedriver or selenium (.ci/run installs them).
"""

from __future__ import annotations

import json
import time
from urllib.parse import parse_qs, urlparse

import pytest

from towfmu.explore.browser import browser_missing, external_requests, find, new_driver, serve, wait_for

pytest.importorskip("bokeh")
_MISSING = browser_missing()
pytestmark = pytest.mark.skipif(_MISSING is not None, reason=str(_MISSING))

SET_INPUT_JS = """
const host = arguments[0];
const input = host.shadowRoot.querySelector('input');
input.value = arguments[1];
input.dispatchEvent(new Event('change', {bubbles: true}));
"""
CLICK_BUTTON_JS = "arguments[0].shadowRoot.querySelector('button').click();"
ROWS_JS = "const d = Bokeh.documents[0].get_model_by_name(arguments[0]).data; return [d.label, d.xs[0].length];"
POINT_JS = "const d = Bokeh.documents[0].get_model_by_name('map-point').data; return [d.x[0], d.y[0]];"


def _verdict(driver) -> str:
    """The verdict element's text once the margins sentence is in."""

    def ready():
        el = find(driver, "#verdict")
        text = el.text if el is not None else ""
        return text if text and "computing" not in text else None

    return wait_for(ready, 20)


@pytest.fixture(scope="module")
def driver(tmp_path_factory):
    downloads = tmp_path_factory.mktemp("downloads")
    d = new_driver(downloads)
    d.downloads = downloads
    yield d
    d.quit()


def test_unstable_in_the_browser(driver, tmp_path):
    from towfmu.api import load_scenario
    from towfmu.nonlinear.margins import compute_margins

    sc = load_scenario("unstable")
    tc_crit = compute_margins(sc, hopf=False).margins["tc"].below.value  # the Hopf point below TC = 1.2
    with serve("unstable") as info:
        assert info["line"].startswith("serving on http://127.0.0.1:")
        url = info["url"]
        # deep links on each side of the critical TC
        driver.get(f"{url}?tc={tc_crit * 0.97:.6g}&length=1.2")
        text = _verdict(driver)
        assert text.startswith("stable: degree of stability -"), text
        assert "per L/U" in text and "makes it unstable" in text
        driver.get(f"{url}?tc={tc_crit * 1.03:.6g}")
        text = _verdict(driver)
        assert text.startswith("unstable: degree of stability "), text
        assert "makes it stable" in text
        # type a control: the verdict is redrawn and the URL follows
        driver.execute_script(SET_INPUT_JS, find(driver, ".input-tc"), "0.9")
        wait_for(lambda: _verdict(driver).startswith("stable:"), 20)
        wait_for(lambda: parse_qs(urlparse(driver.current_url).query).get("tc") == ["0.9"], 10)
        # simulate (TC = 0.9, stable): progress, then the four plots fill
        driver.execute_script(CLICK_BUTTON_JS, find(driver, ".simulate"))
        status = wait_for(
            lambda: (lambda t: t if t.startswith(("done", "stopped", "simulation failed")) else None)(
                find(driver, "#sim-status").text
            ),
            60,
        )
        assert status == "done: completed", status
        labels, n = driver.execute_script(ROWS_JS, "sim-offsets")
        assert labels == ["y1", "y2"] and n == int(round(sc.simulation.stop_time / sc.simulation.output_interval)) + 1
        assert driver.execute_script(ROWS_JS, "sim-towline angle")[0] == ["gamma"]
        # click the map: the point and the URL move to where it was clicked
        before = driver.execute_script(POINT_JS)
        from selenium.webdriver.common.action_chains import ActionChains

        smap = find(driver, ".stability-map")
        ActionChains(driver).move_to_element_with_offset(smap, 40, 30).click().perform()
        after = wait_for(lambda: (lambda p: p if p != before else None)(driver.execute_script(POINT_JS)), 10)
        q = parse_qs(urlparse(driver.current_url).query)
        assert float(q["tc"][0]) == pytest.approx(after[0]) and float(q["length"][0]) == pytest.approx(after[1])
        _verdict(driver)
        # export: the downloaded scenario is the one with the current values
        driver.execute_script(CLICK_BUTTON_JS, find(driver, ".export"))
        path = wait_for(lambda: next(iter(driver.downloads.glob("unstable_explored*.json")), None), 10)
        time.sleep(0.2)
        exported = json.loads(path.read_text())
        assert exported["controller"]["time_constant"] == pytest.approx(after[0], rel=1e-12)
        assert exported["towline"]["length"] == pytest.approx(after[1], rel=1e-12)
        assert exported["ships"] == sc.source["ships"] and exported["simulation"] == sc.source["simulation"]
        driver.save_screenshot(str(tmp_path / "explorer_unstable.png"))
        assert external_requests(driver) == []
    assert info["returncode"] in (0, 130)


def test_si_tug_barge_in_the_browser(driver, tmp_path):
    with serve("tug_barge") as info:
        driver.get(f"{info['url']}?tc=10&speed=3")
        text = _verdict(driver)
        assert text.split(":")[0] in ("stable", "unstable") and " 1/s" in text, text
        assert find(driver, ".slider-speed") is not None
        driver.save_screenshot(str(tmp_path / "explorer_tug_barge.png"))
        assert external_requests(driver) == []
    assert info["returncode"] in (0, 130)
