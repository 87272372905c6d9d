"""The docs site (mkdocs.yml): it builds with warnings as errors, every docs/*.md page and notebook is
in it, the notebooks run, and the API reference holds every public name of towfmu.

The build needs the ``docs`` extra (``pip install -e ".[docs]"``); without it these tests are skipped,
except on CI (``CI`` set), where a missing extra fails them.
"""

from __future__ import annotations

import importlib.util
import json
import os
import subprocess
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
DOCS = ROOT / "docs"
PAGES = sorted(p.stem for p in DOCS.glob("*.md"))
NOTEBOOKS = sorted(DOCS.glob("notebooks/*.ipynb"))


def _need_docs_extra() -> None:
    missing = [m for m in ("mkdocs", "material", "mkdocstrings_handlers.python", "mkdocs_jupyter", "ipykernel")
               if importlib.util.find_spec(m.split(".")[0]) is None]  # fmt: skip
    if missing and not os.environ.get("CI"):
        pytest.skip(f"the docs extra is not installed ({', '.join(missing)}): pip install -e '.[docs]'")


def _module(path: Path, name: str):
    spec = importlib.util.spec_from_file_location(name, path)
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module


@pytest.fixture(scope="module")
def site(tmp_path_factory: pytest.TempPathFactory) -> Path:
    """``mkdocs build --strict`` into a temporary folder (the notebooks are executed: ~20 s)."""
    _need_docs_extra()
    out = tmp_path_factory.mktemp("site")
    env = {**os.environ, "PYTHONPATH": str(ROOT), "NO_MKDOCS_2_WARNING": "1"}
    proc = subprocess.run([sys.executable, "-m", "mkdocs", "build", "--strict", "--site-dir", str(out)],
                          cwd=ROOT, env=env, capture_output=True, text=True, timeout=300)  # fmt: skip
    assert proc.returncode == 0, proc.stdout[-4000:] + proc.stderr[-8000:]
    return out


def test_every_docs_page_and_notebook_is_in_the_nav() -> None:
    """A page that mkdocs.yml's nav does not name is appended by the hook (no build needed)."""
    _need_docs_extra()
    from mkdocs.config import load_config

    hooks = _module(DOCS / "_site" / "hooks.py", "docs_site_hooks")
    config = load_config(str(ROOT / "mkdocs.yml"))
    listed = hooks._listed(hooks.on_config(config)["nav"])
    assert {f"{p}.md" for p in PAGES} <= listed
    assert {f"notebooks/{p.name}" for p in NOTEBOOKS} <= listed
    assert {"index.md", "reference/index.md", "reference/functions.md", "reference/results.md"} <= listed


def test_a_new_page_is_added_to_the_nav(monkeypatch: pytest.MonkeyPatch, tmp_path: Path) -> None:
    """A page written later lands in its section (docs/tandem-tows.md: the user guide) or under "More",
    without editing mkdocs.yml."""
    hooks = _module(DOCS / "_site" / "hooks.py", "docs_site_hooks")
    (tmp_path / "notebooks").mkdir()
    for name in ("user-guide.md", "tandem-tows.md", "new-page.md"):
        (tmp_path / name).write_text("# x\n")
    monkeypatch.setattr(hooks, "DOCS", tmp_path)
    nav = hooks.on_config({"nav": [{"Home": "index.md"}, {"User guide": ["user-guide.md"]}]})["nav"]
    assert nav == [{"Home": "index.md"}, {"User guide": ["user-guide.md", "tandem-tows.md"]}, {"More": ["new-page.md"]}]


def test_notebooks_are_stored_without_outputs() -> None:
    """They are executed when the site is built: the repository holds their source only."""
    assert len(NOTEBOOKS) >= 2
    for path in NOTEBOOKS:
        cells = json.loads(path.read_text(encoding="utf-8"))["cells"]
        code = [c for c in cells if c["cell_type"] == "code"]
        assert code and all(not c["outputs"] and c["execution_count"] is None for c in code), path.name


def test_sphinx_roles_become_links_to_documented_names_or_code() -> None:
    pytest.importorskip("griffe")
    roles = _module(DOCS / "_site" / "griffe_roles.py", "docs_site_roles")
    public = roles._public()
    assert roles.link("~towfmu.linear.stability.StabilityReport", "~", public) == (
        "[`StabilityReport`][towfmu.linear.stability.StabilityReport]"
    )
    assert roles.link("load_scenario", "", public) == "[`load_scenario`][towfmu.api.load_scenario]"
    assert roles.link("towfmu.physics.units.KINDS", "", public) == "`towfmu.physics.units.KINDS`"  # not public
    assert roles.link("Scenario.no_such_attribute", "", public) == "`Scenario.no_such_attribute`"
    assert roles.ROLE.sub("x", "see :func:`a.b` and :class:`~c.D`") == "see x and x"


def test_the_site_has_every_page(site: Path) -> None:
    for page in PAGES:
        assert (site / page / "index.html").is_file(), f"docs/{page}.md is not in the site"
    home = (site / "index.html").read_text(encoding="utf-8")
    assert "Quick start" in home and 'href="user-guide/"' in home  # README, its docs/ links made site links


def test_the_notebooks_ran(site: Path) -> None:
    pair = (site / "notebooks" / "unstable_pair" / "index.html").read_text(encoding="utf-8")
    si = (site / "notebooks" / "si_tow" / "index.html").read_text(encoding="utf-8")
    for html in (pair, si):
        assert "data:image/png;base64" in html  # the plot was drawn
        assert "Traceback" not in html
    assert "UNSTABLE" in pair and "per L/U" in pair
    assert "1/s" in si and "P(unstable)" in si and "120000 N" in si


def test_the_api_reference_has_every_public_name(site: Path) -> None:
    hooks = _module(DOCS / "_site" / "hooks.py", "docs_site_hooks")
    import towfmu

    html = "".join(p.read_text(encoding="utf-8") for p in (site / "reference").glob("*/index.html"))
    documented = [p.rsplit(".", 1)[1] for paths in hooks.reference_groups().values() for p in paths]
    assert sorted(documented) == sorted(set(towfmu.__all__) - {"__version__"})
    for paths in hooks.reference_groups().values():
        for path in paths:
            assert f'id="{path}"' in html, f"{path} is not in the API reference"
    assert ":func:`" not in html and ":class:`" not in html  # the Sphinx roles were rewritten
