"""MkDocs hooks of the docs site (mkdocs.yml): the home page, the API reference, a complete nav.

- The home page is README.md (the repository's front page), its ``docs/X.md`` links made site links.
- The API reference is generated from ``towfmu.__all__`` (one mkdocstrings block per public name,
  grouped by kind), so a name added to the package appears without editing a page.
- Every ``docs/*.md`` page and ``docs/notebooks/*.ipynb`` notebook that ``nav`` does not list is
  appended to it ("More", "Examples"), so a new page never breaks ``mkdocs build --strict``.
"""

from __future__ import annotations

import inspect
import os
import re
import sys
from pathlib import Path
from typing import Any

ROOT = Path(__file__).resolve().parents[2]
DOCS = ROOT / "docs"

#: (page, title, what it holds) of the API reference, in nav order
REFERENCE = (
    ("reference/functions.md", "Functions", "The API's functions: load, simulate, linearise, study, design, export."),
    ("reference/results.md", "Results", "What the functions return."),
    ("reference/classes.md", "Scenario and data", "The scenario, the ships' data, the scale and the other classes."),
    ("reference/constants.md", "Names and constants", "The state, signal and gain names; the ships; Clarke's scatter."),
    ("reference/errors.md", "Errors", "What the API raises: every error is a TowfmuError."),
)
#: the nav section of a page that mkdocs.yml does not list yet (pages written by work in progress);
#: any other unlisted page goes under "More"
SECTION_OF = {"tandem-tows.md": "User guide", "explorer.md": "User guide"}
RESULT_SUFFIXES = ("Result", "Report", "Model", "Analysis", "Point", "Points")


def _checkout_first() -> None:
    """This checkout's towfmu for the API pages and the notebooks' kernels (also without PYTHONPATH)."""
    if str(ROOT) not in sys.path:
        sys.path.insert(0, str(ROOT))
    paths = os.environ.get("PYTHONPATH", "").split(os.pathsep)
    if str(ROOT) not in paths:
        os.environ["PYTHONPATH"] = os.pathsep.join([str(ROOT), *filter(None, paths)])


def reference_groups() -> dict[str, list[str]]:
    """Each reference page -> the dotted paths (module.name) of the public names it documents
    (every name of ``towfmu.__all__`` but ``__version__``)."""
    _checkout_first()
    import towfmu

    groups: dict[str, list[str]] = {page: [] for page, _, _ in REFERENCE}
    public = set(towfmu.__all__)
    for name in towfmu._EXPORTS:  # in the order the package lists them (grouped by what they are)
        if name not in public:
            continue
        obj = getattr(towfmu, name)
        module = towfmu._EXPORTS[name]
        if inspect.isclass(obj) and issubclass(obj, BaseException):
            page = "reference/errors.md"
        elif inspect.isclass(obj):
            page = "reference/results.md" if name.endswith(RESULT_SUFFIXES) else "reference/classes.md"
        elif callable(obj):
            page = "reference/functions.md"
        else:
            page = "reference/constants.md"
        groups[page].append(f"{module}.{name}")
    return groups


def reference_pages() -> dict[str, str]:
    """The generated reference pages: path -> Markdown (an overview, then one page per group)."""
    groups = reference_groups()
    overview = [
        "# API reference",
        "",
        "Every public name of the `towfmu` package (`towfmu.__all__`), imported on first use:",
        "`import towfmu` stays fast. Generated from the docstrings (numpydoc).",
        "",
        "| page | names |",
        "|---|---|",
    ]
    pages = {}
    for page, title, what in REFERENCE:
        paths = groups[page]
        if not paths:
            continue
        names = ", ".join(f"[`{p.rsplit('.', 1)[1]}`][{p}]" for p in paths)
        overview.append(f"| [{title}]({page.split('/', 1)[1]}) | {names} |")
        body = [f"# {title}", "", what, ""]
        for p in paths:
            body += [f"::: {p}", ""]
        pages[page] = "\n".join(body)
    return {"reference/index.md": "\n".join(overview) + "\n", **pages}


def home_page() -> str:
    """README.md with its ``docs/`` links made relative to the site's root."""
    text = (ROOT / "README.md").read_text(encoding="utf-8")
    return re.sub(r"\]\(docs/", "](", text)


def _listed(nav: Any) -> set[str]:
    """Every page path that a nav (nested lists and dicts) names."""
    if isinstance(nav, str):
        return {nav}
    if isinstance(nav, dict):
        return set().union(*(_listed(v) for v in nav.values()))
    if isinstance(nav, list):
        return set().union(*(_listed(v) for v in nav)) if nav else set()
    return set()


def _expand_reference(nav: list) -> list:
    """Replace the nav's ``reference/index.md`` entry by the section of the generated pages."""
    out = []
    for item in nav:
        if isinstance(item, dict):
            ((title, value),) = item.items()
            if value == "reference/index.md":
                value = [{"Overview": "reference/index.md"}] + [
                    {t: page} for page, t, _ in REFERENCE if page in reference_pages()
                ]
            elif isinstance(value, list):
                value = _expand_reference(value)
            item = {title: value}
        out.append(item)
    return out


def on_config(config: Any) -> Any:
    nav = _expand_reference(list(config["nav"] or []))
    listed = _listed(nav)
    pages = sorted(p.name for p in DOCS.glob("*.md"))
    notebooks = sorted(f"notebooks/{p.name}" for p in (DOCS / "notebooks").glob("*.ipynb"))
    sections = {title: value for item in nav if isinstance(item, dict) for title, value in item.items()}
    more = []
    for page in (p for p in pages if p not in listed):
        section = sections.get(SECTION_OF.get(page, ""))
        if isinstance(section, list):
            section.append(page)
        else:
            more.append(page)
    examples = [p for p in notebooks if p not in listed]
    if examples:
        nav.append({"More examples": examples})
    if more:
        nav.append({"More": more})
    config["nav"] = nav
    return config


def on_files(files: Any, config: Any) -> Any:
    from mkdocs.structure.files import File

    files.append(File.generated(config, "index.md", content=home_page()))
    for path, text in reference_pages().items():
        files.append(File.generated(config, path, content=text))
    return files
