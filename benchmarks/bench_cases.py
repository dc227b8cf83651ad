"""The control laws the benchmarks time, built exactly as mobman's simulation loops build them.

Each :class:`LawCase` holds a control law, the arguments of its calls at
states taken from a simulation of the same scenario (so the states are the
ones the law meets in a run), and the *floor*: only the Pinocchio calls the
law needs at that state (crba, nonLinearEffects, forwardKinematics with zero
joint acceleration, computeJointJacobians, updateFramePlacements, and per
output frame getFrameJacobian and getFrameClassicalAcceleration).
"""

from __future__ import annotations

import dataclasses
import math
from collections.abc import Callable, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any
from unittest import mock

import numpy as np
import pinocchio as pin

from mobman._types import FloatArray
from mobman.backends.native import Backend, native_model
from mobman.backends.native.laws import compiled_law
from mobman.backends.paper_mode import PaperModeModel
from mobman.control import Gains, LinearizingController
from mobman.control.constrained import LimitedWholeBodyController, Relaxation
from mobman.control.whole_body import WholeBodyController
from mobman.core.dynamics import ReducedDynamics
from mobman.core.model import MobileManipulator
from mobman.core.outputs import OutputMap, PointOutput, reference_point
from mobman.core.planar_arm import PlanarTwoLinkArm
from mobman.core.preferred import PreferredConfiguration, preferred_configuration
from mobman.description.limits import urdf_limits
from mobman.description.obstacles import load_world
from mobman.description.robots import paper_robot, tiago
from mobman.paths import LinePath
from mobman.sim.results import SimulationResult
from mobman.sim.simulation import Simulation
from mobman.studies.hand_orientation import hand_rotation, orientation_task, oriented_path
from mobman.studies.scenarios import (
    CASE_I,
    PaperCase,
    build_named,
    named_path,
    run_named,
    run_paper_case,
    whole_body_setup,
)

#: Path and speed of the full-mode runs (mobman's ``run_named`` defaults).
FULL_MODE_PATH = "circle"
FULL_MODE_SPEED_M_S = 0.3
#: Path and speed of the limited-law runs: fast enough for TIAGo's URDF limits to bind in parts of the run
#: (wheel and arm rates, efforts), so that the law meets both the shortcut (nothing binds) and the QP.
LIMITED_PATH = "figure8"
LIMITED_SPEED_M_S = 1.0
#: The world of the avoiding-law runs (TIAGo on the full-mode circle): one cylinder on the platform's nominal path,
#: within the clearance rows' influence (0.3 m) from about 4.7 to 6.0 s; Pr's target is moved round it from 1.1 s.
AVOIDING_WORLD = Path(__file__).resolve().parents[1] / "examples" / "world_cylinder.json"
#: Control period of all runs [s] (1 kHz).
CONTROL_PERIOD_S = 1e-3


@dataclass
class LawCase:
    """A control law, the argument tuples of its calls, and the matching floor.

    Attributes:
        name: key in the benchmark's JSON.
        label: one line for the table.
        law: the control law (``compute`` of a controller).
        law_args: one argument tuple per sampled state.
        floor: the raw Pinocchio calls the law needs, ``floor(q, v)``.
        floor_args: ``(q, v)`` per sampled state, the same states as ``law_args``.
        controller: the controller object (for profiling).
        qp_mask: for the limited law, whether the QP was solved at each state (``relaxation.limited``
            of a call at that state); None for the other laws.
        limited_mask: for the avoiding law, ``relaxation.limited`` of a call at each state: the QP was solved
            or Pr's target was moved round an obstacle; None for the other laws.
        stages: parts of the law timed alone at the same states, ``{name: (function, argument tuples)}``.
        extra: further facts for the JSON entry (e.g. how many of ``qp_mask`` differ from the run's log).
    """

    name: str
    label: str
    law: Callable[..., Any]
    law_args: list[tuple[Any, ...]]
    floor: Callable[[FloatArray, FloatArray], None]
    floor_args: list[tuple[FloatArray, FloatArray]]
    controller: Any
    qp_mask: list[bool] | None = None
    limited_mask: list[bool] | None = None
    stages: dict[str, tuple[Callable[..., Any], list[tuple[Any, ...]]]] = dataclasses.field(default_factory=dict)
    extra: dict[str, Any] = dataclasses.field(default_factory=dict)


