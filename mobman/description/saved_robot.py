"""A robot saved beside a run's log, and rebuilt from it: the URDF text and the loader's choices.

:meth:`mobman.sim.results.SimulationResult.save` stores :func:`robot_entries` in the log's ``.npz`` (entries under
:data:`ROBOT_KEY_PREFIX`, which are not log fields); :meth:`~mobman.sim.results.SimulationResult.load` gives them to
:func:`robot_from_entries`, so that a loaded result's limits can be checked against its own robot.
"""

from __future__ import annotations

import json
from collections.abc import Mapping

import numpy as np

from mobman.core.model import MobileManipulator
from mobman.description.loader import load_urdf
from mobman.errors import MobmanError, RecordError

#: Prefix of the ``.npz`` entries that hold the robot (not log fields).
ROBOT_KEY_PREFIX = "robot__"
_URDF, _CHOICES = f"{ROBOT_KEY_PREFIX}urdf", f"{ROBOT_KEY_PREFIX}choices"


def robot_entries(robot: MobileManipulator) -> dict[str, np.ndarray]:
    """The ``.npz`` entries that rebuild ``robot``: its URDF text and the loader's arguments (as JSON text)."""
    choices = {
        "name": robot.name,
        "wheel_joints": [robot.drive.right_joint, robot.drive.left_joint],
        "arm_joints": list(robot.arm_joint_names),
        "end_effector_frame": robot.end_effector_frame,
        "wheel_radius_m": robot.drive.wheel_radius_m,
        "locked_configuration": dict(robot.locked_joints),
        "package_dirs": list(robot.package_dirs),
    }
    return {_URDF: np.array(robot.urdf_xml), _CHOICES: np.array(json.dumps(choices))}


def robot_from_entries(entries: Mapping[str, np.ndarray], where: str) -> MobileManipulator:
    """The robot that :func:`robot_entries` saved; ``where`` (the file) names it in the errors.

    Raises:
        MobmanError: the entries are missing (a log saved without its robot).
        RecordError: they are malformed. The loader's own errors (:class:`mobman.errors.ModelError`) pass through,
            e.g. when the meshes have moved since the run.
    """
    if _URDF not in entries or _CHOICES not in entries:
        raise MobmanError(f"{where} holds no robot (it was saved without one): set result.robot to the run's robot")
    try:
        c = json.loads(str(entries[_CHOICES]))
        wheels, arm = (str(j) for j in c["wheel_joints"]), tuple(str(j) for j in c["arm_joints"])
        frame, radius, name = str(c["end_effector_frame"]), float(c["wheel_radius_m"]), str(c["name"])
        locked = {str(k): float(v) for k, v in c["locked_configuration"].items()}
        dirs = tuple(str(p) for p in c["package_dirs"])
        right, left = wheels
    except (ValueError, KeyError, TypeError, AttributeError) as exc:
        raise RecordError(f"{where}: the saved robot is malformed ({exc!r})") from None
    return load_urdf(
        str(entries[_URDF]),
        wheel_joints=(right, left),
        arm_joints=arm,
        end_effector_frame=frame,
        wheel_radius=radius,
        locked_configuration=locked,
        package_dirs=dirs,
        name=name,
    )
