import numpy as np
import pytest

from mobman.errors import InputError
from mobman.paths import (
    SHAPE_PERIOD_S,
    CirclePath,
    FigureEightPath,
    LinePath,
    OnlinePath,
    SplinePath,
    StepPath,
    WigglePath,
    checked_sample,
)
from mobman.sim.options import SimulationOptions

H = 1e-5  # central differences: truncation ~1e-10 for these smooth paths, round-off ~1e-11

PATHS = [
    LinePath((1.0, -0.5), 0.7, 0.4),
    CirclePath((1.1, -0.5), 0.8, 0.4),
    CirclePath((1.0, 0.0, 0.7), 0.5, 0.3, 0.3, clockwise=True),
    FigureEightPath((1.0, -0.5), 1.0, 12.0),
    SplinePath([0.0, 2.0, 5.0], [[0.0, 0.0], [1.0, 1.0], [2.0, 0.0]]),
    OnlinePath((1.1, -0.5), 0.3, 1.0, seed=3),
    OnlinePath((1.1, -0.5, 0.8), 0.3, 1.0, seed=4),
]


@pytest.mark.parametrize("path", PATHS, ids=lambda p: type(p).__name__)
def test_velocity_and_acceleration_are_the_derivatives_of_position(path):
    for t in (0.7, 1.3, 3.7, 4.4):
        s, sp, sm = path.sample(t), path.sample(t + H), path.sample(t - H)
        np.testing.assert_allclose((sp.position - sm.position) / (2 * H), s.velocity, atol=1e-8)
        np.testing.assert_allclose((sp.velocity - sm.velocity) / (2 * H), s.acceleration, atol=1e-8)


@pytest.mark.parametrize("path", PATHS, ids=lambda p: type(p).__name__)
def test_paths_start_where_they_are_told(path):
    start = path.waypoints_m[0] if isinstance(path, SplinePath) else np.asarray(path.start_m)
    np.testing.assert_allclose(path.sample(0.0).position, start, atol=1e-12)


def test_circle_keeps_its_radius_and_speed():
    c = CirclePath((1.0, 0.0), 0.8, 0.4, start_heading_rad=0.3)
    centre = np.array([1.0, 0.0]) + 0.8 * np.array([-np.sin(0.3), np.cos(0.3)])
    for t in np.linspace(0, 20, 7):
        s = c.sample(t)
        assert np.linalg.norm(s.position - centre) == pytest.approx(0.8, abs=1e-12)
        assert np.linalg.norm(s.velocity) == pytest.approx(0.4, abs=1e-12)


def test_online_path_is_reproducible_from_its_seed_and_differs_between_seeds():
    a, b, c = OnlinePath((0, 0), seed=7), OnlinePath((0, 0), seed=7), OnlinePath((0, 0), seed=8)
    assert np.array_equal(a.sample(3.3).position, b.sample(3.3).position)
    assert not np.allclose(a.sample(3.3).position, c.sample(3.3).position)


def test_spline_rests_at_its_ends_and_holds_outside():
    s = SplinePath([1.0, 3.0], [[0.0, 0.0], [1.0, 2.0]])
    assert np.allclose(s.sample(1.0).velocity, 0) and np.allclose(s.sample(3.0).velocity, 0)
    np.testing.assert_allclose(s.sample(10.0).position, [1.0, 2.0])
    np.testing.assert_allclose(s.sample(0.0).position, [0.0, 0.0])


@pytest.mark.parametrize(
    "make",
    [
        lambda: LinePath((0.0, 0.0), 0.0, 0.0),
        lambda: LinePath((0.0, float("nan")), 0.0, 1.0),
        lambda: CirclePath((0.0, 0.0), -1.0, 1.0),
        lambda: CirclePath((0.0,), 1.0, 1.0),
        lambda: FigureEightPath((0.0, 0.0), 1.0, 0.0),
        lambda: SplinePath([0.0, 0.0], [[0, 0], [1, 1]]),
        lambda: SplinePath([0.0, 1.0], [[0, 0]]),
        lambda: OnlinePath((0.0, 0.0), speed_m_s=float("inf")),
    ],
)
def test_bad_path_parameters_are_refused(make):
    with pytest.raises(InputError):
        make()