def output_model(model: pin.Model, outputs: Sequence[PointOutput]) -> tuple[pin.Model, list[int]]:
    """A copy of ``model`` with each output point added as an operational frame, as
    :class:`mobman.core.outputs.OutputMap` does; returns (model, frame ids)."""
    model = pin.Model(model)
    frame_ids = []
    for o in outputs:
        parent = model.frames[model.getFrameId(o.frame)]
        placement = parent.placement * pin.SE3(np.eye(3), np.array(o.offset_m))
        frame_ids.append(
            model.addFrame(pin.Frame(f"bench_{o.name}", parent.parentJoint, placement, pin.FrameType.OP_FRAME))
        )
    return model, frame_ids


def make_floor(dynamics: ReducedDynamics, outputs: Sequence[PointOutput]) -> Callable[[FloatArray, FloatArray], None]:
    """The Pinocchio calls of one control-law evaluation, on a private copy of the controller's model."""
    model, frame_ids = output_model(dynamics.robot.model, outputs)
    data = model.createData()
    zeros = np.zeros(model.nv)
    lwa = pin.LOCAL_WORLD_ALIGNED

    def floor(q: FloatArray, v: FloatArray) -> None:
        pin.crba(model, data, q)
        pin.nonLinearEffects(model, data, q, v)
        pin.forwardKinematics(model, data, q, v, zeros)
        pin.computeJointJacobians(model, data, q)
        pin.updateFramePlacements(model, data)
        for fid in frame_ids:
            pin.getFrameJacobian(model, data, fid, lwa)
            pin.getFrameClassicalAcceleration(model, data, fid, lwa)

    return floor


def sample_indices(n_available: int, n_wanted: int) -> FloatArray:
    """``n_wanted`` indices spread evenly over ``n_available`` logged samples (repeating if too few)."""
    return np.linspace(0, n_available - 1, n_wanted).round().astype(int)


def short_case(duration_s: float) -> PaperCase:
    """The seed's case i with another duration."""
    return dataclasses.replace(CASE_I, duration_s=duration_s)


def paper_mode_case(log: SimulationResult, n_calls: int, *, general: bool = False) -> LawCase:
    """The paper-mode law as :func:`mobman.simulate_paper_mode` calls it in case i: the closed form
    :attr:`mobman.backends.paper_mode.PaperModeModel.law_tuple` on plain floats (state in, torques out).

    Args:
        log: a run of :func:`mobman.studies.scenarios.run_paper_case` (case i), the source of the states.
        n_calls: number of states to sample.
        general: time instead ``LinearizingController.compute``, the same law through Pinocchio (what
            any other output would use).
    """
    robot = paper_robot()
    arm = PlanarTwoLinkArm.from_robot(robot)
    pr = arm.preferred_point_m(-1.0)
    dynamics = ReducedDynamics(robot, "paper")
    platform = dynamics.robot
    point = reference_point(*pr)
    controller: Any
    if general:
        controller = LinearizingController(dynamics, OutputMap(platform, [point], dynamics.S), Gains(4.0, 4.0))
    else:
        controller = PaperModeModel(dynamics, (float(pr[0]), float(pr[1])), Gains(4.0, 4.0))
    path = LinePath((float(pr[0]), float(pr[1])), math.radians(CASE_I.path_angle_deg), CASE_I.speed_m_s)
    to_platform = robot.velocity_index_map(platform)
    law_args: list[tuple[Any, ...]] = []
    floor_args = []
    for i in sample_indices(len(log), n_calls):
        coords = log["coords"][i][to_platform]
        q = platform.configuration_unchecked(coords)
        nu = log["nu"][i].copy()
        target = path.sample(float(log.t[i]))
        if general:
            law_args.append((q, nu, log["ee"][i].copy(), target.velocity, target.acceleration))
        else:
            law_args.append(
                (
                    *(float(c) for c in coords[:3]),
                    *(float(n) for n in nu),
                    tuple(log["ee"][i].tolist()),
                    tuple(target.velocity.tolist()),
                    tuple(target.acceleration.tolist()),
                )
            )
        floor_args.append((q, dynamics.S @ nu))
    return LawCase(
        name="paper_mode_pinocchio" if general else "paper_mode",
        label=(
            "paper robot, paper mode through Pinocchio (LinearizingController, platform-only model, Pr output)"
            if general
            else "paper robot, paper mode as simulated (closed form, PaperModeModel.law_tuple on floats)"
        ),
        law=controller.compute if general else controller.law_tuple,
        law_args=law_args,
        floor=make_floor(dynamics, [point]),
        floor_args=floor_args,
        controller=controller,
    )


