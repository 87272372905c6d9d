"""The API is typed (issue 23): mypy --strict is clean on the package's public surface (the files
of ``[tool.mypy]`` in pyproject.toml) and on a user's script, and it reports a user's typo."""

from __future__ import annotations

from pathlib import Path

import pytest

try:
    import tomllib
except ModuleNotFoundError:  # Python 3.10
    import tomli as tomllib

ROOT = Path(__file__).resolve().parents[1]


def _mypy(*args: str) -> tuple[str, int]:
    api = pytest.importorskip("mypy.api")
    out, err, status = api.run(
        ["--config-file", str(ROOT / "pyproject.toml"), "--cache-dir", str(ROOT / ".mypy_cache"), *args]
    )
    return out + err, status


def test_py_typed_is_shipped() -> None:
    assert (ROOT / "towfmu" / "py.typed").is_file()
    data = tomllib.loads((ROOT / "pyproject.toml").read_text(encoding="utf-8"))
    assert "py.typed" in data["tool"]["setuptools"]["package-data"]["towfmu"]


def test_mypy_strict_on_the_api_and_a_user_script(tmp_path: Path) -> None:
    surface = tomllib.loads((ROOT / "pyproject.toml").read_text(encoding="utf-8"))["tool"]["mypy"]["files"]
    assert "towfmu/api.py" in surface and "towfmu/__init__.py" in surface
    out, status = _mypy(str(ROOT / "tests" / "typing_example.py"), *(str(ROOT / f) for f in surface))
    assert status == 0, out
    typo = tmp_path / "typo.py"
    typo.write_text(
        "import towfmu\n"
        "lin = towfmu.linearize('unstable', method='analytic')\n"
        "print(lin.jacobiann)\n"
        "reveal_type(towfmu.simulate)\n",
        encoding="utf-8",
    )
    out, status = _mypy(str(typo))
    assert status == 1
    assert '"LinearModel" has no attribute "jacobiann"' in out, out
    assert "def (scenario:" in out and "SimulationResult" in out, out  # not Any
