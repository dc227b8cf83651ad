"""Clearance rows (mobman.control.rows.clearances) against the barrier rows (C1) of the distances they wrap.

TIAGo beside a cylinder, a :class:`DistanceModel` of its own for the provider and another one for the reference:
at random states near the cylinder the provider's bounds are ``barrier_rows(distances.evaluate(q, S nu), S, nu,
options)``: values J_d S u*, the lower bounds of (C1), no upper bound, and the matrix J_d S. Both sides run the same
arithmetic on the same inputs, so they are compared bit for bit (no tolerance). The rows give way last
(``Level.SOFT_LAST``) and the law counts how many bind; the matrix is the one of the last ``bounds`` call.
"""

import numpy as np
import pytest

from mobman.control.clearance import ClearanceOptions, barrier_rows
from mobman.control.constrained import LimitedWholeBodyController
from mobman.control.rows.base import Level, RowState
from mobman.control.rows.clearances import ClearanceRowsProvider
from mobman.control.whole_body import WholeBodyController
from mobman.core.distances.model import DistanceModel
from mobman.core.distances.options import DistanceOptions
from mobman.core.dynamics import ReducedDynamics
from mobman.core.preferred import preferred_configuration
from mobman.description.obstacles import CylinderObstacle
from mobman.errors import InputError

CYLINDER = CylinderObstacle((0.5, 0.05), 0.12, 1.2)
OPTIONS = ClearanceOptions(
    margin_m=0.04, self_margin_m=0.015, influence_m=0.35, arm_influence_m=0.12, barrier_rate=3.0, arm_barrier_rate=15.0
)
DISTANCE_OPTIONS = DistanceOptions(influence_m=0.35, arm_influence_m=0.12, vertex_band_m=0.02)


@pytest.fixture(scope="module")
def setup(tiago):
    dyn = ReducedDynamics(tiago, "full")
    provided = DistanceModel(tiago, [CYLINDER], DISTANCE_OPTIONS)
    reference = DistanceModel(tiago, [CYLINDER], DISTANCE_OPTIONS)
    return dyn, provided, reference


def _states(robot, dyn, rng, n):
    """n states with the platform near the origin facing the cylinder, the arm reaching out at random."""
    for _ in range(n):
        coords = robot.neutral_coordinates(
            x=rng.uniform(-0.05, 0.05), y=rng.uniform(-0.05, 0.05), heading=rng.uniform(-0.5, 0.5),
            arm=rng.uniform(-1.2, 1.2, robot.n_arm),
        )  # fmt: skip
        coords[robot.nu_v_indices[2]] = rng.uniform(0.0, 0.35)  # the torso, within its range
        q = robot.configuration(coords)
        nu = 0.3 * rng.normal(size=robot.n_nu)
        u = rng.normal(size=robot.n_nu)
        big_h = dyn.reduced_inertia(q)
        yield RowState(q, nu, coords, u, dyn.linearizing_torque(q, nu, u), lambda h=big_h: h)


def test_the_rows_are_the_barrier_rows_of_the_distances(tiago, setup, rng):
    dyn, provided, reference = setup
    provider = ClearanceRowsProvider(provided, dyn.S, OPTIONS)
    kinds = set()
    for state in _states(tiago, dyn, rng, 6):
        bounds = provider.bounds(state)
        clearances = reference.evaluate(state.q, dyn.S @ state.nu)
        expected = barrier_rows(clearances, dyn.S, state.nu, OPTIONS)
        kinds |= set(clearances.kinds)
        assert len(expected.lower) > 0
        np.testing.assert_array_equal(provider.matrix(state), expected.matrix)
        np.testing.assert_array_equal(bounds.lower, expected.lower)
        np.testing.assert_array_equal(bounds.values, expected.matrix @ state.u_star)
        assert np.all(bounds.upper == np.inf)
        assert provider.last.names == expected.names
    assert {"footprint", "obstacle", "self"} <= kinds  # every kind of pair was met


def test_the_rows_give_way_last_and_their_binding_is_counted(setup):
    dyn, provided, _ = setup
    provider = ClearanceRowsProvider(provided, dyn.S, OPTIONS)
    assert provider.name == "clearances"
    assert provider.level == Level.SOFT_LAST and provider.counts_binding


def test_the_matrix_is_that_of_the_last_bounds(tiago, setup, rng):
    dyn, provided, reference = setup
    provider = ClearanceRowsProvider(provided, dyn.S, OPTIONS)
    first, second = _states(tiago, dyn, rng, 2)
    with pytest.raises(InputError, match="bounds"):
        provider.matrix(first)
    provider.bounds(first)
    expected_first = barrier_rows(reference.evaluate(first.q, dyn.S @ first.nu), dyn.S, first.nu, OPTIONS)
    np.testing.assert_array_equal(provider.matrix(first), expected_first.matrix)
    provider.bounds(second)
    expected_second = barrier_rows(reference.evaluate(second.q, dyn.S @ second.nu), dyn.S, second.nu, OPTIONS)
    np.testing.assert_array_equal(provider.matrix(second), expected_second.matrix)


def test_the_limited_law_appends_the_provider_of_its_distances(tiago, setup):
    dyn, provided, _ = setup
    pref = preferred_configuration(tiago)
    base = WholeBodyController(dyn, pref.reference_point_m, ee_dims=3, preferred_arm_q=pref.arm_q)
    law = LimitedWholeBodyController(base, None, dt_s=1e-3, distances=provided, clearance=OPTIONS)
    assert [r.name for r in law.rows] == ["efforts", "rates", "positions", "platform", "clearances"]
    provider = law.rows[-1]
    assert isinstance(provider, ClearanceRowsProvider)
    assert provider.distances is provided and provider.options is OPTIONS
