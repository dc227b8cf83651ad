"""The compiled laws with an orientation task (mobman.core.orientation) against their Python references.

The kernels compute the hand's rotation and angular motion in the same kinematic pass as the points (Pinocchio's
LOCAL_WORLD_ALIGNED frame Jacobian and classical acceleration), then the task's rows with Pinocchio's log3 and Jlog3
and the same closed form and series of J_l' as ``log_jacobian_rate``, in the one call per period of each twin. The
targets here are moving (omega_d, omega_d' nonzero) and 0.01 to 2 rad from the hand, so both the series (below
0.1 rad) and the closed form of J_l' are used. Tolerances, those of tests/test_native.py and
tests/test_native_velocity.py for the same quantities (relative to max(1, largest entry)):

* outputs, with the task's rows and the hand's motion: 1e-11 (the same algorithms on the same inputs, rounding
  only; log3 and Jlog3 are well conditioned below pi; measured <= 2.2e-14, on Phidot_o nu);
* the torque law's tau, u and v_cmd and the velocity law's free command: 1e-9, the decoupling solve's (Eigen's
  symmetric eigensolver where Python calls LAPACK; measured <= 3.3e-12);
* where the QP is solved: 5e-8, CompiledQp's (DAQP on a Hessian whose task weights span 1e6 and rows that agree to
  rounding; measured <= 1e-10); where rows had to be softened, :data:`SOFT_QP_RTOL`; the relaxation's fields, norms
  of Phi delta (the orientation's |Phi_o delta| among them), share them. With an orientation task the reference puts
  the position strictly first (two QPs, mobman.control.qp_solve.prioritized_delta), whose second QP DAQP may
  decide differently on rows that differ in rounding only (:class:`_SecondStages`);
* 0.5 s closed-loop runs with the tool axis held level: 1e-9 on the log (measured <= 6.7e-12, the torques; the end
  effector to 1e-9 m, measured <= 7e-16 m).

In CI (``MOBMAN_REQUIRE_NATIVE=1``) a missing build fails these tests instead of skipping them.
"""

from __future__ import annotations

import dataclasses

import numpy as np
import pinocchio as pin
import pytest

from mobman.backends.native import NativeModel
from mobman.backends.native.laws import NativeLimitedLaw, NativeWholeBodyLaw, compiled_law
from mobman.backends.native.velocity_law import NativeLimitedVelocityLaw
from mobman.control.constrained import LimitedWholeBodyController
from mobman.control.gains import Gains
from mobman.control.velocity import VelocityCoordinationLaw
from mobman.control.velocity_qp import LimitedVelocityLaw
from mobman.control.whole_body import CoordinationGains, WholeBodyController
from mobman.core.dynamics import ReducedDynamics
from mobman.core.orientation import HandMotion, OrientationSample, OrientationTask
from mobman.description.base_profile import tiago_base_profile
from mobman.description.limits import PlatformLimits, urdf_limits
from mobman.errors import InputError
from mobman.paths import PathSample
from mobman.pose_paths import FixedOrientation, PosePath
from mobman.sim.actuation import ActuationOptions
from mobman.sim.simulation import simulate
from mobman.studies.scenarios import named_spec, whole_body_setup
from tests.conftest import load_native_or_skip, obstacles_near, random_coords, state_within_limits
from tests.test_native_velocity import _state

OUTPUT_RTOL = 1e-11
LAW_RTOL = 1e-9
QP_RTOL = 5e-8
#: Where rows had to be softened: the position-first solve chains two soft QPs (the second on the first's Phi_e delta),
#: whose solutions move with rounding far more than one QP's (measured: up to 3e-7 in the reference itself when nu
#: moves by 1e-15 relative; twin against reference <= 2.2e-4 over 1146 softened states of TIAGo and the Panda, p99
#: 4.4e-7, in states whose position rows are broken by hundreds of rad/s^2).
SOFT_QP_RTOL = 1e-3
RUN_RTOL = 1e-9
#: A tool axis that is none of the hand frame's axes.
TOOL_AXIS = (0.3, -0.5, 0.8)
#: Target angles from the hand [rad]: the series of J_l' (below 0.1 rad) and its closed form.
ANGLES = (0.03, 0.3, 1.0, 2.0)
ROBOTS = ["tiago", "panda_on_platform"]
SETUP_NAMES = {"tiago": "tiago", "panda_on_platform": "panda-on-platform"}


