"""The one compiled part of towfmu's own package: the master's macro-step loop (towfmu/master/_hotloop.c).

Everything else is in pyproject.toml. The extension is optional: where no C compiler is found (or
the compile fails) the install goes on without it and the master runs its Python loop, with the
same numbers (tests/test_hotloop.py). ``pip install -e .`` builds it in place, beside hotloop.py.
"""

import os

from setuptools import Extension, setup

# -ffp-contract=off: no fused multiply-add, so the compiled loop's sums are the Python loop's bit for bit.
FLAGS = ["-ffp-contract=off"] if os.name == "posix" else []

setup(
    ext_modules=[
        Extension("towfmu.master._hotloop", ["towfmu/master/_hotloop.c"], extra_compile_args=FLAGS, optional=True)
    ]
)
