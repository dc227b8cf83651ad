"""Parameter sweeps, from one core to a Dask cluster: the seed's paper case, or whole-body runs.

Each point is one independent simulation, run by :func:`run_point`, a pure top-level function of a
plain ``dict`` that any :class:`concurrent.futures.Executor` can ship to a worker: the default local
:class:`~concurrent.futures.ProcessPoolExecutor`, or the executor of a ``dask.distributed.Client``.

**Paper mode** (``mode="paper"``, the default) varies the scenario of the seed's paper-mode runs
(units in brackets):

* ``x_r``, ``y_r`` [m]: Pr in the frame of the chassis mass centre Pc (x ahead, y left). The default
  (0.8, -0.5) is where the end effector sits when the arm is at maximum manipulability;
* ``path_angle_deg`` [deg]: direction of the straight end-effector path from the world X axis (the
  platform starts at the origin heading +X);
* ``speed_m_s`` [m/s]: end-effector speed along the path;
* ``kp`` [1/s^2], ``kd`` [1/s]: gains of the linearizing controller.

The end effector starts at Pr, its arm configuration comes from two-link inverse kinematics
(elbow-down branch, theta_2 < 0), and the path is a line through Pr.

**Full mode** (``mode="full"``) runs the whole-body law on a named robot and a named path
(:class:`FullChoices`: robot, path, coordination, limits, limit handling, plant, actuation, odometry,
fixed per sweep) and varies the numbers of :data:`FULL_PARAMETERS`: the path's ``speed_m_s`` [m/s],
the gains ``ee_kp``, ``pr_kp``, ``posture_kp`` [1/s^2] and ``ee_kd``, ``pr_kd``, ``posture_kd``
[1/s], the faults ``payload_kg`` [kg], ``wheel_radius_error`` [1], ``coordinate_noise`` [m, rad],
``rate_noise`` [rad/s] and ``noise_seed``, and ``path_seed`` (online paths). The robot is loaded
once per worker process (:func:`mobman.studies.sweep.full_point.robot_setup`).

Runs that fail (Pr out of the arm's reach, on the wheel axle line, a diverging run, ...) are recorded
as failed rows; they do not stop the sweep.

Output directory:

* ``results.csv``: one row per point, appended as runs finish, rewritten sorted by point index at the
  end. Restarting a sweep on the same directory runs only the points missing from it (points are
  identified by a hash of their parameters, ``point_id``);
* ``config.json``: the sweep configuration;
* ``results.parquet``: a copy of the table, written only when pyarrow is installed;
* ``overview.png`` (paper mode): backward-motion duration of P0 over path angle and Pr location;
  ``distribution.png`` (full mode): the end-effector error against each varied parameter and its
  empirical CDF;
* ``results_unused.csv``: rows found in ``results.csv`` whose points are not in the current
  configuration (kept rather than deleted).

Modules: :mod:`.schema` (parameters, columns, ``point_id``), :mod:`.axes`, :mod:`.choices` and
:mod:`.config` (the configuration), :mod:`.point` and :mod:`.full_point` (one run),
:mod:`.failures` (failed rows), :mod:`.table` (``results.csv``), :mod:`.executors` (process pool,
Dask), :mod:`.runner` (:func:`run_sweep`), :mod:`.stats` (quantiles, sensitivities),
:mod:`.figure` (``overview.png``), :mod:`.distribution` (``distribution.png``) and :mod:`.cli`
(the ``sweep`` command).
"""

from mobman.studies.sweep.choices import FullChoices
from mobman.studies.sweep.cli import add_cli, main
from mobman.studies.sweep.config import SweepConfig
from mobman.studies.sweep.distribution import plot_distribution
from mobman.studies.sweep.executors import dask_executor
from mobman.studies.sweep.figure import plot_overview
from mobman.studies.sweep.full_point import FULL_LOG_EVERY, robot_setup, run_full_point
from mobman.studies.sweep.point import LOG_EVERY, run_point, run_points
from mobman.studies.sweep.runner import SweepResult, run_sweep
from mobman.studies.sweep.schema import (
    COLUMNS,
    DEFAULTS,
    FULL_COLUMNS,
    FULL_DEFAULTS,
    FULL_METRIC_COLUMNS,
    FULL_PARAMETERS,
    METRIC_COLUMNS,
    PARAMETERS,
    RUN_COLUMNS,
    point_id,
)
from mobman.studies.sweep.stats import Quantiles, Sensitivity, quantiles, sensitivity
from mobman.studies.sweep.table import comparable, read_table

__all__ = [
    "COLUMNS",
    "DEFAULTS",
    "FULL_COLUMNS",
    "FULL_DEFAULTS",
    "FULL_LOG_EVERY",
    "FULL_METRIC_COLUMNS",
    "FULL_PARAMETERS",
    "FullChoices",
    "LOG_EVERY",
    "METRIC_COLUMNS",
    "PARAMETERS",
    "Quantiles",
    "RUN_COLUMNS",
    "Sensitivity",
    "SweepConfig",
    "SweepResult",
    "add_cli",
    "comparable",
    "dask_executor",
    "main",
    "plot_distribution",
    "plot_overview",
    "point_id",
    "quantiles",
    "read_table",
    "robot_setup",
    "run_full_point",
    "run_point",
    "run_points",
    "run_sweep",
    "sensitivity",
]