@pytest.fixture(scope="module", autouse=True)
def _library():
    load_native_or_skip()


def _task(kind: str) -> OrientationTask:
    return OrientationTask(kind, TOOL_AXIS)


def _error(got, expected):
    """The largest difference relative to max(1, largest entry of ``expected``)."""
    expected = np.asarray(expected, dtype=float)
    scale = max(1.0, float(np.abs(expected).max())) if expected.size else 1.0
    return float(np.abs(np.asarray(got, dtype=float) - expected).max()) / scale if expected.size else 0.0


def _close(got, expected, rtol, what):
    err = _error(got, expected)
    assert err <= rtol, f"{what}: {err:.3g} > {rtol:g}"
    return err


def _same_outputs(got, expected, rtol=OUTPUT_RTOL):
    """Every field of two OutputStates, the hand's motion included."""
    assert isinstance(got.hand, HandMotion) and isinstance(expected.hand, HandMotion)
    for name in ("y", "y_dot", "jacobian", "phi", "phi_dot_nu"):
        _close(getattr(got, name), getattr(expected, name), rtol, name)
    for name, g, e in zip(expected.hand._fields, got.hand, expected.hand):
        _close(g, e, rtol, f"hand.{name}")


def _moving_target(rng, hand_rotation, angle, *, scale=1.0):
    """R_d ``angle`` rad from the hand about a random axis, turning (omega_d) and speeding up (omega_d')."""
    axis = rng.normal(size=3)
    r_d = hand_rotation @ pin.exp3(angle * axis / np.linalg.norm(axis))
    return OrientationSample(r_d, scale * rng.normal(size=3), scale * rng.normal(size=3))


class _SecondStages:
    """Whether the second QP of the position-first solve solved (mobman.control.qp_solve.prioritized_delta: the
    whole Hessian with Phi_e delta held within POSITION_BAND of the first QP's), per law call.

    Where that QP is degenerate DAQP may call it infeasible or not on rows that differ in rounding only, and the law
    then takes the single weighted QP instead. With an exact equality in place of the band, measured at states drawn
    as these tests draw them (TIAGo and the Panda, 353 QP-solved states of the velocity law, 914 of the torque law),
    7 % of the velocity law's second solves failed in the reference itself, and the reference and the twin decided
    differently with different commands in 9 of the 353 and 1 of the 914 states; with the band, 2 of the 722
    second solves of this module fail (the law then takes the weighted QP). A state whose commands differ where the
    two decided differently is counted, not compared; every other state is compared, to the QP's tolerance.
    """

    def __init__(self, monkeypatch):
        import mobman.control.qp_solve as qp_solve

        self.verdicts: list[bool] = []
        prioritized = qp_solve._prioritized

        def recording(*args, **kwargs):
            delta, solved = prioritized(*args, **kwargs)
            self.verdicts.append(bool(solved))
            return delta, solved

        monkeypatch.setattr(qp_solve, "_prioritized", recording)

    def take(self) -> tuple[bool, ...]:
        """The verdicts since the last call."""
        verdicts, self.verdicts = tuple(self.verdicts), []
        return verdicts


@pytest.fixture
def second_stages(monkeypatch):
    return _SecondStages(monkeypatch)


def _compute_both(reference, twin, stages, *args):
    """(reference's result, twin's, whether their second QPs of the position-first solve were decided alike)."""
    stages.take()
    a = reference.compute(*args)
    decided = stages.take()
    b = twin.compute(*args)
    return a, b, stages.take() == decided


def _gain_variant(variant, kind, n_nu):
    k = _task(kind).rows
    if variant == "matrix gains, weighted, seed":
        kp = np.diag(np.linspace(80.0, 120.0, k))
        kp[0, 1] = kp[1, 0] = 5.0
        gains = CoordinationGains(orientation=Gains(tuple(map(tuple, kp)), tuple(np.linspace(18.0, 22.0, k))))
        return {"gains": gains, "weight": np.diag(np.linspace(0.5, 3.0, n_nu)), "coordination": "seed"}
    if variant == "damped":
        return {"damping_threshold": 10.0}
    return {}


