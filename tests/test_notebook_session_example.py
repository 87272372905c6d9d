"""examples/notebook_session.py (issue 23's closing figures) runs and shows what it says."""

from __future__ import annotations

import importlib.util
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]


def test_notebook_session(tmp_path: Path, fmu_dir: Path, capsys: pytest.CaptureFixture[str]) -> None:
    pytest.importorskip("control")
    pytest.importorskip("pandas")
    spec = importlib.util.spec_from_file_location("notebook_session", ROOT / "examples" / "notebook_session.py")
    assert spec is not None and spec.loader is not None
    mod = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(mod)
    figures = mod.main(tmp_path)
    assert figures["form_error"] <= 1e-12 and figures["cosim_error"] < 1e-9
    assert figures["longest_repr"] < 500
    html = (tmp_path / "results.html").read_text(encoding="utf-8")
    assert html.count("<table") == 10
    out = capsys.readouterr().out
    assert "python-control round trip" in out and "SimulationResult(" in out and "[5 rows x 11 columns]" in out
