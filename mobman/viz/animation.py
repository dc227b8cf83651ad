"""MeshCat animations of a mobile manipulator's motion, exported as self-contained HTML.

The page shows the robot's visual geometry (URDF primitives and STL, Collada or
OBJ meshes, in their URDF colours), MeshCat's ground grid, and optionally the
end effector's desired path, any number of logged point traces and the
platform's footprint outline and, for a run that holds the hand's orientation, the hand's
frame and its target frame, with a legend that names each line in its colour and shows
the simulated time. The camera looks at the whole motion from the arm's side. It is one
file: the MeshCat viewer's JavaScript and every mesh are embedded, nothing is fetched when
it is opened.

Every geometry is sent once; the animation carries one position and one
orientation track per moving joint (Pinocchio's ``data.oMi`` after
``forwardKinematics``), so a node's world pose is exactly Pinocchio's
``oMg`` of its geometry (``updateGeometryPlacements``) composed with MeshCat's
shape convention (cylinders along y, not z).

This module is the public API. The work is done, one concern each, by
:mod:`mobman.viz.checks` (inputs), :mod:`mobman.viz.tracks` (frames and joint poses),
:mod:`mobman.viz.meshes` (visual geometry as MeshCat objects), :mod:`mobman.viz.scene`
(the scene tree, lines and camera), :mod:`mobman.viz.hand_frames` (the hand's and the target's
frames) and :mod:`mobman.viz.html_export` (the MeshCat server and
the page).

Missing mesh files are an error (:class:`mobman.errors.ModelError` naming the
file), never silently replaced.
"""

from __future__ import annotations

import html
import os
from collections.abc import Mapping, Sequence
from pathlib import Path
from typing import Any

import numpy as np
import pinocchio as pin

from mobman.core.model import MobileManipulator
from mobman.description.obstacles import Obstacle
from mobman.errors import InputError, MobmanError
from mobman.sim.results import SimulationResult
from mobman.viz.checks import check_output_path, check_points, check_traces, check_trajectory, positive
from mobman.viz.geometry import visual_model
from mobman.viz.hand_frames import HandFrames, add_hand_frames, check_hand_frames, run_hand_frames
from mobman.viz.html_export import scene_html
from mobman.viz.scene import (
    DESIRED_PATH_COLOUR,
    MAX_LINE_POINTS,
    OUTLINE_COLOUR,
    TRACE_COLOURS,
    TRACE_LABELS,
    build_scene,
    trace_colours,
)
from mobman.viz.tracks import DEFAULT_FPS, frame_indices

__all__ = [
    "DEFAULT_FPS",
    "DESIRED_PATH_COLOUR",
    "MAX_LINE_POINTS",
    "OUTLINE_COLOUR",
    "TRACE_COLOURS",
    "TRACE_LABELS",
    "HandFrames",
    "animation_html",
    "display_run",
    "export_html",
    "export_run_html",
    "frame_indices",
    "notebook_display",
    "run_animation_inputs",
    "trace_colours",
]


def export_html(
    robot: MobileManipulator,
    times_s: Any,
    q_trajectory: Any,
    path: str | os.PathLike[str],
    *,
    fps: float = DEFAULT_FPS,
    desired_path: Any = None,
    traces: Mapping[str, Any] | None = None,
    platform_outline: bool = True,
    speed: float = 1.0,
    title: str | None = None,
    obstacles: Sequence[Obstacle] = (),
    hand_frames: HandFrames | None = None,
) -> Path:
    """Write the animation of ``q_trajectory`` to a self-contained HTML file.

    Args:
        robot: the mobile manipulator whose visual geometry is drawn.
        times_s: (N,) strictly increasing sample times [s], N >= 2 (e.g. a 1 kHz log).
        q_trajectory: (N, robot.nq) Pinocchio configurations, one per sample.
        path: the HTML file to write (its directory must exist; an existing file is replaced).
        fps: animation frames per second of simulated time [1/s]; the samples
            nearest to ``t0 + k / fps`` are shown, and always the last one.
        desired_path: optional (M, 3) world points [m], drawn as one line.
        traces: optional name -> (N, 3) world points [m] aligned with ``times_s``,
            one line each, each in its own colour (see :func:`trace_colours`).
        platform_outline: draw the platform footprint as a rectangle that moves
            with the platform.
        speed: playback speed [1]: 1 is real time, 2 twice as fast.
        title: heading of the legend and the page (default: the robot's name).
        obstacles: obstacles of a world (:class:`mobman.description.obstacles.World`), drawn as grey
            cylinders and boxes of their height at ``obstacles/obstacle_<i>``.
        hand_frames: optional poses of the hand and of its target, aligned with ``times_s``
            (:class:`mobman.viz.hand_frames.HandFrames`), drawn as two small animated triads (x red, y green,
            z blue; the target's dashed, at the target position), with the tool axis as a rod in both when given.

    Returns:
        The path of the written file.

    Raises:
        InputError: invalid trajectory, points, hand frames, ``fps`` or ``speed``.
        ModelError: a mesh file of the robot cannot be read (the message names it).
        MobmanError: the file cannot be written (the message names it), or the
            MeshCat server failed.
    """
    out = Path(path).expanduser()
    check_output_path(out)
    text = animation_html(
        robot,
        times_s,
        q_trajectory,
        fps=fps,
        desired_path=desired_path,
        traces=traces,
        platform_outline=platform_outline,
        speed=speed,
        title=title,
        obstacles=obstacles,
        hand_frames=hand_frames,
    )
    try:
        out.write_text(text, encoding="utf-8")
    except OSError as exc:
        raise MobmanError(f"cannot write the animation to {out}: {exc.strerror or exc}") from None
    return out