@pytest.mark.parametrize("robot_name", ROBOTS)
@pytest.mark.parametrize("kind", ["axis", "full"])
@pytest.mark.parametrize("variant", ["default", "matrix gains, weighted, seed", "damped"])
def test_the_oriented_whole_body_law_matches_python(robot_name, kind, variant, request, rng):
    """NativeWholeBodyLaw with an orientation task against WholeBodyController.compute at random states and moving
    targets: tau, u, v_cmd (the orientation rows' -Kd_o e' - Kp_o e included) and the outputs with the task's rows
    and the hand's motion (module docstring's tolerances); the same damping decision."""
    robot = request.getfixturevalue(robot_name)
    dyn = ReducedDynamics(robot, "full")
    pref = rng.uniform(-0.5, 0.5, robot.n_arm)
    kwargs = {"ee_dims": 3, "preferred_arm_q": pref, "orientation": _task(kind)}
    kwargs.update(_gain_variant(variant, kind, robot.n_nu))
    python_law = WholeBodyController(dyn, (0.4, 0.05), **kwargs)
    native_law = compiled_law(python_law, "native")
    assert isinstance(native_law, NativeWholeBodyLaw) and python_law.redundant
    for k in range(12):
        coords = random_coords(robot, rng)
        q, nu = robot.configuration(coords), rng.normal(size=robot.n_nu)
        hand = python_law.outputs.evaluate(q, dyn.S @ nu).hand
        orientation = _moving_target(rng, hand.rotation, ANGLES[k % len(ANGLES)])
        target = PathSample(rng.normal(size=3), rng.normal(size=3), rng.normal(size=3), orientation)
        a, b = python_law.compute(q, nu, target, coords), native_law.compute(q, nu, target, coords)
        assert b.damped == a.damped == (variant == "damped")
        assert b.sigma_min == pytest.approx(a.sigma_min, rel=1e-10)
        assert len(a.v_cmd) == 5 + _task(kind).rows
        for name in ("tau", "u", "v_cmd"):
            _close(getattr(b, name), getattr(a, name), LAW_RTOL, name)
        _same_outputs(b.outputs, a.outputs)


def _limits(robot):
    platform = PlatformLimits(
        linear_speed_m_s=0.5, angular_speed_rad_s=1.0, linear_acceleration_m_s2=20.0, angular_acceleration_rad_s2=40.0
    )
    return dataclasses.replace(urdf_limits(robot), platform=platform)


@pytest.mark.parametrize("robot_name", ROBOTS)
@pytest.mark.parametrize("kind", ["axis", "full"])
def test_the_oriented_limited_law_matches_python(robot_name, kind, request, rng, second_stages):
    """NativeLimitedLaw with an orientation task against LimitedWholeBodyController at random states (URDF limits
    with every platform limit, joints near their position limits, fast and slow; targets near the hand and far, some
    turning fast): the same decision, u and tau, and relaxation (the orientation's |Phi_o delta| among it), but where
    DAQP decided the position-first solve's second QP differently (:class:`_SecondStages`; at most 1 in 8 of the QP
    states). Each of free, QP-solved and QP-solved with the orientation given way is seen."""
    robot = request.getfixturevalue(robot_name)
    dyn = ReducedDynamics(robot, "full")
    base = WholeBodyController(dyn, (0.4, 0.05), ee_dims=3, orientation=_task(kind))
    limits = _limits(robot)
    python_law = LimitedWholeBodyController(base, limits, dt_s=1e-3)
    native_law = compiled_law(python_law, "native")
    assert isinstance(native_law, NativeLimitedLaw)
    _, velocity, lower, upper = limits.joints.arrays()
    seen = {"free": 0, "qp": 0, "orientation given way": 0}
    undecided = 0
    for k in range(48):
        coords, nu = state_within_limits(robot, rng, k, velocity, lower, upper)
        q = robot.configuration(coords)
        ee = base.outputs.evaluate(q, dyn.S @ nu)
        scale = 1e-3 if k % 2 == 0 else 1.0
        orientation = _moving_target(rng, ee.hand.rotation, ANGLES[k % len(ANGLES)] * min(1.0, 10 * scale),
                                     scale=10 * scale)  # fmt: skip
        target = PathSample(ee.y[:3] + scale * rng.normal(size=3), ee.y_dot[:3], scale * rng.normal(size=3),
                            orientation)  # fmt: skip
        a, b, alike = _compute_both(python_law, native_law, second_stages, q, nu, target, coords)
        ra, rb = a.relaxation, b.relaxation
        assert rb.limited == ra.limited, k
        _close(b.v_cmd, a.v_cmd, LAW_RTOL, "v_cmd")
        _same_outputs(b.outputs, a.outputs)
        seen["qp" if ra.limited else "free"] += 1
        tol = SOFT_QP_RTOL if ra.soft_violation > 0.0 else (QP_RTOL if ra.limited else LAW_RTOL)
        if not alike and _error(b.u, a.u) > tol:  # _SecondStages
            undecided += 1
            continue
        _close(b.u, a.u, tol, "u")
        _close(b.tau, a.tau, tol, "tau")
        fields = ("end_effector_m_s2", "reference_point_m_s2", "orientation_rad_s2", "soft_violation")
        for field in fields:
            assert getattr(rb, field) == pytest.approx(getattr(ra, field), rel=tol, abs=tol), field
        assert rb.soft_kind == ra.soft_kind
        seen["orientation given way"] += ra.orientation_rad_s2 > 1e-3
    assert min(seen.values()) > 0 and undecided <= seen["qp"] / 8, (seen, undecided)


