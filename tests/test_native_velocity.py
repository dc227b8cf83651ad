"""The compiled limited velocity law (NativeLimitedVelocityLaw) against LimitedVelocityLaw, call by call and run by run.

Tolerances (relative to max(1, largest entry)). The free law (nu* = Phi^# (w - Phi nu_0) + nu_0, its twist and the
output velocities): 1e-9, the whole-body twin's (Eigen's symmetric eigensolver in the decoupling solve where Python
calls LAPACK: rounding only; measured <= 4.4e-14). When the QP is solved: 5e-8, CompiledQp's: the same DAQP on a
Hessian whose task weights span 1e6 (LimitOptions) and rows that agree to rounding, so the solution may move by
about eps cond(KKT) ~ 1e-8 (measured <= 3.6e-10 here; CompiledQp's torque-level QP showed 1.4e-8). The relaxation's
end-effector and Pr fields are norms of Phi delta, so they share the bound; the state left behind (the arm_leads
integral, the twist rows' last command) is the reference's, to 1e-12 and the command's bound. A whole 2 s run
through the velocity interface: 1e-8 on the logged states, commands and torques (measured <= 3.4e-11: rounding
accumulates over 2000 periods of the exact plant and the drives' servo).

In CI (``MOBMAN_REQUIRE_NATIVE=1``) a missing build fails these tests instead of skipping them.
"""

from __future__ import annotations

import os

import numpy as np
import pytest

import mobman
from mobman.backends.native import NativeModel, library
from mobman.backends.native.laws import compiled_law
from mobman.backends.native.velocity_law import NativeLimitedVelocityLaw
from mobman.control.rows.base import RowState
from mobman.control.velocity import VelocityCoordinationLaw
from mobman.control.velocity_qp import LimitedVelocityLaw
from mobman.core.dynamics import ReducedDynamics
from mobman.description.base_profile import tiago_base_profile
from mobman.description.limits import urdf_limits
from mobman.errors import BuildError
from mobman.paths import PathSample
from mobman.sim.actuation import ActuationOptions
from mobman.studies.scenarios import named_spec, whole_body_setup
from tests.conftest import GivenRows

FREE_RTOL = 1e-9
QP_RTOL = 5e-8
RUN_RTOL = 1e-8


@pytest.fixture(scope="module", autouse=True)
def _library():
    try:
        library.load(build_if_missing=os.environ.get("MOBMAN_REQUIRE_NATIVE") == "1")
    except BuildError as exc:
        if os.environ.get("MOBMAN_REQUIRE_NATIVE") == "1":
            raise
        pytest.skip(f"native kernels not available: {exc}")


@pytest.fixture(scope="module")
def setup():
    return whole_body_setup("tiago")


def _pair(setup, coordination, profile, **kwargs):
    """(reference, twin) of the same limited velocity law on TIAGo (URDF limits, 10 ms period)."""
    dyn = ReducedDynamics(setup.robot, "full")

    def make():
        free = VelocityCoordinationLaw(dyn, setup.preferred.reference_point_m, ee_dims=3, dt_s=0.01,
                                       preferred_arm_q=setup.preferred.arm_q, coordination=coordination)  # fmt: skip
        return LimitedVelocityLaw(free, urdf_limits(setup.robot), profile=profile, **kwargs)

    reference, twin = make(), compiled_law(make(), "native")
    assert isinstance(twin, NativeLimitedVelocityLaw)
    return reference, twin


def _close(got, expected, rtol, what):
    expected = np.asarray(expected, dtype=float)
    scale = max(1.0, float(np.abs(expected).max())) if expected.size else 1.0
    err = float(np.abs(np.asarray(got) - expected).max()) / scale if expected.size else 0.0
    assert err <= rtol, f"{what}: {err:.3g} > {rtol:g}"
    return err


def _state(setup, rng, lower, upper, near):
    """Coordinates with every limited joint inside its limits: near the preferred posture (``near``) or anywhere."""
    robot = setup.robot
    coords = robot.neutral_coordinates(arm=setup.preferred.arm_q)
    coords[:3] = rng.uniform(-2.0, 2.0, 3)
    arm = np.asarray(robot.arm_v_indices)
    inside = np.isfinite(lower[2:]) & np.isfinite(upper[2:])
    if near:
        coords[arm] += 0.02 * rng.normal(size=robot.n_arm)
    else:
        coords[arm[inside]] = (lower[2:] + rng.uniform(0.0, 1.0, robot.n_arm) * (upper[2:] - lower[2:]))[inside]
        coords[arm[~inside]] = rng.uniform(-np.pi, np.pi, int((~inside).sum()))
    coords[arm] = np.clip(coords[arm], lower[2:], upper[2:])
    return coords


