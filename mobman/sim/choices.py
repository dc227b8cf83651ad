"""The named choices of a run, one home each: its mode, how limits are handled, which plant is simulated."""

from __future__ import annotations

from typing import Literal, get_args

Mode = Literal["paper", "full"]
#: "paper": the seed's kinematic arm and platform law; "full": the coupled model and the whole-body law.
MODES: tuple[str, ...] = get_args(Mode)
LimitHandling = Literal["qp", "clip"]
#: "qp": the limited law keeps every limit; "clip": the unconstrained law, its torques clipped by the actuators.
LIMIT_HANDLINGS: tuple[str, ...] = get_args(LimitHandling)
PlantKind = Literal["exact", "mujoco", "robot"]
#: The simulated plants: "exact": mobman's reduced dynamics (RK4, wheels that never slip); "mujoco":
#: :mod:`mobman.sim.mujoco`. A run may also drive a "robot" behind the public interface (:mod:`mobman.robot`),
#: given as an object (:class:`mobman.sim.spec.PlantSpec`).
PLANTS: tuple[str, ...] = ("exact", "mujoco")
ROBOT_PLANT = "robot"
#: A world is refused when the platform footprint's signed distance to one of its obstacles at the start pose
#: is below this [m] (0: they overlap).
START_CLEARANCE_MARGIN_M = 0.0
