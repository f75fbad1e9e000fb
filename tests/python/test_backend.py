# SPDX-License-Identifier: MIT
"""Each compiled module is linked with libtvid objects of its own precision (host_tools/setup.py)."""
import pytest

from tvid.lib.backend import PRECISIONS, backend


@pytest.mark.parametrize("precision,size", [("double", 8), ("float", 4)])
def test_module_linked_with_its_own_precision(precision, size):
    ffi, lib = backend(precision)
    assert ffi.sizeof("tvid_real_t") == size
    assert lib.tvid_real_size() == size          # compiled into libtvid's objects, not the module's


def test_precisions_and_unknown_precision():
    assert PRECISIONS == ("double", "float")
    with pytest.raises(ValueError, match="precision must be"):
        backend("half")