def full_mode_case(
    name: str,
    label: str,
    robot: MobileManipulator,
    log: SimulationResult,
    n_calls: int,
    backend: Backend,
    *,
    orientation: str = "free",
) -> LawCase:
    """``WholeBodyController.compute`` as :func:`mobman.simulate_full_mode` calls it for ``run_named``.

    Args:
        name, label: JSON key and table label.
        robot: the robot of the run.
        log: a full-mode run of ``robot`` on the ``circle`` path (:func:`run_full_mode`).
        n_calls: number of states to sample.
        backend: "native" (the whole law in one compiled call, as simulations use it when built) or "python".
        orientation: the hand's orientation (:mod:`mobman.studies.hand_orientation`): "fixed" adds the whole
            rotation's 3 rows (its target the level start orientation) at the same states.
    """
    pref, dims, dynamics, reference = _whole_body_law(robot)
    start = hand_rotation(robot, robot.neutral_coordinates(arm=pref.arm_q))
    task = orientation_task(orientation, start)
    if task is not None:
        reference = WholeBodyController(dynamics, pref.reference_point_m, ee_dims=dims, preferred_arm_q=pref.arm_q,
                                        orientation=task)  # fmt: skip
    controller = compiled_law(reference, backend)
    path = named_path(FULL_MODE_PATH, pref.end_effector_m[:dims].copy(), speed_m_s=FULL_MODE_SPEED_M_S)
    path = oriented_path(path, orientation, task, start)
    law_args, floor_args = [], []
    for i in sample_indices(len(log), n_calls):
        q = log["q"][i].copy()
        nu = log["nu"][i].copy()
        law_args.append((q, nu, path.sample(float(log.t[i])), log["coords"][i].copy()))
        floor_args.append((q, dynamics.S @ nu))
    return LawCase(
        name=name,
        label=label,
        law=controller.compute,
        law_args=law_args,
        floor=make_floor(dynamics, controller.outputs.outputs),
        floor_args=floor_args,
        controller=controller,
    )


def _whole_body_law(
    robot: MobileManipulator,
) -> tuple[PreferredConfiguration, int, ReducedDynamics, WholeBodyController]:
    """The whole-body law as ``run_named`` sets it up: preferred posture, output dims, model, the reference law
    (:func:`mobman.backends.native.laws.compiled_law` gives the implementation a run of a backend uses)."""
    pref = preferred_configuration(robot)
    dims = 2 if robot.arm_is_planar() else 3
    dynamics = ReducedDynamics(robot, "full")
    law = WholeBodyController(
        dynamics,
        pref.reference_point_m,
        ee_dims=dims,
        preferred_arm_q=pref.arm_q,
        compensation="full",
    )
    return pref, dims, dynamics, law


