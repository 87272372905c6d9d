"""``python -m towfmu.sweep SPEC.json``: the degree of stability against one parameter.

A thin wrapper; the work is in :mod:`towfmu.studies.sweep`.
"""

from __future__ import annotations

import sys

from towfmu.studies.sweep import main

__all__ = ["main"]

if __name__ == "__main__":
    sys.exit(main())
