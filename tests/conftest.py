"""Test configuration.

The default test run uses the NumPy backend (FLEXBEAM_BACKEND=numpy) so that it does not pay
numba's compile time for every model; the tests of the compiled backend ask for it explicitly.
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