def limited_case(
    name: str, label: str, robot: MobileManipulator, log: SimulationResult, n_calls: int, backend: Backend
) -> LawCase:
    """``LimitedWholeBodyController.compute`` with ``urdf_limits(robot)``, as :func:`mobman.simulate_full_mode`
    calls it for ``run_named(..., limits="urdf")``, at the states of such a run.

    Args:
        name, label: JSON key and table label.
        robot: the robot of the run.
        log: a limited run of ``robot`` on the figure8 path (:func:`run_limited`).
        n_calls: number of states to sample.
        backend: "native" (the law on the compiled kernels, :class:`mobman.backends.native.laws.NativeLimitedLaw`:
            only DAQP's solve in Python) or "python".

    The returned case's ``qp_mask`` says at which states the QP is solved (from one call of the law at
    each state); ``extra["qp_mask_log_mismatches"]`` counts the states where this differs from the
    ``limited`` column of ``log`` (0 when the law replays the run; the Python backend may round a
    row at its bound the other way than the compiled one).
    """
    pref, dims, dynamics, base = _whole_body_law(robot)
    controller = compiled_law(LimitedWholeBodyController(base, urdf_limits(robot), dt_s=CONTROL_PERIOD_S), backend)
    path = named_path(LIMITED_PATH, pref.end_effector_m[:dims].copy(), speed_m_s=LIMITED_SPEED_M_S)
    law_args, floor_args, qp_mask = [], [], []
    mismatches = 0
    for i in sample_indices(len(log), n_calls):
        q = log["q"][i].copy()
        nu = log["nu"][i].copy()
        args = (q, nu, path.sample(float(log.t[i])), log["coords"][i].copy())
        limited = bool(controller.compute(*args).relaxation.limited)
        mismatches += limited != bool(log["limited"][i])
        law_args.append(args)
        floor_args.append((q, dynamics.S @ nu))
        qp_mask.append(limited)
    return LawCase(
        name=name,
        label=label,
        law=controller.compute,
        law_args=law_args,
        floor=make_floor(dynamics, base.outputs.outputs),
        floor_args=floor_args,
        controller=controller,
        qp_mask=qp_mask,
        extra={"qp_mask_log_mismatches": mismatches},
    )


def run_limited(robot_name: str, duration_s: float, backend: Backend = "auto") -> SimulationResult:
    """``run_named(robot_name, "figure8", "full", speed_m_s=1.0, limits="urdf")`` at 1 kHz for ``duration_s``."""
    return run_named(
        robot_name,
        LIMITED_PATH,
        "full",
        duration_s=duration_s,
        speed_m_s=LIMITED_SPEED_M_S,
        backend=backend,
        limits="urdf",
    )


def avoiding_simulation(duration_s: float, backend: Backend = "auto", *, obstacles: bool = True) -> Simulation:
    """TIAGo on the circle at 0.3 m/s under its URDF limits, 1 kHz for ``duration_s``, built by ``build_named``:
    with ``obstacles``, in the world of :data:`AVOIDING_WORLD`, so that its law keeps the obstacle and
    self-collision clearances (the avoiding law); without, the limited law alone (no world)."""
    return build_named(
        "tiago",
        FULL_MODE_PATH,
        "full",
        duration_s=duration_s,
        speed_m_s=FULL_MODE_SPEED_M_S,
        backend=backend,
        limits="urdf",
        world=load_world(AVOIDING_WORLD) if obstacles else None,
    )


def run_avoiding(duration_s: float, backend: Backend = "auto") -> SimulationResult:
    """The avoiding law's run (:func:`avoiding_simulation` with the obstacles), run."""
    return avoiding_simulation(duration_s, backend).run()


def _circle_states(log: SimulationResult, n_calls: int) -> list[tuple[int, tuple[Any, ...]]]:
    """(log index, ``(q, nu, target, coords)``) at ``n_calls`` states spread over ``log``, a run of TIAGo on
    the full-mode circle: the arguments of the law's call at that state, the target sampled as the run does."""
    path = named_path(FULL_MODE_PATH, whole_body_setup("tiago").start_point(), speed_m_s=FULL_MODE_SPEED_M_S)
    return [
        (int(i), (log["q"][i].copy(), log["nu"][i].copy(), path.sample(float(log.t[i])), log["coords"][i].copy()))
        for i in sample_indices(len(log), n_calls)
    ]


def _reference(law: Any) -> LimitedWholeBodyController:
    """The reference law of ``law`` (itself, or the law a compiled twin was built from)."""
    reference = getattr(law, "reference", law)
    assert isinstance(reference, LimitedWholeBodyController)
    return reference


def _qp_solved(law: Any, args: tuple[Any, ...]) -> tuple[Relaxation, bool]:
    """The relaxation of one call of ``law`` (a limited law or its compiled twin) at ``args`` and whether that call
    solved the QP.

    ``relaxation.limited`` of the avoiding law is also True when only Pr's target was moved, so whether the
    QP was solved is read from the relaxation its QP's ``apply`` returns inside the call (patched for
    this one call only; the timed calls run the law untouched).
    """
    qp = law.qp if hasattr(law, "qp") else law.limited
    apply = qp.apply
    solved: list[bool] = []

    def recording(*a: Any, **kw: Any) -> Any:
        out = apply(*a, **kw)
        solved.append(bool(out[2].limited))
        return out

    with mock.patch.object(qp, "apply", recording):
        relaxation = law.compute(*args).relaxation
    return relaxation, solved[0]


