"""``python -m flexbeam.bench``: what accuracy costs in time (issue 5).

Sections (each writes raw data into ``bench/data/``; the report ``bench/REPORT.md`` and the
figures ``bench/figures/*.png`` are written at the end, every file atomically):

* work-precision (:mod:`.workprecision`): end-point error vs CPU time per model, n_b, n_a, rtol;
* per-call costs (:mod:`.percall`): the generated functions, NumPy and (when installed) numba;
* derivation cost (:mod:`.derivation`): ``python -m derive`` in a subprocess, OPS counts;
* baselines and targets (:mod:`.baselines`): (a) the naive SymPy route (:mod:`.naive_sympy`,
  in a child process with a timeout), (b) a hand-written NumPy + solve_ivp implementation,
  (c) Radau with a finite-difference Jacobian; the target table.

"Ours" is flexbeam on the runtime's default compiled backend, C (``Config.backend``; the tiny smoke
test runs on NumPy). ``--quick`` is the CI-sized subset (shortened horizons, a few minutes), ``--full`` the whole grid.
The runtime never imports this package; only the child process of baseline (a) imports SymPy.
"""

from flexbeam.bench.common import config  # noqa: F401
