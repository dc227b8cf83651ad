"""The compiled limited velocity law (NativeLimitedVelocityLaw) against LimitedVelocityLaw, call by call and run by run.

Tolerances (relative to max(1, largest entry)). The free law (nu* = Phi^# (w - Phi nu_0) + nu_0, its twist and the
output velocities): 1e-9, the whole-body twin's (Eigen's symmetric eigensolver in the decoupling solve where Python
calls LAPACK: rounding only; measured <= 2.6e-14). When the QP is solved: 5e-8, CompiledQp's: the same DAQP on a
Hessian whose task weights span 1e6 (LimitOptions) and rows that agree to rounding, so the solution may move by
about eps cond(KKT) ~ 1e-8 (measured: 9.4e-13 on rates, positions and twist; 7.3e-11 with the acceleration rows and
braking curves binding; 2.3e-10 where the hard twist rows make DAQP relax the others; 1.8e-9 round obstacles;
CompiledQp's torque-level QP showed 1.4e-8). The relaxation's end-effector and Pr fields are norms of Phi delta, so
they share the bound; the state left behind (the arm_leads integral, the twist rows' and acceleration rows' last
commands) is the reference's, to 1e-12 and the command's bound. A whole 2 s run through the velocity interface (the
law as make_drive builds it): 1e-8 on the logged states, commands and torques (measured <= 1.2e-10, MuJoCo's torques
with TIAGo's drives; <= 9.1e-11 on the exact plant: rounding accumulates over 2000 periods of the plant and the
drives' servo, and the QP is solved at every period at 1 m/s).

In CI (``MOBMAN_REQUIRE_NATIVE=1``) a missing build fails these tests instead of skipping them.
"""

from __future__ import annotations

import itertools
import math

import numpy as np
import pytest

import mobman
from mobman.backends.native import NativeModel
from mobman.backends.native.laws import compiled_law
from mobman.backends.native.velocity_law import NativeLimitedVelocityLaw, compilable
from mobman.control.rows.base import Level, RowState
from mobman.control.velocity import VelocityCoordinationLaw
from mobman.control.velocity_qp import LimitedVelocityLaw
from mobman.core.dynamics import ReducedDynamics
from mobman.core.platform_plan import PlatformSample
from mobman.description.base_profile import tiago_base_profile
from mobman.description.limits import urdf_limits
from mobman.errors import InputError
from mobman.paths import PathSample
from mobman.sim.actuation import ActuationOptions
from mobman.studies.scenarios import named_spec, whole_body_setup
from tests.conftest import GivenRows, load_native_or_skip, obstacles_near

FREE_RTOL = 1e-9
QP_RTOL = 5e-8
RUN_RTOL = 1e-8
#: TIAGo's command accelerations as make_drive derives them from its drives (wheels from the rim's limit) [rad/s^2,
#: m/s^2], rounded: laws built with them have acceleration rows and braking curves on positions and clearances.
ACCELERATIONS = np.array([14.4, 14.4, 0.7, 6.2, 5.4, 19.8, 12.1, 19.5, 17.6, 17.6])


@pytest.fixture(scope="module", autouse=True)
def _library():
    load_native_or_skip()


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