def avoiding_case(name: str, label: str, log: SimulationResult, n_calls: int, backend: Backend) -> LawCase:
    """``LimitedWholeBodyController.compute`` with the obstacle and self-collision rows, as the simulation
    :func:`avoiding_simulation` builds it, at the states of ``log`` (a run of :func:`run_avoiding`).

    Args:
        name, label: JSON key and table label.
        log: the avoiding law's run, the source of the states.
        n_calls: number of states to sample.
        backend: "native" (the unconstrained law in one compiled call) or "python".

    The returned case's ``limited_mask`` is ``relaxation.limited`` of one call at each state (the QP was
    solved or Pr's target was moved); ``extra`` counts the states where the QP was solved (``qp_calls``),
    where Pr's target was moved (``detour_calls``), where an obstacle was within the rows' influence
    (``obstacle_states``), and where ``relaxation.limited`` differs from the run's ``limited`` column
    (``limited_mask_log_mismatches``). ``stages["distances"]`` is ``law.distances.evaluate(q, S nu)`` alone.
    """
    law = avoiding_simulation(CONTROL_PERIOD_S, backend).controller
    reference = _reference(law)
    assert law.distances is not None
    dynamics = reference.base.dynamics
    s_matrix = dynamics.S  # as the law evaluates the distances, at v = S nu
    law_args, floor_args, limited_mask = [], [], []
    counts = dict.fromkeys(("qp_calls", "detour_calls", "obstacle_states", "limited_mask_log_mismatches"), 0)
    for i, args in _circle_states(log, n_calls):
        q, v = args[0], s_matrix @ args[1]
        relaxation, solved = _qp_solved(law, args)
        pairs = law.distances.evaluate(q, v).pairs
        counts["qp_calls"] += solved
        counts["detour_calls"] += relaxation.detour_m > 0.0
        counts["obstacle_states"] += any(p.kind != "self" for p in pairs)
        counts["limited_mask_log_mismatches"] += bool(relaxation.limited) != bool(log["limited"][i])
        law_args.append(args)
        floor_args.append((q, v))
        limited_mask.append(bool(relaxation.limited))
    return LawCase(
        name=name,
        label=label,
        law=law.compute,
        law_args=law_args,
        floor=make_floor(dynamics, reference.base.outputs.outputs),
        floor_args=floor_args,
        controller=law,
        limited_mask=limited_mask,
        stages={"distances": (law.distances.evaluate, floor_args)},
        extra=counts,
    )


def avoiding_off_case(name: str, label: str, log: SimulationResult, n_calls: int, backend: Backend) -> LawCase:
    """The limited law without obstacle and self-collision rows (:func:`avoiding_simulation` without
    obstacles) at the states of the avoiding law's run ``log``; ``qp_mask`` says where it solves the QP."""
    law = avoiding_simulation(CONTROL_PERIOD_S, backend, obstacles=False).controller
    reference = _reference(law)
    assert reference.distances is None
    dynamics = reference.base.dynamics
    law_args = [args for _, args in _circle_states(log, n_calls)]
    return LawCase(
        name=name,
        label=label,
        law=law.compute,
        law_args=law_args,
        floor=make_floor(dynamics, reference.base.outputs.outputs),
        floor_args=[(args[0], dynamics.S @ args[1]) for args in law_args],
        controller=law,
        qp_mask=[bool(law.compute(*args).relaxation.limited) for args in law_args],
    )


def run_paper_mode(duration_s: float) -> SimulationResult:
    """The seed's case i in paper mode at 1 kHz for ``duration_s``."""
    return run_paper_case(short_case(duration_s))


