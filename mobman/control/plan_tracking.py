"""Pr on a planned motion: the shift of Pr's commanded acceleration that makes eq. (23) track the plan.

Without a plan Pr's commanded acceleration is eq. (23) on the end effector's (x, y), y_e, with the feedforward f a_e:

    a_r = f a_e + Kd_r (y_e' - y_r') + Kp_r (y_e - y_r)

(:mod:`mobman.control.whole_body`). With Pr's planned position, velocity and acceleration (p, p', p'';
:class:`mobman.core.platform_plan.PlatformSample`, from :mod:`mobman.planning`) it is eq. (23) on the plan,

    a_r = p'' + Kd_r (p' - y_r') + Kp_r (p - y_r),

that is the law's a_r plus

    Delta a_r = p'' - f a_e + Kd_r (p' - y_e') + Kp_r (p - y_e)                                         (P5)

which the law adds through its decoupling inverse as it adds the detour's (:mod:`mobman.control.detour`; the detour is
off while a plan leads). The end effector keeps its own rows: the arm absorbs p - y_e, as it absorbs the detour's
delta.

At velocity level (:mod:`mobman.control.velocity`) Pr's commanded velocity v_r becomes the plan's with Pr's error on
it decaying at K_r, v_r = p' + K_r (p - y_r), that is the law's v_r plus

    Delta v_r = p' + K_r (p - y_r) - v_r                                                                (P6)

and on a robot that follows its commands e_p' = -K_r e_p for e_p = p - y_r. The law's arm_leads integral is held
while a plan leads (it would wind up on y_e - y_r, which the plan leaves open).
"""

from __future__ import annotations

import numpy as np

from mobman._types import FloatArray
from mobman.control.decoupling import pr_input_shift
from mobman.control.gains import commanded_acceleration, compact_gain
from mobman.control.velocity import VelocityCommand, VelocityCoordinationLaw
from mobman.control.whole_body import WholeBodyController
from mobman.core.outputs import OutputState
from mobman.core.platform_plan import PlatformSample


def planned_pr_shift(
    kp_r: FloatArray,
    kd_r: FloatArray,
    plan: PlatformSample,
    ee_xy_m: FloatArray,
    ee_xy_rate_m_s: FloatArray,
    feedforward_m_s2: FloatArray,
) -> FloatArray:
    """Delta a_r of (P5) [m/s^2], (2,): ``feedforward_m_s2`` is f a_e's (x, y); y_e, y_e' the end effector's (x, y)."""
    zero = np.zeros(2)
    acceleration = plan.acceleration - feedforward_m_s2
    return commanded_acceleration(
        kp_r, kd_r, plan.position - ee_xy_m, plan.velocity - ee_xy_rate_m_s, acceleration, zero, zero
    )


def planned_input_shift(
    law: WholeBodyController, state: OutputState, v_cmd: FloatArray, plan: PlatformSample
) -> FloatArray:
    """The change of ``law``'s u* that makes Pr follow ``plan``: Delta a_r of (P5) through its decoupling inverse.

    ``state``: the outputs at this period; ``v_cmd``: the law's commanded output accelerations (the end effector's
    first).
    """
    shift = planned_pr_shift(
        compact_gain(law.kp_r), compact_gain(law.kd_r), plan, state.y[:2], state.y_dot[:2],
        law.pr_feedforward * v_cmd[:2],
    )  # fmt: skip
    return pr_input_shift(law.solver, state.phi, law.dims, shift)


def planned_rate_shift(law: VelocityCoordinationLaw, free: VelocityCommand, plan: PlatformSample) -> FloatArray:
    """The change of the velocity ``law``'s command ``free`` that makes Pr follow ``plan``: (P6) through Phi^#W."""
    d = law.dims
    y_r, v_r = free.outputs.y[d : d + 2], free.output_velocity[d : d + 2]
    shift = plan.velocity + law.gains.reference_point_per_s * (plan.position - y_r) - v_r
    return pr_input_shift(law.solver, free.outputs.phi, d, shift)
