# SPDX-License-Identifier: MIT
"""Only here for cffi_modules; all metadata lives in pyproject.toml."""
from setuptools import setup

setup(cffi_modules=[
    "tvid/_build.py:ffi_f64",
    "tvid/_build.py:ffi_f32",
    "tvid/_build.py:ffi_reference",
])