def test_checked_sample_refuses_a_path_of_the_wrong_dimension():
    with pytest.raises(InputError, match=r"shape \(3,\)"):
        checked_sample(LinePath((0.0, 0.0), 0.0, 1.0), 0.0, 3)


def test_wiggle_adds_a_sinusoid_whose_derivatives_are_exact():
    base = LinePath((0.0, 0.0), 0.0, 0.3)
    path = WigglePath(base, 0.1, 1.0, direction=(0.0, 2.0))
    h = 1e-5
    for t in (0.1, 0.37, 1.2):
        s, b = path.sample(t), base.sample(t)
        np.testing.assert_allclose(s.position - b.position, [0.0, 0.1 * np.sin(2 * np.pi * t)], atol=1e-15)
        fd_v = (path.sample(t + h).position - path.sample(t - h).position) / (2 * h)
        fd_a = (path.sample(t + h).velocity - path.sample(t - h).velocity) / (2 * h)
        np.testing.assert_allclose(s.velocity, fd_v, atol=1e-8)
        np.testing.assert_allclose(s.acceleration, fd_a, atol=1e-7)
    with pytest.raises(InputError, match="direction"):
        WigglePath(base, 0.1, 1.0, direction=(0.0, 0.0))
    with pytest.raises(InputError, match="frequency"):
        WigglePath(base, 0.1, 0.0)


def test_step_jumps_the_position_only_and_refuses_a_wrong_offset():
    base = LinePath((1.0, 2.0), 0.0, 0.3)
    path = StepPath(base, (0.2, 0.0), 1.0)
    before, after = path.sample(0.999), path.sample(1.0)
    np.testing.assert_allclose(before.position, base.sample(0.999).position)
    np.testing.assert_allclose(after.position, base.sample(1.0).position + [0.2, 0.0])
    np.testing.assert_allclose(after.velocity, base.sample(1.0).velocity)
    with pytest.raises(InputError, match="offset_m has 3 entries"):
        StepPath(base, (0.2, 0.0, 0.0), 0.0).sample(0.5)
    with pytest.raises(InputError, match="time_s"):
        StepPath(base, (0.2, 0.0), -1.0)


@pytest.mark.parametrize(("speed", "period"), [(0.3, SHAPE_PERIOD_S), (1.0, SHAPE_PERIOD_S), (1.0, 7.0)])
def test_figure_eight_at_speed_traces_the_whole_eight_in_its_period_at_the_old_defaults_speeds(speed, period):
    """The eight closes at ``period``, spans +-A along its long axis, and moves at the speeds of the former default
    ``FigureEightPath(start, 1.0, 4 pi / speed)`` at the same phase (its speed in m/s is unchanged)."""
    start = (1.0, -0.5)
    path = FigureEightPath.at_speed(start, speed, period)
    t = np.linspace(0.0, period, 4001)
    pts = np.array([path.sample(x).position for x in t])
    speeds = np.array([np.linalg.norm(path.sample(x).velocity) for x in t])
    np.testing.assert_allclose(pts[-1], start, atol=1e-12)
    half_width = speed * period / (4 * np.pi)
    assert pts[:, 1].max() - start[1] == pytest.approx(half_width, rel=1e-6)  # long axis along +Y
    assert start[1] - pts[:, 1].min() == pytest.approx(half_width, rel=1e-6)
    old = FigureEightPath(start, 1.0, 4 * np.pi / speed)
    old_speeds = [np.linalg.norm(old.sample(x * old.period_s / period).velocity) for x in t]
    np.testing.assert_allclose(speeds, old_speeds, rtol=1e-9)
    # the docstring's numbers: fastest speed / sqrt(2) at the crossing, mean over the eight from its length
    assert speeds.max() == pytest.approx(speed / np.sqrt(2), rel=1e-9) and speeds.argmax() == 0
    length = np.sum(np.linalg.norm(np.diff(pts, axis=0), axis=1))
    assert length / period / speed == pytest.approx(0.49, abs=0.005)
    assert speeds.min() / speed == pytest.approx(0.33, abs=0.005)


def test_default_shapes_take_the_default_duration_of_a_run():
    assert SimulationOptions().duration_s == SHAPE_PERIOD_S
    with pytest.raises(InputError, match="speed_m_s"):
        FigureEightPath.at_speed((0.0, 0.0), 0.0)
