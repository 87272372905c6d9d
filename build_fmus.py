"""Build the four towfmu FMUs into fmus/ (or --out DIR): the same as ``towfmu build``.

    python build_fmus.py [--out DIR] [--force] [--no-loader] [NAME ...]

FMUs whose sources did not change are skipped. Then each bundled scenario
(scenarios/*.json) is written as an SSP package <scenario>.ssp beside the FMUs
(towfmu.ssp), unless the file already holds exactly that package, and as one
FMU <scenario>_pair.fmu (towfmu.ssp.pair_fmu: towfmu's container runtime),
unless that is newer than its inputs. On Linux each FMU's
binary is towfmu's loader (towfmu.fmu.loader) unless --no-loader. The logic is in
towfmu/cli/build.py; this script lets a checkout build without installing.
"""

from __future__ import annotations

import sys


def main(argv: list[str] | None = None) -> int:
    """``towfmu build`` with ``argv`` (default sys.argv[1:]), its messages naming this script."""
    try:
        from towfmu.cli.build import main as build_main
    except ImportError as exc:
        print(f"error: cannot import towfmu ({exc}); install it first: pip install -e .", file=sys.stderr)
        return 2
    return build_main(argv, prog="python build_fmus.py")


if __name__ == "__main__":
    sys.exit(main())