def run_full_mode(robot_name: str, duration_s: float, backend: Backend = "auto") -> SimulationResult:
    """``run_named(robot_name, "circle", "full")`` at 1 kHz for ``duration_s``."""
    return run_named(
        robot_name, FULL_MODE_PATH, "full", duration_s=duration_s, speed_m_s=FULL_MODE_SPEED_M_S, backend=backend
    )


def native_available() -> bool:
    """Whether the compiled kernels are built (then simulations use them)."""
    robot = paper_robot()
    return native_model(robot, ReducedDynamics(robot, "full").S, "auto") is not None


def all_law_cases(logs: dict[str, SimulationResult], n_calls: int) -> list[LawCase]:
    """The benchmarked laws, with states from ``logs`` (keys paper_mode, paper_full, tiago_full and,
    for TIAGo's limited law, tiago_limited, for its avoiding law tiago_avoiding).

    The full-mode laws are timed with the compiled kernels when they are built (as simulations run
    them) and, as ``*_python``, without.
    """
    backends: tuple[Backend, ...] = ("native", "python") if native_available() else ("python",)
    cases = [paper_mode_case(logs["paper_mode"], n_calls), paper_mode_case(logs["paper_mode"], n_calls, general=True)]
    for robot_name, robot, what, orientations in (
        ("paper", paper_robot(), "coupled model, EE + Pr", ("free",)),
        ("tiago", tiago(), "torso + 7-DoF arm, EE 3D + Pr", ("free", "fixed")),  # fixed: 3 orientation rows more
    ):
        for orientation in orientations:
            for backend in backends:
                suffix = "" if backend == backends[0] else "_python"
                how = "compiled kernels" if backend == "native" else "Python"
                if orientation == "free":
                    name, label = (
                        f"{robot_name}_full{suffix}",
                        f"{robot.name}, full mode ({how}; WholeBodyController, {what})",
                    )
                else:
                    name = f"{robot_name}_oriented{suffix}"
                    label = f"{robot.name}, full mode with the hand's orientation ({how}; {what} + 3 orientation rows)"
                case = full_mode_case(name, label, robot, logs[f"{robot_name}_full"], n_calls, backend,
                                      orientation=orientation)  # fmt: skip
                cases.append(case)
    if "tiago_limited" in logs:
        cases += _limited_cases(logs["tiago_limited"], n_calls, backends)
    if "tiago_avoiding" in logs:
        cases += _avoiding_cases(logs["tiago_avoiding"], n_calls, backends)
    return cases


def _limited_cases(log: SimulationResult, n_calls: int, backends: Sequence[Backend]) -> list[LawCase]:
    """TIAGo's limited law (figure8 at 1 m/s) with each backend, at the states of ``log``."""
    robot = tiago()
    cases = []
    for backend in backends:
        suffix = "" if backend == backends[0] else "_python"
        cases.append(
            limited_case(
                f"tiago_limited{suffix}",
                f"{robot.name}, limited law ({'compiled kernels' if backend == 'native' else 'Python'}; "
                "LimitedWholeBodyController, urdf_limits, figure8 at 1 m/s)",
                robot,
                log,
                n_calls,
                backend,
            )
        )
    return cases


def _avoiding_cases(log: SimulationResult, n_calls: int, backends: Sequence[Backend]) -> list[LawCase]:
    """TIAGo's avoiding law and, at the same states, the limited law without its obstacle and self-collision
    rows, with each backend, at the states of ``log`` (:func:`run_avoiding`)."""
    cases = []
    for backend in backends:
        suffix = "" if backend == backends[0] else "_python"
        kind = "compiled kernels" if backend == "native" else "Python"
        cases.append(
            avoiding_case(
                f"tiago_avoiding{suffix}",
                f"TIAGo, avoiding law ({kind}; LimitedWholeBodyController with urdf_limits, obstacle and "
                "self-collision rows, circle at 0.3 m/s with examples/world_cylinder.json)",
                log,
                n_calls,
                backend,
            )
        )
        cases.append(
            avoiding_off_case(
                f"tiago_avoiding_off{suffix}",
                f"TIAGo, limited law at the avoiding law's states ({kind}; LimitedWholeBodyController with "
                "urdf_limits, no obstacle or self-collision rows: build_named(..., limits='urdf') without world)",
                log,
                n_calls,
                backend,
            )
        )
    return cases