@pytest.mark.parametrize("coordination", ["seed", "arm_leads"])
@pytest.mark.parametrize("with_profile", [False, True])
def test_the_compiled_velocity_law_matches_python(setup, coordination, with_profile, rng):
    """At random TIAGo states, targets, integrals and last twist commands: the same decision (nu* sent or the QP
    solved), the same command, twist, output velocities and relaxation, and the same state left behind (module
    docstring's tolerances). Half the states are chosen for the free law to meet every row."""
    robot = setup.robot
    reference, twin = _pair(setup, coordination, tiago_base_profile() if with_profile else None)
    dyn = reference.law.dynamics
    _, _, lower, upper = urdf_limits(robot).joints.arrays()
    seen = {"free": 0, "qp": 0}
    worst = {"free": 0.0, "qp": 0.0}
    for k in range(40):
        easy = k % 2 == 0
        coords = _state(setup, rng, lower, upper, easy)
        q, nu = robot.configuration(coords), rng.normal(size=robot.n_nu) * (0.02 if easy else 0.5)
        ee = reference.law.outputs.evaluate(q, dyn.S @ nu)
        scale = 1e-3 if easy else 0.3
        target = PathSample(ee.y[:3] + scale * rng.normal(size=3), scale * rng.normal(size=3), np.zeros(3))
        z = rng.normal(size=2) * (1e-3 if easy else 0.1)
        previous = reference.law.command(q, nu, target, coords, z).twist if easy else rng.normal(size=2) * 0.3
        for law in (reference, twin.reference):
            law.law.pr_integral = z.copy()
            if law.twist is not None:
                law.twist.accept(previous)
        a, b = reference.compute(q, nu, target, coords), twin.compute(q, nu, target, coords)
        kind = "qp" if a.relaxation.limited else "free"
        assert b.relaxation.limited == a.relaxation.limited, k
        rtol = QP_RTOL if a.relaxation.limited else FREE_RTOL
        err = max(_close(b.nu_cmd, a.nu_cmd, rtol, "nu_cmd"), _close(b.twist, a.twist, rtol, "twist"))
        _close(b.output_velocity, a.output_velocity, FREE_RTOL, "output velocity")
        for field in ("y", "y_dot", "jacobian", "phi", "phi_dot_nu"):
            _close(getattr(b.outputs, field), getattr(a.outputs, field), 1e-11, field)
        assert b.sigma_min == pytest.approx(a.sigma_min, rel=1e-9) and b.damped == a.damped and b.scale == a.scale
        for field in ("end_effector_m_s2", "reference_point_m_s2", "soft_violation"):
            assert getattr(b.relaxation, field) == pytest.approx(getattr(a.relaxation, field), rel=rtol, abs=rtol)
        assert b.relaxation.clearance_rows == a.relaxation.clearance_rows == 0 and b.relaxation.detour_m == 0.0
        _close(twin.reference.law.pr_integral, reference.law.pr_integral, 1e-12, "integral")
        if reference.twist is not None:
            _close(twin.reference.twist.previous, reference.twist.previous, rtol, "last twist")
        seen[kind] += 1
        worst[kind] = max(worst[kind], err)
    assert min(seen.values()) >= 5, seen


def test_the_compiled_velocity_law_round_obstacles_matches_python(setup, rng):
    """With a cylinder and a turned box near Pr's target and the self pairs: Pr's detour and the command-clearance
    rows (on the compiled distances, as a run builds them) give the same |delta|, the same decision and the same
    command (the QP's tolerance); the binding count may differ by one where DAQP leaves a row at its bound."""
    import pinocchio as pin

    from mobman.backends.native.distances import distance_model
    from mobman.core.distances.options import DistanceOptions
    from mobman.description.obstacles import BoxObstacle, CylinderObstacle

    robot = setup.robot
    _, _, lower, upper = urdf_limits(robot).joints.arrays()
    seen = {"moved": 0, "binding": 0}
    for _ in range(16):
        coords = _state(setup, rng, lower, upper, True)
        q, nu = robot.configuration(coords), rng.normal(size=robot.n_nu) * 0.1
        data = robot.model.createData()
        pin.framesForwardKinematics(robot.model, data, q)
        xy = data.oMf[robot.end_effector_frame_id].translation[:2]
        world = (
            CylinderObstacle(tuple(xy + rng.uniform(-0.6, 0.6, 2)), 0.1, 0.4),
            BoxObstacle(tuple(xy + rng.uniform(-0.4, 0.4, 2)), (0.5, 0.3), 0.3, yaw_rad=rng.uniform(-3, 3)),
        )
        distances = {b: distance_model(robot, world, DistanceOptions(), b) for b in ("python", "native")}
        laws = {}
        for backend, dist in distances.items():
            dyn = ReducedDynamics(robot, "full")
            free = VelocityCoordinationLaw(dyn, setup.preferred.reference_point_m, ee_dims=3, dt_s=0.01,
                                           preferred_arm_q=setup.preferred.arm_q)  # fmt: skip
            law = LimitedVelocityLaw(free, urdf_limits(robot), profile=tiago_base_profile(), distances=dist,
                                     clearance_lag_s=0.1)  # fmt: skip
            laws[backend] = compiled_law(law, backend)
        assert isinstance(laws["native"], NativeLimitedVelocityLaw)
        assert laws["native"]._detour is not None and laws["native"]._clearances is not None
        ee = laws["python"].law.outputs.evaluate(q, laws["python"].law.dynamics.S @ nu)
        target = PathSample(ee.y[:3] + 0.05 * rng.normal(size=3), 0.1 * rng.normal(size=3), np.zeros(3))
        a, b = (laws[x].compute(q, nu, target, coords) for x in ("python", "native"))
        assert b.relaxation.limited == a.relaxation.limited
        assert b.relaxation.detour_m == pytest.approx(a.relaxation.detour_m, rel=1e-12, abs=1e-15)
        assert abs(b.relaxation.clearance_rows - a.relaxation.clearance_rows) <= 1
        _close(b.nu_cmd, a.nu_cmd, QP_RTOL, "nu_cmd")
        seen["moved"] += a.relaxation.detour_m > 0.0
        seen["binding"] += a.relaxation.clearance_rows > 0
    assert seen["moved"] >= 4 and seen["binding"] >= 1, seen