def test_the_oriented_detoured_law_matches_python(tiago, rng, second_stages):
    """The limited law with an orientation task round a cylinder and a turned box near Pr's target: Pr's detour
    shifts Pr's two rows only (the orientation rows after them untouched), the same |delta|, u and tau."""
    from mobman.core.distances.model import DistanceModel
    from mobman.core.distances.options import DistanceOptions
    from mobman.description.limits import no_limits

    dyn = ReducedDynamics(tiago, "full")
    moved = 0
    for k in range(10):
        coords = random_coords(tiago, rng)
        q, nu = tiago.configuration(coords), rng.normal(size=tiago.n_nu)
        data = tiago.model.createData()
        pin.framesForwardKinematics(tiago.model, data, q)
        target_xy = data.oMf[tiago.end_effector_frame_id].translation[:2]
        world = obstacles_near(target_xy, rng)
        distances = DistanceModel(tiago, world, DistanceOptions(self_collision=False))
        base = WholeBodyController(dyn, (0.4, 0.05), ee_dims=3, orientation=_task(("axis", "full")[k % 2]))
        python_law = LimitedWholeBodyController(base, no_limits(tiago), dt_s=1e-3, distances=distances)
        native_law = NativeLimitedLaw(python_law, NativeModel(tiago, dyn.S))
        hand = base.outputs.evaluate(q, dyn.S @ nu).hand
        target = PathSample(rng.normal(size=3), rng.normal(size=3), rng.normal(size=3),
                            _moving_target(rng, hand.rotation, ANGLES[k % len(ANGLES)]))  # fmt: skip
        a, b, alike = _compute_both(python_law, native_law, second_stages, q, nu, target, coords)
        assert b.relaxation.detour_m == pytest.approx(a.relaxation.detour_m, rel=1e-12, abs=1e-15)
        assert b.relaxation.limited == a.relaxation.limited
        moved += a.relaxation.detour_m > 0.0
        tol = QP_RTOL if a.relaxation.limited else LAW_RTOL
        if a.relaxation.soft_violation > 0.0:
            tol = SOFT_QP_RTOL
        if not alike and _error(b.u, a.u) > tol:  # _SecondStages
            continue
        for name in ("tau", "u"):
            _close(getattr(b, name), getattr(a, name), tol, name)
        assert b.relaxation.orientation_rad_s2 == pytest.approx(a.relaxation.orientation_rad_s2, rel=tol, abs=tol)
    assert moved >= 5