def animation_html(
    robot: MobileManipulator,
    times_s: Any,
    q_trajectory: Any,
    *,
    fps: float = DEFAULT_FPS,
    desired_path: Any = None,
    traces: Mapping[str, Any] | None = None,
    platform_outline: bool = True,
    speed: float = 1.0,
    title: str | None = None,
    obstacles: Sequence[Obstacle] = (),
    hand_frames: HandFrames | None = None,
) -> str:
    """The self-contained HTML page of the animation, as text. Arguments as in :func:`export_html`."""
    times, q = check_trajectory(robot, times_s, q_trajectory)
    fps_value = positive("fps", fps)
    speed_value = positive("speed", speed)
    desired = None if desired_path is None else check_points("desired_path", desired_path, None)
    trace_points = check_traces(traces, len(times))
    frames = check_hand_frames(hand_frames, len(times))
    indices = frame_indices(times, fps_value)
    geom_model = visual_model(robot)
    scene = build_scene(
        robot, geom_model, times, q, indices, speed_value, desired, trace_points, platform_outline, tuple(obstacles)
    )
    if frames is not None:
        add_hand_frames(scene, frames, times, indices)
    return scene_html(scene, robot.name if title is None else str(title))


def notebook_display(
    robot: MobileManipulator, times_s: Any, q_trajectory: Any, *, height_px: int = 480, **kwargs: Any
) -> Any:
    """An ``IPython.display.HTML`` showing the animation in an ``<iframe srcdoc=...>`` (no server needed).

    ``height_px`` is the frame's height [px]; the other keyword arguments are
    those of :func:`animation_html`.
    """
    from IPython.display import HTML  # meshcat depends on IPython

    if not isinstance(height_px, int) or isinstance(height_px, bool) or height_px <= 0:
        raise InputError(f"height_px must be a positive integer, got {height_px!r}")
    page = animation_html(robot, times_s, q_trajectory, **kwargs)
    srcdoc = html.escape(page, quote=True)
    return HTML(
        f'<div style="height: {height_px}px; width: 100%; overflow: hidden; resize: both">'
        f'<iframe srcdoc="{srcdoc}" style="width: 100%; height: 100%; border: none"></iframe></div>'
    )


def run_animation_inputs(result: SimulationResult) -> dict[str, Any]:
    """Keyword arguments of :func:`export_html` for a simulated run.

    They are the robot, times, configurations, the desired end-effector path, the traces of Pr, the end effector and Pc
    (planar traces are drawn at the end effector's height, Pc on the ground), the run's title (robot and path, from its
    record's :class:`mobman.sim.record.RunLabel`), the obstacles of its world and, for a run with an orientation task,
    the hand's and the target's frames (with the tool axis of an ``"axis"`` task).
    """
    robot = result.rebuilt_robot()
    ee_height = _end_effector_height(robot)
    traces: dict[str, Any] = {}
    for key in ("pr", "ee", "pc"):
        if key in result.log:
            v = result.log[key]
            height = 0.002 if key == "pc" else ee_height
            traces[key] = np.column_stack([v[:, :2], np.full(len(v), height)]) if v.shape[1] == 2 else v
    desired = result.log.get("ee_des")
    if desired is not None and desired.shape[1] == 2:
        desired = np.column_stack([desired, np.full(len(desired), ee_height)])
    label = result.info.label if result.info is not None else None
    title = str((label.title or label.case or "") if label is not None else "")
    if robot.name not in title:
        title = f"{robot.name}: {title}" if title else robot.name
    world = result.world
    return {
        "robot": robot,
        "times_s": result.t,
        "q_trajectory": result.log["q"],
        "desired_path": desired,
        "traces": traces,
        "title": title,
        "obstacles": world.obstacles if world is not None else (),
        "hand_frames": run_hand_frames(result.log, result.info.orientation if result.info is not None else None),
    }


def export_run_html(
    result: SimulationResult, path: str | os.PathLike[str], *, fps: float = DEFAULT_FPS, speed: float = 1.0
) -> Path:
    """Write a self-contained MeshCat animation of a simulated run to ``path`` (see :func:`export_html`)."""
    return export_html(path=path, fps=fps, speed=speed, **run_animation_inputs(result))


def display_run(result: SimulationResult, *, fps: float = DEFAULT_FPS, speed: float = 1.0, height_px: int = 480) -> Any:
    """The animation of :func:`export_run_html`, inline in a Jupyter notebook (no server needed)."""
    return notebook_display(fps=fps, speed=speed, height_px=height_px, **run_animation_inputs(result))


def _end_effector_height(robot: MobileManipulator) -> float:
    """Height [m] of the end effector at the robot's neutral configuration, where planar traces are drawn."""
    data = robot.model.createData()
    pin.framesForwardKinematics(robot.model, data, pin.neutral(robot.model))
    return float(data.oMf[robot.end_effector_frame_id].translation[2])
