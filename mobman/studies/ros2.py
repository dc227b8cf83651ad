"""The TIAGo runs of mobman's ROS 2 nodes, one spec for each side and for the same run in one process.

:func:`tiago_velocity_spec` is TIAGo through its velocity interface as a real one is commanded: its URDF limits, its
``diff_drive_controller`` profile (``urdf/tiago_base_profile.yaml``) and, on MuJoCo, its drives
(``urdf/tiago_drives.yaml``). The simulated robot of ``mobman ros2 sim`` takes it with a 1 kHz physics period and
the command period of the law (10: 100 Hz); the controller of ``mobman ros2 control`` with the law's rate; the same
run in one process (the reference of the loop through the middleware) with both.
"""

from __future__ import annotations

from mobman.description.base_profile import tiago_base_profile
from mobman.description.drive_profile import tiago_drive_profile
from mobman.description.obstacles import World
from mobman.planning.ocp import PlannerOptions
from mobman.sim.actuation import ActuationOptions
from mobman.sim.choices import PlantKind
from mobman.sim.spec import RunSpec
from mobman.studies.scenarios import named_spec


def tiago_velocity_spec(
    path: str = "circle",
    *,
    speed_m_s: float = 0.3,
    seed: int = 0,
    duration_s: float = 10.0,
    rate_hz: float = 1000.0,
    command_period: int = 1,
    plant: PlantKind = "mujoco",
    orientation: str = "free",
    world: World | None = None,
    planner: PlannerOptions | None = None,
) -> RunSpec:
    """TIAGo on the named ``path`` at ``speed_m_s`` [m/s] through its velocity interface (module docstring).

    ``rate_hz``: the run's period (the physics' for a simulated robot, the law's for a controller); ``command_period``:
    the periods between two of the law's commands; ``plant``: "mujoco" (with TIAGo's drives) or "exact";
    ``orientation``: the hand's, "free", "level" or "fixed" (:mod:`mobman.studies.hand_orientation`); ``world``: the
    obstacles the law keeps clear of; ``planner``: the platform's planner (:mod:`mobman.planning`), or None.
    """
    drives = tiago_drive_profile() if plant == "mujoco" else None
    actuation = ActuationOptions(mode="velocity", base_profile=tiago_base_profile(), drives=drives,
                                 command_period=command_period)  # fmt: skip
    return named_spec("tiago", path, duration_s=duration_s, control_rate_hz=rate_hz, speed_m_s=speed_m_s, seed=seed,
                      limits="urdf", plant=plant, actuation=actuation, progress=False,
                      orientation=orientation, world=world, planner=planner)  # fmt: skip