def _velocity_pair(robot_name, kind, coordination):
    """(reference, twin, setup) of the same limited velocity law with an orientation task (URDF limits, 10 ms
    period; TIAGo with its base profile)."""
    setup = whole_body_setup(SETUP_NAMES[robot_name])
    dyn = ReducedDynamics(setup.robot, "full")
    profile = tiago_base_profile() if robot_name == "tiago" else None

    def make():
        free = VelocityCoordinationLaw(dyn, setup.preferred.reference_point_m, ee_dims=3, dt_s=0.01,
                                       preferred_arm_q=setup.preferred.arm_q, coordination=coordination,
                                       orientation=_task(kind))  # fmt: skip
        return LimitedVelocityLaw(free, urdf_limits(setup.robot), profile=profile)

    reference, twin = make(), compiled_law(make(), "native")
    assert isinstance(twin, NativeLimitedVelocityLaw)
    return reference, twin, setup


@pytest.mark.parametrize("robot_name", ROBOTS)
@pytest.mark.parametrize("kind", ["axis", "full"])
@pytest.mark.parametrize("coordination", ["seed", "arm_leads"])
def test_the_oriented_velocity_law_matches_python(robot_name, kind, coordination, rng, second_stages):
    """NativeLimitedVelocityLaw with an orientation task against LimitedVelocityLaw at random states, targets,
    integrals and last twist commands (half chosen for the free law to meet every row): the same decision, output
    velocities (v_o = c_o - K_o e after v_r) and outputs with the task's rows and the hand's motion; the same nu_cmd,
    twist, relaxation (|Phi_o delta| among it) and state left behind but where DAQP decided the position-first
    solve's second QP differently (:class:`_SecondStages`; at most 1 in 8 of the QP states)."""
    reference, twin, setup = _velocity_pair(robot_name, kind, coordination)
    robot, dyn = setup.robot, reference.law.dynamics
    _, _, lower, upper = urdf_limits(robot).joints.arrays()
    seen = {"free": 0, "qp": 0, "orientation given way": 0}
    undecided = 0
    for k in range(40):
        easy = k % 2 == 0
        coords = _state(setup, rng, lower, upper, easy)
        q, nu = robot.configuration(coords), rng.normal(size=robot.n_nu) * (0.02 if easy else 0.5)
        ee = reference.law.outputs.evaluate(q, dyn.S @ nu)
        scale = 1e-3 if easy else 0.3
        orientation = _moving_target(rng, ee.hand.rotation, 0.01 if easy else ANGLES[k % len(ANGLES)],
                                     scale=scale)  # fmt: skip
        target = PathSample(ee.y[:3] + scale * rng.normal(size=3), scale * rng.normal(size=3), np.zeros(3),
                            orientation)  # fmt: skip
        z = rng.normal(size=2) * (1e-3 if easy else 0.1)
        previous = reference.law.command(q, nu, target, coords, z).twist if easy else rng.normal(size=2) * 0.3
        for law in (reference, twin.reference):
            law.law.pr_integral = z.copy()
            if law.twist is not None:
                law.twist.accept(previous)
        a, b, alike = _compute_both(reference, twin, second_stages, q, nu, target, coords)
        assert b.relaxation.limited == a.relaxation.limited, k
        _close(b.output_velocity, a.output_velocity, LAW_RTOL, "output velocity")
        _same_outputs(b.outputs, a.outputs)
        assert b.sigma_min == pytest.approx(a.sigma_min, rel=1e-9) and b.damped == a.damped
        seen["qp" if a.relaxation.limited else "free"] += 1
        rtol = QP_RTOL if a.relaxation.limited else LAW_RTOL
        if a.relaxation.soft_violation > 0.0:
            rtol = SOFT_QP_RTOL
        if not alike and _error(b.nu_cmd, a.nu_cmd) > rtol:  # _SecondStages
            undecided += 1
            continue
        _close(b.nu_cmd, a.nu_cmd, rtol, "nu_cmd")
        _close(b.twist, a.twist, rtol, "twist")
        for field in ("end_effector_m_s2", "reference_point_m_s2", "orientation_rad_s2", "soft_violation"):
            assert getattr(b.relaxation, field) == pytest.approx(getattr(a.relaxation, field), rel=rtol, abs=rtol)
        _close(twin.reference.law.pr_integral, reference.law.pr_integral, 1e-12, "integral")
        if reference.twist is not None:
            _close(twin.reference.twist.previous, reference.twist.previous, rtol, "last twist")
        seen["orientation given way"] += a.relaxation.orientation_rad_s2 > 1e-6
    assert seen["free"] >= 5 and seen["qp"] >= 5 and seen["orientation given way"] >= 1, seen
    assert undecided <= seen["qp"] / 8, (seen, undecided)


