"""The record of one run: :class:`RunInfo`, typed, validated and frozen, and its one JSON format.

A run's record says what was simulated and how: the robot, the mode, Pr, the options, the gains, the full-mode
choices (coordination, limits, plant, backends, actuation, sensing, faults, obstacles), the caller's labels
(:class:`RunLabel`) and, once the run is over, how it ended (:class:`RunOutcome`). The builders of
:mod:`mobman.sim.paper_loop` and :mod:`mobman.sim.full_loop` make it (``Simulation.info``),
:meth:`mobman.sim.runner.Simulation.run` adds the outcome, and the result carries it unchanged
(:attr:`mobman.sim.results.SimulationResult.info`) to the saved log, the figures and the HTML page. Its parts are
held as the objects the run used (:class:`mobman.description.obstacles.World`,
:class:`mobman.control.whole_body.CoordinationGains`, :class:`mobman.sim.options.SimulationOptions`, ...).

:meth:`RunInfo.to_json` writes the ``.json`` beside a saved ``.npz`` and :meth:`RunInfo.from_json` reads it back
as an equal RunInfo; a text that is not JSON, not a run record, or has a missing, unknown or malformed entry is
refused with a :class:`mobman.errors.RecordError` naming the source and the entry. The format (one JSON object,
keys sorted; ``docs/runs.md`` lists every entry) is the one mobman has always written; only the caller's own
entries (:attr:`RunLabel.extra`) sit under one key, ``"extra"``. This package is the only code that reads a run's
record by its keys.
"""

from mobman.sim.record.info import RunInfo, record_for
from mobman.sim.record.parts import Backends, PaperArm, PlatformRecord, RunLabel, RunOutcome
from mobman.sim.record.values import Scalar

__all__ = ["Backends", "PaperArm", "PlatformRecord", "RunInfo", "RunLabel", "RunOutcome", "Scalar", "record_for"]
