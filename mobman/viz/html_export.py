"""A scene as MeshCat's self-contained HTML page.

The HTML comes from MeshCat's own machinery: a temporary MeshCat server is
started, the scene and a :class:`meshcat.animation.Animation` are sent to it,
:meth:`meshcat.Visualizer.static_html` returns the page, and the server
process is killed again, also when anything fails. mobman then adds a title,
the camera framing the motion and a caption.
"""

from __future__ import annotations

import contextlib
import html
import io
import uuid
from collections.abc import Iterator
from typing import Any

import meshcat
import numpy as np
import zmq
from meshcat.animation import Animation, AnimationClip, AnimationTrack

from mobman._types import FloatArray
from mobman.errors import MobmanError
from mobman.viz.scene import Scene

_SERVER_TIMEOUT_MS = 120_000  # [ms] longest wait for one answer of the MeshCat server


def scene_html(scene: Scene, robot_name: str) -> str:
    """The self-contained page showing ``scene``, titled and captioned with ``robot_name``."""
    return _decorate(render_static_html(scene), robot_name, scene)


def _stop_server(vis: Any) -> None:
    """Close the client socket and kill and reap the server process of ``vis``."""
    window = getattr(vis, "window", None)
    socket = getattr(window, "zmq_socket", None)
    if socket is not None:
        with contextlib.suppress(zmq.ZMQError):
            socket.close(linger=0)
    proc = getattr(window, "server_proc", None)
    if proc is None:
        return
    with contextlib.suppress(ProcessLookupError):
        if proc.poll() is None:
            proc.kill()
    proc.wait(timeout=30)
    for stream in (proc.stdout, proc.stderr):
        if stream is not None:
            stream.close()


@contextlib.contextmanager
def _meshcat_server() -> Iterator[Any]:
    """A ``meshcat.Visualizer`` on a server subprocess that is always killed on exit."""
    try:
        with contextlib.redirect_stdout(io.StringIO()):  # Visualizer() prints its URL
            vis = meshcat.Visualizer()
    except (RuntimeError, OSError, zmq.ZMQError) as exc:
        raise MobmanError(f"cannot start the MeshCat server: {exc}") from exc
    try:
        vis.window.zmq_socket.setsockopt(zmq.RCVTIMEO, _SERVER_TIMEOUT_MS)
        vis.window.zmq_socket.setsockopt(zmq.SNDTIMEO, _SERVER_TIMEOUT_MS)
        yield vis
    finally:
        _stop_server(vis)


def _name_elements(path: str, obj: Any) -> None:
    """Give an object, its geometry and its material ids derived from the scene path (MeshCat draws
    them from the clock), so the same run exports byte-identical pages."""
    for part, element in (
        ("object", obj),
        ("geometry", getattr(obj, "geometry", None)),
        ("material", getattr(obj, "material", None)),
    ):
        if element is not None:
            element.uuid = str(uuid.uuid5(uuid.NAMESPACE_URL, f"mobman:{path}:{part}"))


def send_scene(vis: Any, scene: Scene) -> None:
    """Send the objects, their transforms and the animation (played once on opening) to ``vis``."""
    for path, obj in scene.objects:
        _name_elements(path, obj)
        vis[path].set_object(obj)
    for path, matrix in scene.transforms:
        vis[path].set_transform(matrix)
    animation = Animation(default_framerate=scene.speed)
    for path, (key_times, positions, quats) in scene.tracks.items():
        frames = key_times.tolist()
        clip = AnimationClip(fps=scene.speed)  # key times are simulated seconds: played at ``speed``
        clip.tracks["position"] = AnimationTrack("position", "vector3", list(frames), positions.tolist())
        clip.tracks["quaternion"] = AnimationTrack("quaternion", "quaternion", list(frames), quats.tolist())
        animation.clips[vis[path].path] = clip
    vis.set_animation(animation, play=True, repetitions=1)  # plays once when the page opens


def render_static_html(scene: Scene) -> str:
    """MeshCat's static page of ``scene``, from a server started and stopped for it."""
    with _meshcat_server() as vis:
        try:
            send_scene(vis, scene)
            page: str = vis.static_html()
        except zmq.ZMQError as exc:
            raise MobmanError(f"the MeshCat server did not answer: {exc}") from exc
    return page


def _three(p: FloatArray) -> str:
    """A world point (z up) in the viewer's three.js coordinates (y up), as JavaScript arguments."""
    return f"{p[0]:.6g}, {p[2]:.6g}, {-p[1]:.6g}"


def _decorate(page: str, robot_name: str, scene: Scene) -> str:
    """Title, camera framing the motion, and a caption saying how to play."""
    title = html.escape(f"{robot_name}: mobman animation")
    page = page.replace("<title>MeshCat</title>", f"<title>{title}</title>", 1)
    distance = float(np.linalg.norm(scene.camera_position - scene.camera_target))
    caption = html.escape(
        f"{robot_name}: {scene.duration_s:.3g} s, {scene.frame_count} frames, "
        f"played once at {scene.speed:g}x real time on opening; replay or scrub: Open Controls > Animations > default."
    )
    extra = f"""
<script>
viewer.controls.target.set({_three(scene.camera_target)});
viewer.camera.position.set({_three(scene.camera_position)});
viewer.camera.far = {max(100.0, 4.0 * distance):.6g};
viewer.controls.update();
viewer.set_dirty();
</script>
<div id="mobman-caption" style="position: absolute; left: 8px; bottom: 8px; padding: 3px 6px;
 font: 12px sans-serif; color: #fff; background: rgba(0, 0, 0, 0.45); border-radius: 3px;">{caption}</div>
"""
    head, sep, tail = page.rpartition("</body>")
    if not sep:
        return page + extra
    return head + extra + sep + tail