def test_the_oriented_velocity_law_of_make_drive_matches_python(tiago, rng, second_stages):
    """TIAGo's limited velocity law as make_drive builds it from a torque law with an orientation task (command
    accelerations of every joint, braking curves, the twist rows hard): the last rate command nu* (free) or 3 steps
    a_max T away on the arm (the acceleration rows bind), the same command and relaxation."""
    from mobman.sim.actuation import make_drive

    setup = whole_body_setup("tiago")
    robot = setup.robot
    base = WholeBodyController(ReducedDynamics(robot, "full"), setup.preferred.reference_point_m, ee_dims=3,
                               preferred_arm_q=setup.preferred.arm_q, orientation=_task("full"))  # fmt: skip
    coords0 = robot.neutral_coordinates(arm=setup.preferred.arm_q)
    opts = ActuationOptions(mode="velocity", base_profile=tiago_base_profile())
    reference, twin = (make_drive(base, base, opts, coords0, urdf_limits(robot), 0.001, backend=b).law
                       for b in ("python", "native"))  # fmt: skip
    assert isinstance(twin, NativeLimitedVelocityLaw) and reference.law.orientation is not None
    dyn, steps = reference.law.dynamics, reference.accelerations.step
    _, _, lower, upper = urdf_limits(robot).joints.arrays()
    seen = {"free": 0, "qp": 0, "undecided": 0}
    for k in range(20):
        coords = _state(setup, rng, lower, upper, True)
        q, nu = robot.configuration(coords), rng.normal(size=robot.n_nu) * 0.02
        ee = reference.law.outputs.evaluate(q, dyn.S @ nu)
        orientation = _moving_target(rng, ee.hand.rotation, 0.02, scale=1e-3)
        target = PathSample(ee.y[:3] + 1e-3 * rng.normal(size=3), 1e-3 * rng.normal(size=3), np.zeros(3),
                            orientation)  # fmt: skip
        z = rng.normal(size=2) * 1e-3
        free = reference.law.command(q, nu, target, coords, z)
        last = free.nu_cmd.copy()
        if k % 2:
            last[2:] += rng.choice([-3.0, 3.0], size=robot.n_arm) * steps[2:]
        for law in (reference, twin.reference):
            law.law.pr_integral = z.copy()
            law.twist.accept(free.twist)
            law.accelerations.accept(last)
        a, b, alike = _compute_both(reference, twin, second_stages, q, nu, target, coords)
        assert b.relaxation.limited == a.relaxation.limited, k
        seen["qp" if a.relaxation.limited else "free"] += 1
        rtol = QP_RTOL if a.relaxation.limited else LAW_RTOL
        if not alike and _error(b.nu_cmd, a.nu_cmd) > rtol:  # _SecondStages
            seen["undecided"] += 1
            continue
        _close(b.nu_cmd, a.nu_cmd, rtol, "nu_cmd")
        assert b.relaxation.orientation_rad_s2 == pytest.approx(a.relaxation.orientation_rad_s2, rel=rtol, abs=rtol)
        _close(twin.reference.accelerations.previous, reference.accelerations.previous, rtol, "last command")
    assert seen["free"] >= 3 and seen["qp"] >= 3 and seen["undecided"] <= seen["qp"] / 8, seen


#: R_d with R_d (-1, 0, 0) = (0, 0, 1): the hand's -x axis held up.
LEVEL = np.array([[0.0, 0.0, 1.0], [0.0, 1.0, 0.0], [-1.0, 0.0, 0.0]])