@pytest.mark.parametrize("accelerations", [None, ACCELERATIONS], ids=["plain", "accelerations"])
def test_the_compiled_velocity_law_round_obstacles_matches_python(setup, rng, accelerations):
    """With a cylinder and a turned box near Pr's target and the self pairs: Pr's detour and the command-clearance
    rows (on the compiled distances, as a run builds them; with accelerations, their braking curves, the last rate
    command nu*) give the same |delta|, the same decision and the same command (the QP's tolerance); the binding
    count may differ by one where DAQP leaves a row at its bound."""
    import pinocchio as pin

    from mobman.backends.native.distances import distance_model
    from mobman.core.distances.options import DistanceOptions

    robot = setup.robot
    _, _, lower, upper = urdf_limits(robot).joints.arrays()
    seen = {"moved": 0, "binding": 0}
    for _ in range(16):
        coords = _state(setup, rng, lower, upper, True)
        q, nu = robot.configuration(coords), rng.normal(size=robot.n_nu) * 0.1
        data = robot.model.createData()
        pin.framesForwardKinematics(robot.model, data, q)
        xy = data.oMf[robot.end_effector_frame_id].translation[:2]
        world = obstacles_near(xy, rng, 0.6, 0.4)
        distances = {b: distance_model(robot, world, DistanceOptions(), b) for b in ("python", "native")}
        laws = {}
        for backend, dist in distances.items():
            dyn = ReducedDynamics(robot, "full")
            free = VelocityCoordinationLaw(dyn, setup.preferred.reference_point_m, ee_dims=3, dt_s=0.01,
                                           preferred_arm_q=setup.preferred.arm_q)  # fmt: skip
            law = LimitedVelocityLaw(free, urdf_limits(robot), profile=tiago_base_profile(), distances=dist,
                                     clearance_lag_s=0.1, accelerations=accelerations)  # fmt: skip
            laws[backend] = compiled_law(law, backend)
        assert isinstance(laws["native"], NativeLimitedVelocityLaw)
        assert laws["native"]._detour is not None and laws["native"]._clearances is not None
        ee = laws["python"].law.outputs.evaluate(q, laws["python"].law.dynamics.S @ nu)
        target = PathSample(ee.y[:3] + 0.05 * rng.normal(size=3), 0.1 * rng.normal(size=3), np.zeros(3))
        if accelerations is not None:
            last = laws["python"].law.command(q, nu, target, coords, np.zeros(2)).nu_cmd
            for law in laws.values():
                getattr(law, "reference", law).accelerations.accept(last)
        a, b = (laws[x].compute(q, nu, target, coords) for x in ("python", "native"))
        assert b.relaxation.limited == a.relaxation.limited
        assert b.relaxation.detour_m == pytest.approx(a.relaxation.detour_m, rel=1e-12, abs=1e-15)
        assert abs(b.relaxation.clearance_rows - a.relaxation.clearance_rows) <= 1
        _close(b.nu_cmd, a.nu_cmd, QP_RTOL, "nu_cmd")
        seen["moved"] += a.relaxation.detour_m > 0.0
        seen["binding"] += a.relaxation.clearance_rows > 0
    assert seen["moved"] >= 4 and seen["binding"] >= 1, seen


def _drive_pair(setup, profile):
    """(reference, twin) of TIAGo's limited velocity law as make_drive builds it (rows: rates, positions with their
    braking curves, accelerations of every joint, then the twist rows HARD with a profile; 1 ms period)."""
    from mobman.control.whole_body import WholeBodyController
    from mobman.sim.actuation import make_drive

    robot = setup.robot
    base = WholeBodyController(ReducedDynamics(robot, "full"), setup.preferred.reference_point_m, ee_dims=3,
                               preferred_arm_q=setup.preferred.arm_q)  # fmt: skip
    coords0 = robot.neutral_coordinates(arm=setup.preferred.arm_q)
    opts = ActuationOptions(mode="velocity", base_profile=profile)
    reference, twin = (make_drive(base, base, opts, coords0, urdf_limits(robot), 0.001, backend=b).law
                       for b in ("python", "native"))  # fmt: skip
    assert isinstance(twin, NativeLimitedVelocityLaw) and reference.accelerations is not None
    assert reference.rows[1].braking is not None and len(reference.accelerations.joints) == robot.n_nu
    return reference, twin


def _set_states(laws, z, twist, last):
    """The same integral, last twist command and last rate command in each law (the twin's: in its reference)."""
    for law in laws:
        law = getattr(law, "reference", law)
        law.law.pr_integral = z.copy()
        if law.twist is not None:
            law.twist.accept(twist)
        law.accelerations.accept(last)


