"""TIAGo's drives: how the velocity interface's runs depend on the armature, which PAL Robotics does not publish.

TIAGo's figure-eight at 1 m/s on MuJoCo under its URDF limits and its base profile, the law at 100 Hz with 20 ms on
the command path, on TIAGo's drive profile with every armature scaled (0.1 is refused: one PI per joint is then
unstable at 1 kHz). Prints one line per scale: the true end effector's RMS error after 2 s, the largest true joint
rate over its limit, and the commands the emulated base controller changed.

    python examples/drive_sensitivity.py
"""

import warnings

import numpy as np

import mobman
from mobman.description.base_profile import tiago_base_profile
from mobman.description.drive_profile import tiago_drive_profile
from mobman.description.limits import urdf_limits
from mobman.errors import InputError
from mobman.sim.actuation import ActuationOptions

warnings.simplefilter("ignore")  # the runs' warnings are not what this script measures
for scale in (0.1, 0.3, 1.0, 3.0):
    drives = tiago_drive_profile().scaled(scale)
    actuation = ActuationOptions(mode="velocity", base_profile=tiago_base_profile(), command_period=10,
                                 delay_periods=20, drives=drives)  # fmt: skip
    spec = mobman.named_spec("tiago", "figure8", speed_m_s=1.0, duration_s=8.0, limits="urdf", plant="mujoco",
                             actuation=actuation)  # fmt: skip
    try:
        result = mobman.simulate(spec)
    except InputError as exc:
        print(f"armature x{scale:g}: refused: {exc}")
        continue
    late = result.t >= 2.0
    error = np.linalg.norm(result["ee"] - result["ee_des"], axis=1)[late]
    rate = np.abs(result["nu"]) / urdf_limits(result.robot).joints.arrays()[1]
    print(f"armature x{scale:g}: end effector {1e3 * np.sqrt(np.mean(error**2)):.2f} mm RMS after 2 s, "
          f"true rate at most {rate.max():.3f} of its limit, base controller changed "
          f"{int(result['base_limited'].sum())} commands")  # fmt: skip
