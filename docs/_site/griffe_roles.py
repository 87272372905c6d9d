"""A griffe extension for the API reference: Sphinx roles in docstrings made links or code.

The docstrings are numpydoc and may use Sphinx's roles (``:func:`load_scenario```,
``:class:`~towfmu.linear.stability.StabilityReport```). MkDocs does not know them; this turns a role
whose target is a public name of ``towfmu`` (or an attribute of one) into a cross-reference to its
entry in the reference, and any other role into inline code, so nothing renders as a raw role and no
link points at an undocumented page.
"""

from __future__ import annotations

import re
import sys
from pathlib import Path
from typing import Any

import griffe

ROOT = Path(__file__).resolve().parents[2]
ROLE = re.compile(r":(?:py:)?(?:func|class|mod|data|attr|meth|obj|exc|const|term|ref):`(~?)([^`<>]+?)`")


def _public() -> dict[str, tuple[str, Any]]:
    """Each public name of towfmu -> (its documented path module.name, the object)."""
    if str(ROOT) not in sys.path:
        sys.path.insert(0, str(ROOT))
    import towfmu

    return {n: (f"{m}.{n}", getattr(towfmu, n)) for n, m in towfmu._EXPORTS.items()}


def link(target: str, tilde: str, public: dict[str, tuple[str, Any]]) -> str:
    """The Markdown for one role's target: a cross-reference if it is documented, else code."""
    parts = target.strip().split(".")
    shown = parts[-1] if tilde else target.strip()
    for i in range(len(parts) - 1, -1, -1):
        if parts[i] in public:
            path, obj = public[parts[i]]
            rest = parts[i + 1 :]
            for attr in rest:  # an attribute of a public name: only if it exists and is public
                if attr.startswith("_") or not hasattr(obj, attr):
                    return f"`{shown}`"
                obj = getattr(obj, attr)
            return f"[`{shown}`][{'.'.join([path, *rest])}]"
    return f"`{shown}`"


class SphinxRoles(griffe.Extension):
    """Rewrite the roles of every docstring when griffe loads its object."""

    def __init__(self) -> None:
        super().__init__()
        self.public = _public()

    def on_instance(self, *, obj: griffe.Object, **kwargs: Any) -> None:
        doc = obj.docstring
        if doc is not None and ":`" in doc.value:
            doc.value = ROLE.sub(lambda m: link(m.group(2), m.group(1), self.public), doc.value)