def _braking_state(reference, setup, rng, coords):
    """A state with one joint at h = u c / k^2 (u in [1.5, 4]: there sqrt(c h) < k h) from a limit, the end effector
    asked to move as that joint into the limit at 3 sqrt(c h): among the joints and sides where nu* runs into the
    limit at more than twice sqrt(c h), one at random. The last rate command: that joint on its braking curve, the
    others nu* within their rate and position rows by a step (so that the rows can all be met).

    (q, nu, target, coords, last, twist, (joint, sqrt(c h))).
    """
    robot, positions, steps = setup.robot, reference.rows[1], reference.accelerations.step
    u, found = rng.uniform(1.5, 4.0), []
    for row, side in itertools.product(range(len(positions.joints)), (-1.0, 1.0)):
        j, c, at = positions.joints[row], positions.braking[row], coords.copy()
        h = u * c / positions.rate**2
        at[positions.coords[row]] = (positions.upper_m[row] - h) if side > 0 else (positions.lower_m[row] + h)
        q, nu = robot.configuration(at), np.zeros(robot.n_nu)
        ee, bound = reference.law.outputs.evaluate(q, np.zeros(len(at))), math.sqrt(c * h)
        target = PathSample(ee.y[:3], ee.phi[:3, j] * side * 3.0 * bound, np.zeros(3))
        free = reference.law.command(q, nu, target, at, np.zeros(2))
        if side * free.nu_cmd[j] > 2.0 * bound:
            found.append((q, nu, target, at, free, j, side * bound))
    q, nu, target, at, free, j, bound = found[rng.integers(len(found))]
    state, last = RowState(q, nu, at, free.nu_cmd, np.zeros(robot.n_nu), None), free.nu_cmd.copy()
    for rows in reference.rows[:2]:
        b, k = rows.bounds(state), rows.joints
        last[k] = np.clip(last[k], b.lower + steps[k], b.upper - steps[k])
    last[j] = bound
    return q, nu, target, at, last, free.twist.copy(), (j, abs(bound))


@pytest.mark.parametrize("with_profile", [False, True])
def test_the_compiled_law_with_accelerations_and_braking_matches_python(setup, with_profile, rng):
    """The law as make_drive builds it, at random states near the preferred posture of three kinds: (0) the last
    commands those of the free law (nu* meets every row unless a position row breaks); (1) the arm's last rate command 3
    steps a_max T from nu* (acceleration rows bind); (2) :func:`_braking_state` (the braking curve sqrt(c h) binds,
    below k h). Same decision, command, twist, relaxation and states left behind (the module docstring's
    tolerances); each kind seen binding at least 5 times of 15, with every row met (no soft violation)."""
    robot = setup.robot
    reference, twin = _drive_pair(setup, tiago_base_profile() if with_profile else None)
    dyn, steps = reference.law.dynamics, reference.accelerations.step
    _, _, lower, upper = urdf_limits(robot).joints.arrays()
    seen, worst = {"free": 0, "accelerations": 0, "braking": 0}, 0.0
    for k in range(45):
        kind, coords = k % 3, _state(setup, rng, lower, upper, True)
        z = rng.normal(size=2) * 1e-3
        if kind == 2:
            q, nu, target, coords, last, previous, (j, bound) = _braking_state(reference, setup, rng, coords)
        else:
            q, nu = robot.configuration(coords), rng.normal(size=robot.n_nu) * 0.02
            ee = reference.law.outputs.evaluate(q, dyn.S @ nu)
            target = PathSample(ee.y[:3] + 1e-3 * rng.normal(size=3), 1e-3 * rng.normal(size=3), np.zeros(3))
            free = reference.law.command(q, nu, target, coords, z)
            last, previous = free.nu_cmd.copy(), free.twist
            if kind == 1:  # the arm's: the wheels' would fight the hard twist rows (the test below)
                last[2:] += rng.choice([-3.0, 3.0], size=robot.n_arm) * steps[2:]
        _set_states((reference, twin), z, previous, last)
        a, b = reference.compute(q, nu, target, coords), twin.compute(q, nu, target, coords)
        assert b.relaxation.limited == a.relaxation.limited, k
        rtol = QP_RTOL if a.relaxation.limited else FREE_RTOL
        worst = max(worst, _close(b.nu_cmd, a.nu_cmd, rtol, "nu_cmd"), _close(b.twist, a.twist, rtol, "twist"))
        for field in ("end_effector_m_s2", "reference_point_m_s2", "soft_violation"):
            assert getattr(b.relaxation, field) == pytest.approx(getattr(a.relaxation, field), rel=rtol, abs=rtol)
        _close(twin.reference.accelerations.previous, reference.accelerations.previous, rtol, "last command")
        _close(twin.reference.law.pr_integral, reference.law.pr_integral, 1e-12, "integral")
        if with_profile:
            _close(twin.reference.twist.previous, reference.twist.previous, rtol, "last twist")
        if kind == 0:
            seen["free"] += not a.relaxation.limited
        elif kind == 1:
            at_step = np.abs(np.abs(a.nu_cmd - last) - steps) <= 1e-9
            seen["accelerations"] += bool(at_step.any()) and a.relaxation.soft_violation == 0.0
        else:
            seen["braking"] += abs(abs(a.nu_cmd[j]) - bound) <= 1e-9 and a.relaxation.soft_violation == 0.0
    assert min(seen.values()) >= 5, (seen, worst)


