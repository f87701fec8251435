"""Parameter sweeps on Dask: ``flexbeam sweep`` (grid × models, in parallel, resumable).

A sweep is the cross product of a *grid* (any keys that ``--set`` accepts, each with a list of
values) and a list of *models* (presets or named effect sets), with optional lists of mode counts
and tolerances.  Every combination is one run of :func:`flexbeam.simulate`; the runs execute on a
Dask cluster (``dask.distributed``): a :class:`~dask.distributed.LocalCluster` of ``workers``
processes by default, or any running scheduler given by its address.

Files under the output directory ``DIR``::

    DIR/sweep.json            the sweep as planned and its record (times, counts, workers)
    DIR/results.csv           one row per run (and results.parquet when pyarrow is installed)
    DIR/runs/<id>.csv         the trajectory of each run (<id>.partial.csv for failed/diverged runs)
    DIR/runs/<id>.meta.json   its metadata (flexbeam.io)
    DIR/runs/<id>.json        the run's record: status, counters, metrics; written last, atomically

A run is identified by a hash of everything that determines its result (the scene as TOML, the
effects, mode counts, tolerances, method, backend, the generated module's source hash), so a
sweep restarted with the same command (or an extended grid) runs only the runs without a record.
A run that raises is recorded with ``status = "error"`` and its message; a worker process that
dies has its run rescheduled once by the Dask scheduler (``allowed-failures = 1`` on the local
cluster), and a second death is recorded as ``status = "worker-died"``.

Each worker process keeps the models it has built (one :class:`flexbeam.Model` per effect set,
mode counts and beam) and so loads every compiled kernel once (from numba's disk cache, shared
by all workers), not once per run.

Metrics (columns of results.csv):

* ``peak_deflection`` [m]: max over time and both ends of the bending deflection |u2(±L/2)|;
* ``final_theta`` [rad]: the frame angle at the last sample;
* ``ref_distance`` [m]: max over time and the tracked points (l, m, r and the scene's extra
  points) of the distance to the sweep's reference model at the same grid point (over the time
  both runs reached: ``ref_t``);
* ``ref_theta_error`` [rad]: max |θ − θ_ref| over the same samples.

The Python entry points are :func:`plan` (validate and expand, runs nothing) and
:func:`run_sweep`; :func:`load_sweep_file` reads a TOML sweep file (see docs/sweeps.md).
"""

from __future__ import annotations

# The sweep's modules, one way: spec (description, parsing, sweep files) <- planning <- worker <- client;
# advisorgrid (the advisor over a grid). This module is their public face.
from flexbeam.tools.sweep.spec import (  # noqa: F401
    _AXIAL, _BACKENDS, _float_list, _int_list, _metrics, Axis, INSTALL_HINT, is_sweep_file, load_sweep_file,
    METRICS, ModelChoice, parse_grid, parse_models, parse_reference, preset_path, PRESETS_DIR, Reference,
    require_dask, SweepSpec,
)
from flexbeam.tools.sweep.planning import (  # noqa: F401
    plan, Plan, PlannedRun, RunTask,
)
from flexbeam.tools.sweep.worker import (  # noqa: F401
    run_task,
)
from flexbeam.tools.sweep.client import (  # noqa: F401
    _fmt_value, _read_record, read_results, run_sweep, SweepInterrupted, SweepSummary,
)
from flexbeam.tools.sweep.advisorgrid import (  # noqa: F401
    ADVISOR_COLUMNS, check_advisor,
)

__all__ = ["Axis", "ModelChoice", "Reference", "SweepSpec", "RunTask", "Plan", "SweepSummary",
           "METRICS", "PRESETS_DIR", "parse_grid", "parse_models", "load_sweep_file",
           "preset_path", "plan", "run_sweep", "run_task", "read_results", "require_dask",
           "INSTALL_HINT", "check_advisor"]

# ============================================================================================
# command line (registered in flexbeam.cli)
# ============================================================================================


# -- the public surface of the sweep for its command (flexbeam.cli.sweep) ----------------------------
AXIAL_CHOICES = _AXIAL  #: the values of --axial
BACKEND_CHOICES = _BACKENDS  #: the values of --backend
float_list = _float_list  #: "1e-6,1e-8" -> floats, with the option named in errors
int_list = _int_list  #: "4,8" -> ints
format_value = _fmt_value  #: a grid value as the results table writes it
check_metrics = _metrics  #: a metrics list, validated
read_record = _read_record  #: a run's record (DIR/runs/<id>.json) or None
