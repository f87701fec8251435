"""Test configuration.

Tests that name no backend run on the NumPy backend (FLEXBEAM_BACKEND=numpy: backend 'auto'
resolves to it). The tests of the compiled backend ask for the C backend explicitly (backend="c",
`COMPILED`), skipped with `requires_cc` where no C compiler is found: a model's C library builds
far faster than numba compiles it on a cold cache. numba is an optional backend: its own tests (tests/test_fast.py, the numba parameters of the compiled-backend tests)
are marked `slow`.
"""

import os
import sys
from pathlib import Path

os.environ.setdefault("FLEXBEAM_BACKEND", "numpy")
# The tests run on two workers (-n 2) on two cores: a multithreaded BLAS in each worker oversubscribes
# the cores (the small dense products of the modal matrices then ran up to 100x slower, measured in
# tests/test_structure_modes.py). Set before NumPy is first imported by a test module.
for _var in ("OPENBLAS_NUM_THREADS", "OMP_NUM_THREADS", "MKL_NUM_THREADS"):
    os.environ.setdefault(_var, "1")
sys.path.insert(0, str(Path(__file__).resolve().parent))

import pytest  # noqa: E402

from flexbeam.runtime import cbackend  # noqa: E402

#: the compiled backend of the tests (tests import it: ``from conftest import COMPILED, requires_cc``)
COMPILED = "c"
HAVE_CC = cbackend.find_compiler() is not None
#: skip a test of the compiled backend where no C compiler is found ($CC, cc, gcc or clang)
requires_cc = pytest.mark.skipif(not HAVE_CC, reason="no C compiler found ($CC, cc, gcc or clang): "
                                                     "the C backend is off")


def numba_param(*values):
    """A parametrize entry of the (optional) numba backend: marked slow (numba's compile of a model on a
    cold cache) and skipped without numba."""
    return pytest.param(*values, marks=[pytest.mark.slow, pytest.mark.skipif(
        not _have_numba(), reason="numba is not installed (optional backend)")])


def c_param(*values):
    """A parametrize entry of the C backend (skipped without a C compiler)."""
    return pytest.param(*values, marks=requires_cc)


def _have_numba() -> bool:
    import importlib.util

    return importlib.util.find_spec("numba") is not None