def test_the_twist_rows_are_hard_in_the_compiled_law(setup, rng):
    """The twist rows are the QP's HARD rows in both laws: after a twist command of 0.8 m/s with the wheels' last
    rate command 0 the base cannot slow to what the wheels' acceleration rows allow; DAQP fails with every row hard,
    then relaxes every row but the twist's, and both laws send the same command, its twist on the profile's
    deceleration bound."""
    reference, twin = _drive_pair(setup, tiago_base_profile())
    counts = tuple(len(r.joints) for r in reference.rows[:3]) + (2,)
    levels = twin._levels(0)
    assert np.array_equal(levels, reference.qp._kinds(counts)[0]) and (levels == int(Level.HARD)).sum() == 2
    robot = setup.robot
    coords = robot.neutral_coordinates(arm=setup.preferred.arm_q)
    q, nu = robot.configuration(coords), np.zeros(robot.n_nu)
    ee = reference.law.outputs.evaluate(q, np.zeros(reference.law.dynamics.S.shape[0]))
    target = PathSample(ee.y[:3], np.zeros(3), np.zeros(3))
    _set_states((reference, twin), np.zeros(2), np.array([0.8, 0.0]), np.zeros(robot.n_nu))
    a, b = reference.compute(q, nu, target, coords), twin.compute(q, nu, target, coords)
    assert a.relaxation.limited and b.relaxation.limited and a.relaxation.soft_violation > 0.1 * 0.8
    _close(b.nu_cmd, a.nu_cmd, QP_RTOL, "nu_cmd")
    assert b.relaxation.soft_violation == pytest.approx(a.relaxation.soft_violation, rel=QP_RTOL)
    floor = 0.8 - 1.0 * 0.001 + 1e-6  # v0 + dv_lo + eps: TIAGo's deceleration of 1 m/s^2 over 1 ms
    assert a.twist[0] >= floor - 1e-9 and b.twist[0] >= floor - 1e-9


def test_a_joint_past_its_limit_gets_the_same_met_row_in_both_laws(setup, rng):
    """Every joint 0.05 rad (or m) past its upper limit, as after commands were lost: the push back k h asks more
    than the lower braking curve allows, and both laws swap the two bounds (never crossed): the QP is solved, the
    same command comes out (QP tolerance), and every joint is sent back."""
    reference, twin = _drive_pair(setup, None)
    robot, positions = setup.robot, reference.rows[1]
    coords = robot.neutral_coordinates(arm=setup.preferred.arm_q)
    coords[positions.coords] = positions.upper_m + 0.05
    q, nu = robot.configuration(coords), np.zeros(robot.n_nu)
    ee = reference.law.outputs.evaluate(q, np.zeros(reference.law.dynamics.S.shape[0]))
    target = PathSample(ee.y[:3], np.zeros(3), np.zeros(3))
    _set_states((reference, twin), np.zeros(2), np.zeros(2), np.zeros(robot.n_nu))
    a, b = reference.compute(q, nu, target, coords), twin.compute(q, nu, target, coords)
    assert a.relaxation.limited and b.relaxation.limited
    _close(b.nu_cmd, a.nu_cmd, QP_RTOL, "nu_cmd")
    assert (a.nu_cmd[positions.joints] < 0).all()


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
    kw = {"profile": tiago_base_profile(), "accelerations": ACCELERATIONS}
    assert compilable(LimitedVelocityLaw(free, urdf_limits(robot), **kw))
    extra = LimitedVelocityLaw(free, urdf_limits(robot), extra_rows=(GivenRows(None),), **kw)
    assert compiled_law(extra, "native") is extra
    swapped = LimitedVelocityLaw(free, urdf_limits(robot), **kw)
    swapped.rows = (*swapped.rows[:2], swapped.rows[3], swapped.rows[2])  # the twist rows before the accelerations
    assert not compilable(swapped) and compiled_law(swapped, "native") is swapped
    with pytest.raises(InputError, match="accelerations"):
        NativeLimitedVelocityLaw(swapped, NativeModel(robot, dyn.S))


