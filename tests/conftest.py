"""Test configuration.

The default test run uses the NumPy backend (FLEXBEAM_BACKEND=numpy) so that it does not pay
numba's compile time for every model; the tests of the compiled backend ask for it explicitly.
"""

import os
import sys
from pathlib import Path

os.environ.setdefault("FLEXBEAM_BACKEND", "numpy")
sys.path.insert(0, str(Path(__file__).resolve().parent))