def test_compiled_law_takes_only_the_rows_it_knows(setup):
    """A limited velocity law with rows of its own runs in Python; so does every law with backend "python"."""
    robot = setup.robot
    dyn = ReducedDynamics(robot, "full")
    free = VelocityCoordinationLaw(dyn, setup.preferred.reference_point_m, ee_dims=3,
                                   preferred_arm_q=setup.preferred.arm_q)  # fmt: skip
    extra = LimitedVelocityLaw(free, urdf_limits(robot), extra_rows=(GivenRows(None),))
    assert compiled_law(extra, "native") is extra
    plain = LimitedVelocityLaw(free, urdf_limits(robot))
    assert compiled_law(plain, "python") is plain
    twin = NativeLimitedVelocityLaw(plain, NativeModel(robot, dyn.S))
    assert twin.interface == "velocity" and twin.rows is plain.rows  # the reference's attributes


def test_the_twin_resets_the_references_state(setup, rng):
    reference, twin = _pair(setup, "arm_leads", tiago_base_profile())
    twin.reference.law.pr_integral = np.ones(2)
    twin.reference.twist.accept(np.array([0.3, 0.1]))
    twin.reset()
    assert twin.reference.law.pr_integral.tolist() == [0.0, 0.0] and twin.reference.twist.previous == (0.0, 0.0)


@pytest.mark.parametrize(("coordination", "speed_m_s"), [("seed", 0.3), ("arm_leads", 1.0)])
def test_a_velocity_run_matches_python(coordination, speed_m_s):
    """TIAGo's figure-eight through its velocity interface with its base profile, 2 s at 1 kHz (at 1 m/s the QP is
    solved at every period, at 0.3 m/s in the first 0.19 s): the compiled law and plant give the Python run's log to
    1e-8 relative (module docstring), and the record names who computed the law."""
    results = {}
    for backend in ("python", "native"):
        spec = named_spec("tiago", "figure8", duration_s=2.0, speed_m_s=speed_m_s, backend=backend,
                          coordination=coordination,
                          actuation=ActuationOptions(mode="velocity", base_profile=tiago_base_profile()))  # fmt: skip
        results[backend] = mobman.simulate(spec)
        assert results[backend].info.backends.law == backend
    a, b = results["python"], results["native"]
    for key in ("coords", "nu", "nu_cmd", "tau", "y"):
        _close(b[key], a[key], RUN_RTOL, key)
    assert np.array_equal(a["limited"], b["limited"]) and np.mean(a["limited"]) > 0.05  # 0.093 at 0.3 m/s
    assert np.array_equal(a["base_limited"], b["base_limited"])


def test_the_command_clearance_rows_are_those_the_bounds_use(setup):
    """CommandClearanceRows.rows (what the twin passes to the kernels) are the rows bounds() gives at (q, nu)."""
    robot = setup.robot
    from mobman.backends.native.distances import distance_model
    from mobman.control.clearance import ClearanceOptions
    from mobman.control.rows.command_clearances import CommandClearanceRows
    from mobman.core.distances.options import DistanceOptions

    dyn = ReducedDynamics(robot, "full")
    rows = CommandClearanceRows(distance_model(robot, (), DistanceOptions(), "python"), dyn.S, ClearanceOptions())
    coords = robot.neutral_coordinates(arm=setup.preferred.arm_q)
    q, nu = robot.configuration(coords), np.zeros(robot.n_nu)
    matrix, lower = rows.rows(q, nu)
    bounds = rows.bounds(RowState(q, nu, coords, np.ones(robot.n_nu), np.zeros(robot.n_nu), None))
    assert np.array_equal(bounds.lower, lower) and np.array_equal(bounds.values, matrix @ np.ones(robot.n_nu))
