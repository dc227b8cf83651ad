"""The law block of a full-mode run: the whole-body law, its limited and avoiding forms, and who computes them.

:func:`law_block` builds, from a :class:`mobman.sim.spec.RunSpec`, the whole-body law on the controller's model, the
reference law a run uses (limited by the QP of :mod:`mobman.control.constrained` under the spec's limits, clearances
and base profile) and its implementation (the compiled twin when the backend says so).
"""

from __future__ import annotations

import dataclasses
import math
from typing import Literal

from mobman.backends.native.distances import distance_model
from mobman.backends.native.laws import compiled_law
from mobman.backends.native.model import Backend
from mobman.control.clearance import ClearanceOptions, with_braking_influence
from mobman.control.constrained import LimitedWholeBodyController, LimitOptions
from mobman.control.law import Law
from mobman.control.rows.twist import TwistRows
from mobman.control.servo import DRIVE_LAG_PERIODS
from mobman.control.velocity import VelocityCoordinationLaw, twist_from_wheels
from mobman.control.velocity_qp import LimitedVelocityLaw
from mobman.control.whole_body import CoordinationGains, WholeBodyController
from mobman.core.distances.model import DistanceModel
from mobman.core.distances.options import DistanceOptions
from mobman.core.dynamics import ReducedDynamics
from mobman.core.model import MobileManipulator
from mobman.description.base_profile import BaseProfile
from mobman.description.limits import RobotLimits, no_limits
from mobman.description.obstacles import World
from mobman.sim.actuation import Drive
from mobman.sim.faults import controller_robot
from mobman.sim.options import SimulationOptions
from mobman.sim.plants import Plant
from mobman.sim.spec import RunSpec


def law_block(
    spec: RunSpec, sim_plant: Plant
) -> tuple[
    WholeBodyController, WholeBodyController | LimitedWholeBodyController, Law, ClearanceOptions | None,
    DistanceModel | None,
]:  # fmt: skip
    """The law block of ``spec``: (whole-body law, reference law, its implementation, clearance options, distances).

    The clearance options and the distances are an avoiding run's, or None; the distances are compiled as the
    options' backend says (Python when the plant is), and so is the reference, under the limits and the clearances
    of ``spec`` (:func:`mobman.backends.native.laws.compiled_law`). In velocity mode the reference is the whole-body
    law only, whose parts the velocity law takes with the distances (:func:`mobman.sim.actuation.make_drive`).
    """
    law_spec, opts = spec.law, spec.options
    model_dyn = ReducedDynamics(controller_robot(spec.robot, spec.faults), "full")
    assert law_spec.gains is None or isinstance(law_spec.gains, CoordinationGains)  # check_spec made sure
    controller = WholeBodyController(
        model_dyn, law_spec.reference_point_m, ee_dims=spec.ee_dims(), gains=law_spec.gains,
        preferred_arm_q=law_spec.preferred_arm_q, weight=law_spec.weight, compensation=law_spec.compensation,
        coordination=law_spec.coordination, orientation=law_spec.orientation,
    )  # fmt: skip
    clearance = (law_spec.clearance or ClearanceOptions()) if law_spec.avoids else None
    if clearance is not None and law_spec.planner is not None:  # a plan leads Pr round the obstacles
        clearance = dataclasses.replace(clearance, detour=False)
    backend = law_backend(sim_plant, opts)
    if spec.actuation.mode == "velocity":  # the velocity law (mobman.sim.actuation.make_drive) takes its parts
        distances = None
        profile = spec.actuation.base_profile
        braking = None if profile is None else profile.deceleration_limits()
        if clearance is not None and profile is not None and braking is not None:  # rows met early enough (C5)
            lag_s = DRIVE_LAG_PERIODS / spec.actuation.servo_options().bandwidth_rad_s
            top = max(abs(v) for v in profile.linear.velocity_bounds())
            if math.isfinite(top):
                clearance = with_braking_influence(clearance, top, braking[0], lag_s)
        if clearance is not None:
            assert law_spec.world is not None  # an avoiding run has a world
            distances = clearance_model(controller.robot, law_spec.world, clearance, backend)
        return controller, controller, controller, clearance, distances
    reference = limited_law(
        controller,
        law_spec.limits,
        law_spec.limit_handling,
        law_spec.limit_options,
        opts.dt_s,
        law_spec.world,
        clearance,
        backend,
        spec.actuation.base_profile,
    )  # the reference law; its distances compiled as backend says
    distances = reference.distances if isinstance(reference, LimitedWholeBodyController) else None
    law = compiled_law(reference, backend)  # the implementation, chosen once
    return controller, reference, law, clearance, distances


