"""``python -m towfmu.region SPEC.json`` or ``--tension ... --length ... --tc-range ...``: stability regions.

A thin wrapper; the work is in :mod:`towfmu.studies.region`.
"""

from __future__ import annotations

import sys

from towfmu.studies.region import main

__all__ = ["main"]

if __name__ == "__main__":
    sys.exit(main())
