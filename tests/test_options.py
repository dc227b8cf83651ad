import dataclasses
import math
import re
from types import SimpleNamespace

import numpy as np
import pytest

from mobman.control.gains import Gains
from mobman.control.whole_body import CoordinationGains
from mobman.errors import SimulationError
from mobman.sim.options import RATE_MARGIN, SimulationOptions, add_rate_hint, gain_pairs, min_stable_rate_hz


def _held_error_norm(kp: float, kd: float, rate_hz: float, periods: int = 1000) -> float:
    """|(e, e')| after ``periods`` control periods of e'' = u, u = -kp e - kd e' held over each period."""
    t, e, de = 1.0 / rate_hz, 1.0, 0.0
    for _ in range(periods):
        u = -kp * e - kd * de
        e, de = e + t * de + 0.5 * t * t * u, de + t * u
    return math.hypot(e, de)


def test_the_bound_is_the_closed_form_for_scalar_gains(rng):
    for kp, kd in [(100.0, 20.0), (4.0, 4.0), (1.0, 20.0), (400.0, 5.0), *rng.uniform(0.1, 200.0, (20, 2))]:
        assert min_stable_rate_hz(kp, kd) == pytest.approx(max(kd / 2.0, kp / (2.0 * kd)), rel=1e-8)


@pytest.mark.parametrize(("kp", "kd"), [(100.0, 20.0), (4.0, 4.0), (400.0, 5.0)])
def test_the_bound_separates_growing_from_decaying_held_dynamics(kp, kd):
    bound = min_stable_rate_hz(kp, kd)
    assert _held_error_norm(kp, kd, 0.9 * bound) > 1e3
    assert _held_error_norm(kp, kd, 1.1 * bound) < 1.0
    assert _held_error_norm(kp, kd, RATE_MARGIN * bound) < _held_error_norm(kp, kd, 1.1 * bound)


def test_per_output_and_matrix_gains_and_the_edge_cases():
    per_output = min_stable_rate_hz([100.0, 50.0], [20.0, 14.0])
    assert per_output == pytest.approx(max(min_stable_rate_hz(100.0, 20.0), min_stable_rate_hz(50.0, 14.0)))
    rotation = np.array([[0.8, -0.6], [0.6, 0.8]])
    kp = rotation @ np.diag([100.0, 30.0]) @ rotation.T
    assert min_stable_rate_hz(kp, 20.0) == pytest.approx(min_stable_rate_hz([100.0, 30.0], 20.0), rel=1e-8)
    assert min_stable_rate_hz(100.0, 0.0) == math.inf  # undamped: held inputs make it grow at any rate
    assert min_stable_rate_hz(-1.0, 4.0) == math.inf
    assert min_stable_rate_hz(0.0, 0.0) == 0.0
    assert min_stable_rate_hz(0.0, 4.0) == pytest.approx(2.0, rel=1e-8)


def test_gain_pairs_read_both_kinds_of_gains():
    full = CoordinationGains(Gains(100.0, 20.0), Gains(4, 4), posture_kp=1.0, posture_kd=2.0)
    assert gain_pairs(full) == {"end_effector": (100.0, 20.0), "reference_point": (4, 4), "posture": (1.0, 2.0)}
    assert gain_pairs(Gains(4.0, 3.0)) == {"": (4.0, 3.0)}


def _failed(record, rate_hz: float, gains) -> SimulationError:
    info = dataclasses.replace(record, options=SimulationOptions(control_rate_hz=rate_hz), gains=gains)
    return SimulationError("the simulation diverged", time_s=1.0, partial_result=SimpleNamespace(info=info))


def test_the_hint_names_the_demanding_gains_and_a_rate_above_their_bound(paper_record, full_record):
    gains = CoordinationGains(Gains(100.0, 20.0), Gains(4.0, 4.0))
    error = _failed(full_record, 7.0, gains)
    add_rate_hint(error)
    suggested = math.ceil(RATE_MARGIN * min_stable_rate_hz(100.0, 20.0) - 1e-6)
    assert f"try control_rate_hz={suggested} or higher" in str(error)
    assert "end-effector gains (Kp = 100, Kd = 20) are stable only above 10 Hz" in str(error)
    assert f"try --rate {suggested} or higher" in error.spelled({"control_rate_hz": "--rate"})
    undamped = Gains(1.0, ((0.0, 0.0), (0.0, 0.0)))  # no rate makes it stable: no hint to give
    for quiet in (_failed(full_record, float(suggested), gains), _failed(paper_record, 7.0, undamped)):
        add_rate_hint(quiet)
        assert str(quiet) == "the simulation diverged"
    no_log = SimulationError("stopped", time_s=0.0)
    add_rate_hint(no_log)
    assert str(no_log) == "stopped"


def test_a_run_at_the_suggested_rate_runs():
    from mobman.studies.scenarios import run_named

    with pytest.raises(SimulationError, match="diverged") as info:
        run_named("paper", "circle", "full", duration_s=3.0, control_rate_hz=7.0)
    found = re.search(r"try control_rate_hz=(\d+) or higher", str(info.value))
    assert found, str(info.value)
    res = run_named("paper", "circle", "full", duration_s=3.0, control_rate_hz=float(found.group(1)))
    assert res.completed and np.all(np.isfinite(res["q"]))
