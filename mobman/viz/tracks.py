"""The animation's time line: which samples become frames, and the joint poses at those frames."""

from __future__ import annotations

import math
from typing import Any

import numpy as np
import pinocchio as pin

from mobman._types import FloatArray, IntArray
from mobman.viz.checks import check_times, positive

#: Animation frames per second of simulated time.
DEFAULT_FPS = 30.0


def frame_indices(times_s: Any, fps: float = DEFAULT_FPS) -> IntArray:
    """Indices of the samples shown as animation frames.

    For k = 0, 1, ... the sample nearest to ``times_s[0] + k / fps`` [s] is
    taken (each sample at most once), and the last sample is always included,
    so the animation ends where the trajectory ends. A 10 s log at 1 kHz
    gives 301 frames at the default 30 fps.
    """
    times = check_times(times_s)
    rate = positive("fps", fps)
    count = int(math.floor(min((times[-1] - times[0]) * rate, 1e12) + 1e-9)) + 1
    if count > 4 * len(times):  # frames far denser than the samples: every sample is a frame
        return np.arange(len(times), dtype=np.int64)
    targets = times[0] + np.arange(count) / rate
    right = np.clip(np.searchsorted(times, targets), 1, len(times) - 1)
    left = right - 1
    nearest = np.where(targets - times[left] <= times[right] - targets, left, right)
    chosen = np.unique(nearest)
    if chosen[-1] != len(times) - 1:
        chosen = np.append(chosen, len(times) - 1)
    return chosen.astype(np.int64)


def joint_poses(model: Any, q: FloatArray, indices: IntArray, joints: list[int]) -> tuple[FloatArray, FloatArray]:
    """World positions (J, K, 3) [m] and orientations (J, K, 4) of the joint frames ``joints``.

    The orientations are (x, y, z, w) quaternions, three.js order; the frames are Pinocchio's ``data.oMi`` after
    ``forwardKinematics`` at the K samples ``indices`` of ``q``. Consecutive quaternions of a joint lie on the same
    hemisphere.
    """
    data = model.createData()
    positions = np.empty((len(joints), len(indices), 3))
    quats = np.empty((len(joints), len(indices), 4))
    for k, i in enumerate(indices):
        pin.forwardKinematics(model, data, q[i])
        for n, jid in enumerate(joints):
            placement = data.oMi[jid]
            positions[n, k] = placement.translation
            quat = pin.Quaternion(placement.rotation).coeffs()  # (x, y, z, w), three.js order
            if k > 0 and float(np.dot(quat, quats[n, k - 1])) < 0.0:
                quat = -quat  # keep consecutive keys on the same hemisphere
            quats[n, k] = quat
    return positions, quats


def frame_positions(model: Any, q: FloatArray, indices: IntArray, frame_id: int) -> FloatArray:
    """World positions (K, 3) [m] of the Pinocchio frame ``frame_id`` at the K samples ``indices`` of ``q``."""
    data = model.createData()
    out = np.empty((len(indices), 3))
    for k, i in enumerate(indices):
        pin.forwardKinematics(model, data, q[i])
        out[k] = pin.updateFramePlacement(model, data, frame_id).translation
    return out


def rotation_matrices(quats: FloatArray) -> FloatArray:
    """Rotation matrices (..., 3, 3) of unit quaternions (..., 4) in (x, y, z, w) order."""
    x, y, z, w = np.moveaxis(np.asarray(quats, dtype=float), -1, 0)
    return np.stack(
        [
            np.stack([1 - 2 * (y * y + z * z), 2 * (x * y - z * w), 2 * (x * z + y * w)], axis=-1),
            np.stack([2 * (x * y + z * w), 1 - 2 * (x * x + z * z), 2 * (y * z - x * w)], axis=-1),
            np.stack([2 * (x * z - y * w), 2 * (y * z + x * w), 1 - 2 * (x * x + y * y)], axis=-1),
        ],
        axis=-2,
    )


def pose_matrix(position: FloatArray, quat: FloatArray) -> FloatArray:
    """The 4x4 homogeneous transform of ``position`` (3,) [m] and ``quat`` (x, y, z, w)."""
    matrix = np.eye(4)
    matrix[:3, :3] = pin.Quaternion(quat[3], *quat[:3]).toRotationMatrix()
    matrix[:3, 3] = position
    return matrix
