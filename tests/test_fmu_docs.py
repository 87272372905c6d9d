"""documentation/index.html inside each FMU, and the connection table of docs/interoperability.md.

Both are generated from the one source of each fact (the components' variables,
descriptions.UNIT_DEFINITIONS, system.PAIR_CONNECTIONS); these tests read them back.
"""

from __future__ import annotations

import html
import re
import zipfile
from pathlib import Path

import pytest

from towfmu.fmu.catalog import FMUS, fmu_path
from towfmu.fmu.docs import DOCUMENTATION_MEMBER, connection_table_markdown, documented_connections
from towfmu.system import PAIR_CONNECTIONS

ROOT = Path(__file__).resolve().parents[1]


def _rows(page: str) -> list:
    """The table rows of the page, each a list of unescaped cell texts."""
    return [
        [html.unescape(c) for c in re.findall(r"<td>(.*?)</td>", row)] for row in re.findall(r"<tr>(.*?)</tr>", page)
    ]


@pytest.mark.parametrize("name", list(FMUS))
def test_each_fmu_documents_every_variable_the_host_and_its_connections(fmu_dir, name):
    with zipfile.ZipFile(fmu_path(name, fmu_dir)) as z:
        page = z.read(DOCUMENTATION_MEMBER).decode()
    rows = {r[0]: r for r in _rows(page) if len(r) == 7}
    variables = FMUS[name].component().variables()
    assert set(rows) == {v.name for v in variables}
    for v in variables:
        _, causality, variability, _type, unit, default, meaning = rows[v.name]
        assert (causality, variability, meaning) == (v.causality, v.variability, v.description)
        assert unit == (v.unit if v.type == "Real" else "")
        if v.causality == "parameter":
            assert float(default) == getattr(FMUS[name].component(), v.name)
    assert "<h2>What it models</h2>" in page and "<pre>" in page
    assert "CPython 3.10 or later" in page and "Nothing else is needed" in page
    # the DLL the win64 binary imports (towfmu_export's stable ABI on Linux; PythonFMU's on Windows)
    with zipfile.ZipFile(fmu_path(name, fmu_dir)) as z:
        dll = z.read(f"binaries/win64/{name}.dll")
    assert b"python3.dll" in dll and "python3.dll" in page and not re.search(r"python3\d+\.dll", page)
    # units as declared, not "nondimensional"; the thesis cited by its content
    assert "Every quantity is nondimensional" not in page and "SI" in page
    assert "The scope of this thesis is to study the stability of two ships in close proximity towing" in page
    assert "documentation/licenses/" in page
    mine = documented_connections(name)
    assert mine and all([n, src, dst] in _rows(page) for n, src, dst in mine)


def test_the_interoperability_doc_has_the_13_connections():
    text = (ROOT / "docs" / "interoperability.md").read_text()
    table = connection_table_markdown()
    assert table in text
    assert table.count("\n") == 2 + len(PAIR_CONNECTIONS) == 15


def test_positive_delta_turns_the_leading_ship_to_port_as_its_documentation_says(fmu_dir):
    """The sign convention the page states, on the FMU: delta > 0 alone makes r and psi negative (to
    port: psi and y are positive to starboard), and y follows."""
    from raw_host import OK, RawFmu, Unzipped

    with zipfile.ZipFile(fmu_path("LeadingHull", fmu_dir)) as z:
        page = html.unescape(z.read(DOCUMENTATION_MEMBER).decode())
    assert "A positive rudder angle delta turns the ship to port" in page
    fmu = RawFmu(Unzipped(fmu_path("LeadingHull", fmu_dir)))
    assert fmu.initialize() == OK and fmu.set_real(["delta"], [0.1]) == OK
    for k in range(100):
        assert fmu.step(k * 0.1, 0.1) == OK
    status, (r, psi, y) = fmu.get_real(["r", "psi", "y"])
    assert status == OK and r < 0 and psi < -0.1 and y < 0
    fmu.free()
