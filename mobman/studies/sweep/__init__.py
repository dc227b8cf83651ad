"""Parameter sweeps of the paper case, from one core to a Dask cluster.

A sweep varies the scenario of the seed's paper-mode runs: where the reference
point Pr sits on the platform, in which direction and how fast the end effector
moves, and the gains. Each point is one independent simulation, run by
:func:`run_point`, a pure top-level function of a plain ``dict`` that any
:class:`concurrent.futures.Executor` can ship to a worker: the default local
:class:`~concurrent.futures.ProcessPoolExecutor`, or the executor of a
``dask.distributed.Client``.

Scenario of a point (units in brackets):

* ``x_r``, ``y_r`` [m]: Pr in the frame of the chassis mass centre Pc (x ahead,
  y left). The default (0.8, -0.5) is where the end effector sits when the arm
  is at maximum manipulability;
* ``path_angle_deg`` [deg]: direction of the straight end-effector path from the
  world X axis (the platform starts at the origin heading +X);
* ``speed_m_s`` [m/s]: end-effector speed along the path;
* ``kp`` [1/s^2], ``kd`` [1/s]: gains of the linearizing controller.

The end effector starts at Pr, its arm configuration comes from two-link
inverse kinematics (elbow-down branch, theta_2 < 0), and the path is a line
through Pr. Runs that fail (Pr out of the arm's reach, on the wheel axle line, a
diverging run, ...) are recorded as failed rows; they do not stop the sweep.

Output directory:

* ``results.csv``: one row per point, appended as runs finish, rewritten sorted
  by point index at the end. Restarting a sweep on the same directory runs only
  the points missing from it (points are identified by a hash of their
  parameters, ``point_id``);
* ``config.json``: the sweep configuration;
* ``results.parquet``: a copy of the table, written only when pyarrow is installed;
* ``overview.png``: backward-motion duration of P0 over path angle and Pr location;
* ``results_unused.csv``: rows found in ``results.csv`` whose points are not in
  the current configuration (kept rather than deleted).

Modules: :mod:`.schema` (parameters, columns, ``point_id``), :mod:`.axes` and
:mod:`.config` (the configuration), :mod:`.point` (one run), :mod:`.table`
(``results.csv``), :mod:`.executors` (process pool, Dask), :mod:`.runner`
(:func:`run_sweep`), :mod:`.figure` (``overview.png``) and :mod:`.cli` (the
``sweep`` command).
"""

from mobman.studies.sweep.cli import add_cli, main
from mobman.studies.sweep.config import SweepConfig
from mobman.studies.sweep.executors import dask_executor
from mobman.studies.sweep.figure import plot_overview
from mobman.studies.sweep.point import LOG_EVERY, run_point
from mobman.studies.sweep.runner import SweepResult, run_sweep
from mobman.studies.sweep.schema import COLUMNS, DEFAULTS, METRIC_COLUMNS, PARAMETERS, RUN_COLUMNS, point_id
from mobman.studies.sweep.table import comparable, read_table

__all__ = [
    "COLUMNS",
    "DEFAULTS",
    "LOG_EVERY",
    "METRIC_COLUMNS",
    "PARAMETERS",
    "RUN_COLUMNS",
    "SweepConfig",
    "SweepResult",
    "add_cli",
    "comparable",
    "dask_executor",
    "main",
    "plot_overview",
    "point_id",
    "read_table",
    "run_point",
    "run_sweep",
]