def test_the_twin_resets_the_references_state(setup, rng):
    reference, twin = _pair(setup, "arm_leads", tiago_base_profile(), accelerations=ACCELERATIONS)
    twin.reference.law.pr_integral = np.ones(2)
    twin.reference.twist.accept(np.array([0.3, 0.1]))
    twin.reference.accelerations.accept(np.ones(setup.robot.n_nu))
    twin.reset()
    assert twin.reference.law.pr_integral.tolist() == [0.0, 0.0] and twin.reference.twist.previous == (0.0, 0.0)
    assert not twin.reference.accelerations.previous.any()


_PROFILED = ActuationOptions(mode="velocity", base_profile=tiago_base_profile())


@pytest.mark.parametrize(
    ("coordination", "speed_m_s", "actuation"),
    [
        ("seed", 0.3, _PROFILED),
        ("arm_leads", 1.0, _PROFILED),
        ("arm_leads", 1.0, ActuationOptions(mode="velocity")),
        ("arm_leads", 1.0, "mujoco"),
    ],
    ids=["seed-profile", "arm_leads-profile", "arm_leads-no-profile", "mujoco-drives"],
)
def test_a_velocity_run_matches_python(coordination, speed_m_s, actuation):
    """TIAGo's figure-eight through its velocity interface, 2 s at 1 kHz, the law as make_drive builds it (command
    accelerations on every joint, braking curves, the twist rows hard): with its base profile (at 1 m/s the QP is
    solved at every period, at 0.3 m/s in 10.6 % of them), without, and on the MuJoCo plant with TIAGo's drive
    profile and base profile ("mujoco"). The compiled law (and the compiled plant on the exact one) give the Python
    run's log to 1e-8 relative (module docstring; measured <= 1.2e-10, on MuJoCo's torques), the same periods
    limited, and the record names who computed the law."""
    plant = "exact"
    if actuation == "mujoco":
        pytest.importorskip("mujoco")
        from mobman.description.drive_profile import tiago_drive_profile

        plant, actuation = "mujoco", ActuationOptions(mode="velocity", base_profile=tiago_base_profile(),
                                                      drives=tiago_drive_profile())  # fmt: skip
    results = {}
    for backend in ("python", "native"):
        spec = named_spec("tiago", "figure8", duration_s=2.0, speed_m_s=speed_m_s, backend=backend,
                          coordination=coordination, plant=plant, actuation=actuation)  # fmt: skip
        results[backend] = mobman.simulate(spec)
        assert results[backend].info.backends.law == backend
    a, b = results["python"], results["native"]
    for key in ("coords", "nu", "nu_cmd", "tau", "y"):
        _close(b[key], a[key], RUN_RTOL, key)
    assert np.array_equal(a["limited"], b["limited"]) and np.mean(a["limited"]) > 0.05  # 0.106 at 0.3 m/s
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


def test_the_compiled_velocity_law_refuses_a_plan_for_pr(setup):
    """Its kernels have no plan's term (P6): a plan reaching it is refused in one line, not ignored."""
    _, twin = _pair(setup, "arm_leads", None)
    coords = setup.robot.neutral_coordinates(arm=setup.preferred.arm_q)
    target = PathSample(setup.start_point(), np.zeros(3), np.zeros(3), platform=PlatformSample(*np.zeros((3, 2))))
    with pytest.raises(InputError, match="takes no plan for Pr"):
        twin.compute(setup.robot.configuration(coords), np.zeros(setup.robot.n_nu), target, coords)