@pytest.mark.parametrize("actuation", ["torque", "velocity"])
def test_an_oriented_run_matches_python(actuation):
    """TIAGo's figure-eight under its URDF limits for 0.5 s with the tool axis (-1, 0, 0) held up: the compiled
    laws (the limited torque law, or the limited velocity law through the velocity interface) and plant give the
    Python run's log (module docstring), and the record says the law ran compiled."""
    results = {}
    for backend in ("python", "native"):
        options = {} if actuation == "torque" else {"actuation": ActuationOptions(mode="velocity")}
        spec = named_spec("tiago", "figure8", "full", duration_s=0.5, limits="urdf", backend=backend, **options)
        law = dataclasses.replace(spec.law, orientation=OrientationTask("axis", (-1.0, 0.0, 0.0)))
        spec = dataclasses.replace(spec, law=law, path=PosePath(spec.path, FixedOrientation(LEVEL)))
        results[backend] = simulate(spec)
        assert results[backend].info.backends.law == backend
    a, b = results["python"], results["native"]
    np.testing.assert_allclose(b["ee"], a["ee"], rtol=0, atol=1e-9)
    keys = ["coords", "nu", "tau", "y", "ee_rotation", "orientation_error_rad", "orientation_relaxation"]
    for key in keys + (["nu_cmd"] if actuation == "velocity" else []):
        _close(b[key], a[key], RUN_RTOL, key)
    assert np.array_equal(a["limited"], b["limited"])
    assert a["orientation_error_rad"][0] > 0.1 > a["orientation_error_rad"][-1]  # the axis is brought up


def test_the_oriented_kernels_refuse_what_they_cannot_compute(tiago, rng):
    """The twins raise what the references raise for a path without target orientation; the kernels refuse the
    law's call without the task's target once a task is set, and a task of another number of rows."""
    dyn = ReducedDynamics(tiago, "full")
    python_law = WholeBodyController(dyn, (0.4, 0.05), ee_dims=3, orientation=_task("full"))
    model = NativeModel(tiago, dyn.S)
    native_law = NativeWholeBodyLaw(python_law, model)
    coords = random_coords(tiago, rng)
    q, nu = tiago.configuration(coords), np.zeros(tiago.n_nu)
    plain = PathSample(np.zeros(3), np.zeros(3), np.zeros(3))
    for law in (python_law, native_law):
        with pytest.raises(InputError, match="gives no target orientation"):
            law.compute(q, nu, plain, coords)
    with pytest.raises(ValueError, match="whole_body_oriented"):
        model.whole_body(q, nu, coords, np.zeros(3), np.zeros(3), np.zeros(3))
    with pytest.raises(ValueError, match="rotation must have 9 entries"):
        model.whole_body_oriented(q, nu, coords, np.zeros(3), np.zeros(3), np.zeros(3),
                                  OrientationSample(np.eye(2), np.zeros(3), np.zeros(3)))  # fmt: skip
    model.set_orientation(_task("axis"))  # unsets the law, made for 3 rows
    with pytest.raises(InputError, match="whole-body law is not set"):
        model.whole_body_oriented(q, nu, coords, np.zeros(3), np.zeros(3), np.zeros(3),
                                  OrientationSample(np.eye(3), np.zeros(3), np.zeros(3)))  # fmt: skip
    with pytest.raises(InputError, match="need their gains"):
        model.set_whole_body_law(3, np.eye(5), np.eye(5), 1.0, 1.0, np.zeros(tiago.n_arm), tiago.arm_v_indices,
                                 None, 0.01, True)  # fmt: skip
    with pytest.raises(InputError, match="kp_o must have 4 entries"):
        model.set_whole_body_law(3, np.eye(5), np.eye(5), 1.0, 1.0, np.zeros(tiago.n_arm), tiago.arm_v_indices,
                                 None, 0.01, True, 1.0, (np.eye(3), np.eye(3)))  # fmt: skip
    velocity = VelocityCoordinationLaw(dyn, (0.4, 0.05), ee_dims=3, orientation=_task("full"))
    limited = LimitedVelocityLaw(velocity, urdf_limits(tiago))
    twin = NativeLimitedVelocityLaw(limited, model)  # sets the model's task to its own
    model.set_orientation(_task("axis"))
    with pytest.raises(ValueError, match="VelocityQp has 3 orientation rows, the robot's task 2"):
        twin.compute(q, nu, PathSample(np.zeros(3), np.zeros(3), np.zeros(3), _moving_target(rng, np.eye(3), 0.1)),
                     coords)  # fmt: skip
