"""One simulated hour at 1 kHz (slow: run with ``python -m pytest -m slow``)."""

import resource

import numpy as np
import pytest

from mobman.core.paper_coordinates import to_paper
from mobman.description.paper_model import holonomic_combination
from mobman.description.robots import paper_robot
from mobman.studies.interaction import errors_after
from mobman.studies.scenarios import run_named


@pytest.mark.slow
def test_one_hour_online_run_keeps_the_holonomic_combination_and_bounded_memory():
    rss_before_kb = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss
    res = run_named("paper", "online", "full", duration_s=3600.0, log_every=1000, seed=11)
    rss_growth_mb = (resource.getrusage(resource.RUSAGE_SELF).ru_maxrss - rss_before_kb) / 1024
    assert res.completed and len(res) == 3601 and res.t[-1] == pytest.approx(3600.0)
    p = res.info.platform_parameters
    robot = paper_robot()
    combo = np.array([holonomic_combination(p.r / (2 * p.b), to_paper(robot, z)) for z in res["coords"]])
    # 3.6 million RK4 steps: the invariant is kept exactly by each step, so only round-off of the
    # accumulated angles (heading and wheel angles reach ~1e4 rad, eps ~2e-16) can move it
    assert np.abs(combo - combo[0]).max() < 1e-8
    ee_rms, _, _ = errors_after(res, 2.0)
    assert ee_rms < 1e-3
    # the 1 Hz log is ~3601 x 100 floats; nothing else may grow with the 3.6 million steps
    assert rss_growth_mb < 50.0