def law_backend(sim_plant: Plant, opts: SimulationOptions) -> Backend:
    """Who computes the law and its distances: the options' backend, Python when the plant is."""
    return "python" if sim_plant.backend == "python" else opts.backend


def implementation(law: Law, reference: Law, drive: Drive) -> str:
    """Who computed the run's law, "python" or "native" (in velocity mode the drive's, chosen by make_drive)."""
    if drive.mode == "velocity":
        velocity_law = drive.law  # type: ignore[attr-defined]
        return "python" if isinstance(velocity_law, (LimitedVelocityLaw, VelocityCoordinationLaw)) else "native"
    return "python" if law is reference else "native"


def limited_law(
    controller: WholeBodyController,
    limits: RobotLimits | None,
    limit_handling: str,
    limit_options: LimitOptions | None,
    dt_s: float,
    world: World | None,
    clearance: ClearanceOptions | None,
    backend: Backend,
    profile: BaseProfile | None = None,
) -> WholeBodyController | LimitedWholeBodyController:
    """The law a run uses: ``controller`` under ``limits`` and, when it avoids ``world``'s obstacles, its clearances.

    ``limits`` with QP handling. Avoiding (``clearance`` given), the QP holds the clearance rows even without limits,
    its distances compiled as ``backend`` says. With a base ``profile``, its torque-level rows
    (:mod:`mobman.control.rows.twist`). ``controller`` itself when neither applies.
    """
    extra = () if profile is None else (twist_rows(controller, profile, dt_s, "torque"),)
    if world is not None and clearance is not None:
        distances = clearance_model(controller.dynamics.robot, world, clearance, backend)
        return LimitedWholeBodyController(
            controller, limits or no_limits(controller.robot), dt_s=dt_s, options=limit_options,
            distances=distances, clearance=clearance, extra_rows=extra,
        )  # fmt: skip
    if limits is not None and limit_handling == "qp":
        return LimitedWholeBodyController(controller, limits, dt_s=dt_s, options=limit_options, extra_rows=extra)
    return controller


def twist_rows(
    controller: WholeBodyController, profile: BaseProfile, dt_s: float, interface: Literal["velocity", "torque"]
) -> TwistRows:
    """The rows of a base profile (:mod:`mobman.control.rows.twist`) on ``controller``'s wheels."""
    return TwistRows(profile, twist_from_wheels(controller.dynamics), controller.robot.n_nu, dt_s=dt_s,
                     interface=interface)  # fmt: skip


def clearance_model(
    robot: MobileManipulator, world: World, clearance: ClearanceOptions, backend: Backend = "python"
) -> DistanceModel:
    """The distances the avoiding law keeps: ``world``'s obstacles and, unless turned off, the self pairs.

    The self pairs (:mod:`mobman.control.clearance`) unless ``clearance.self_collision`` is False; compiled for
    ``backend`` (:func:`mobman.backends.native.distances.distance_model`).
    """
    options = DistanceOptions(
        influence_m=clearance.influence_m, self_collision=clearance.self_collision,
        arm_influence_m=clearance.arm_influence_m, vertex_band_m=clearance.vertex_band_m,
    )  # fmt: skip
    return distance_model(robot, world.obstacles, options, backend)
