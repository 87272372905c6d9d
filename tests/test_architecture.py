"""The layout's rules: the import-linter contracts in pyproject.toml, and the curated API."""

from __future__ import annotations

import subprocess
import sys
from pathlib import Path

import pytest

import towfmu

ROOT = Path(__file__).resolve().parents[1]


def test_import_linter_contracts_are_kept() -> None:
    """physics < control < scenario < fmu, system < master < analyses < api < cli, and a
    standard-library-only physics; ``lint-imports`` exits 0 only if every contract is kept."""
    p = subprocess.run(
        [sys.executable, "-c", "import sys; from importlinter.cli import lint_imports; sys.exit(lint_imports())"],
        cwd=ROOT, capture_output=True, text=True, timeout=120,
    )  # fmt: skip
    assert p.returncode == 0, p.stdout[-3000:] + p.stderr[-2000:]
    assert "0 broken" in p.stdout


@pytest.mark.parametrize("name", towfmu.__all__)
def test_every_public_name_resolves(name: str) -> None:
    assert getattr(towfmu, name) is not None


def test_import_is_lazy() -> None:
    """``import towfmu`` loads no analysis (and no numpy): the command line starts fast."""
    code = "import sys, towfmu; print(sorted(m for m in sys.modules if m.startswith(('towfmu.', 'numpy', 'fmpy'))))"
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, cwd=ROOT, check=True).stdout
    assert out.strip() == "['towfmu._version']"


def test_unknown_attribute_raises() -> None:
    with pytest.raises(AttributeError):
        towfmu.no_such_thing  # noqa: B018


def test_master_names_match_the_registered_algorithms() -> None:
    from towfmu.master.algorithms import ALGORITHMS
    from towfmu.names import MASTER_NAMES

    assert set(ALGORITHMS) == set(MASTER_NAMES)


@pytest.mark.parametrize("command", sorted(__import__("towfmu.cli.main", fromlist=["COMMANDS"]).COMMANDS))
def test_every_command_help_shows_examples_and_exit_codes(command: str) -> None:
    p = subprocess.run([sys.executable, "-m", "towfmu", command, "--help"], capture_output=True, text=True,
                       cwd=ROOT, timeout=120)  # fmt: skip
    assert p.returncode == 0, p.stderr
    assert "examples:" in p.stdout and "exit codes:" in p.stdout and "130" in p.stdout


def _scenario_imports(package: str = "scenario") -> dict[str, set[str]]:
    """towfmu.<package>'s modules -> the package's modules each imports, at module or function level
    (``if TYPE_CHECKING:`` blocks left out: annotations only)."""
    import ast

    pkg = ROOT / "towfmu" / package
    dotted = f"towfmu.{package}"
    mods = {p.stem for p in pkg.glob("*.py") if p.stem != "__init__"}
    graph: dict[str, set[str]] = {}
    for m in mods:
        tree = ast.parse((pkg / f"{m}.py").read_text(encoding="utf-8"))
        skip = {id(n) for node in ast.walk(tree) if isinstance(node, ast.If) and "TYPE_CHECKING" in ast.unparse(node.test)
                for n in ast.walk(node)}  # fmt: skip
        out: set[str] = set()
        for node in ast.walk(tree):
            if id(node) in skip:
                continue
            if isinstance(node, ast.ImportFrom) and node.module == dotted:
                out |= {a.name for a in node.names if a.name in mods}
            elif isinstance(node, ast.ImportFrom) and (node.module or "").startswith(dotted + "."):
                out.add(node.module.split(".")[2])
            elif isinstance(node, ast.Import):
                out |= {a.name.split(".")[2] for a in node.names if a.name.startswith(dotted + ".")}
        graph[m] = out - {m}
    return graph


def test_scenario_modules_import_each_other_one_way() -> None:
    """No import cycle inside towfmu.scenario, not even through imports inside functions: schema (the
    reader) imports dimensional (the SI reader), both build on sections, never the other way round."""
    graph = _scenario_imports()
    assert "schema" not in graph["dimensional"] and "dimensional" in graph["schema"]

    def reach(start: str) -> set[str]:
        seen, todo = set(), [start]
        while todo:
            for n in graph.get(todo.pop(), ()):
                if n not in seen:
                    seen.add(n)
                    todo.append(n)
        return seen

    cycles = sorted(m for m in graph if m in reach(m))
    assert not cycles, {m: sorted(graph[m]) for m in cycles}


def test_engine_modules_import_each_other_one_way() -> None:
    """towfmu.engines: the registry (common) imports the adapters (ecos, libcosim), which import the
    shared helpers (support) only; no adapter imports the registry, no cycle even inside functions."""
    graph = _scenario_imports("engines")
    assert {"ecos", "libcosim", "support"} <= graph["common"]
    for adapter in ("ecos", "libcosim"):
        assert "common" not in graph[adapter] and "support" in graph[adapter], graph[adapter]
    assert not graph["support"] & {"common", "ecos", "libcosim"}

    def reach(start: str) -> set[str]:
        seen, todo = set(), [start]
        while todo:
            for n in graph.get(todo.pop(), ()):
                if n not in seen:
                    seen.add(n)
                    todo.append(n)
        return seen

    assert not sorted(m for m in graph if m in reach(m))
