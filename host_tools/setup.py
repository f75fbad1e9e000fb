# SPDX-License-Identifier: MIT
"""Only here for cffi_modules; all metadata lives in pyproject.toml."""
import os

from setuptools import setup
from setuptools.command.build_ext import build_ext


class BuildExtOwnObjects(build_ext):
    """Compile each extension's objects into a directory of its own.

    The double and the float module compile the same libtvid sources, named relative to this
    file (../libtvid/src/*.c), and distutils keeps the ``..``: both modules' objects would land
    on the same paths beside build_temp, so two builds at once in one tree linked double
    objects into the float module (seen: free() aborts in ``Pipeline(..., "float")``). Two
    levels down, ``..`` stays inside the extension's own directory."""

    def build_extension(self, ext):
        shared = self.build_temp
        self.build_temp = os.path.join(shared, ext.name, "obj")
        try:
            super().build_extension(ext)
        finally:
            self.build_temp = shared


setup(cffi_modules=[
    "tvid/lib/_build.py:ffi_f64",
    "tvid/lib/_build.py:ffi_f32",
    "tvid/sim/_build.py:ffi",
], cmdclass={"build_ext": BuildExtOwnObjects})
