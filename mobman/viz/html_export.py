"""A scene as MeshCat's self-contained HTML page.

The HTML comes from MeshCat's own machinery: a temporary MeshCat server is
started, the scene and a :class:`meshcat.animation.Animation` are sent to it,
:meth:`meshcat.Visualizer.static_html` returns the page, and the server
process is killed again, also when anything fails. mobman then adds a title, the
camera's target, a legend (what each line is, in its colour, and the simulated time
shown) and a caption.
"""

from __future__ import annotations

import contextlib
import html
import io
import json
import uuid
from collections.abc import Iterator
from typing import Any

import meshcat
import numpy as np
import zmq
from meshcat.animation import Animation, AnimationClip, AnimationTrack

from mobman._types import FloatArray
from mobman.errors import MobmanError
from mobman.viz.scene import CAMERA_FOV_DEG, CAMERA_TARGET_NODE, CLOCK_NODE, Scene

_SERVER_TIMEOUT_MS = 120_000  # [ms] longest wait for one answer of the MeshCat server
#: MeshCat's camera node (absolute scene path); its position is animated.
CAMERA_PATH = "/Cameras/default/rotated/<object>"
#: MeshCat's own world axes at the origin (three.js AxesHelper: x red, y green, z blue), as the legend names them.
WORLD_AXES_COLOURS = (("x", 0xFF0000), ("y", 0x00FF00), ("z", 0x0000FF))


def scene_html(scene: Scene, title: str) -> str:
    """The self-contained page showing ``scene``, with ``title`` (e.g. the robot's name) on its tab and legend."""
    return _decorate(render_static_html(scene), title, scene)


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
    """Give an object, its geometry and its material ids derived from the scene path.

    MeshCat draws them from the clock; derived ids make the same run export byte-identical pages.
    """
    materials = getattr(obj, "materials", None) or [getattr(obj, "material", None)]
    elements = [("object", obj), ("geometry", getattr(obj, "geometry", None))]
    elements += [("material" if k == 0 else f"material{k}", m) for k, m in enumerate(materials)]
    for part, element in elements:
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
        clip = _clip(scene.speed, key_times, positions)
        clip.tracks["quaternion"] = AnimationTrack("quaternion", "quaternion", key_times.tolist(), quats.tolist())
        animation.clips[vis[path].path] = clip
    # the camera node lives in three.js's frame (y up): world (x, y, z) is (x, z, -y) there
    camera = scene.camera_positions[:, [0, 2, 1]] * [1.0, 1.0, -1.0]
    animation.clips[vis[CAMERA_PATH].path] = _clip(scene.speed, scene.key_times, camera)
    animation.clips[vis[CAMERA_TARGET_NODE].path] = _clip(scene.speed, scene.key_times, scene.camera_targets)
    clock = np.zeros((len(scene.key_times), 3))
    clock[:, 0] = scene.key_times
    animation.clips[vis[CLOCK_NODE].path] = _clip(scene.speed, scene.key_times, clock)
    vis.set_animation(animation, play=True, repetitions=1)  # plays once when the page opens


def _clip(speed: float, key_times: FloatArray, positions: FloatArray) -> AnimationClip:
    """A clip with one position track: ``positions`` (K, 3) at ``key_times`` (K,) [s of simulated time].

    It plays at ``speed`` (three.js divides key times by the clip's fps).
    """
    clip = AnimationClip(fps=speed)
    clip.tracks["position"] = AnimationTrack("position", "vector3", key_times.tolist(), positions.tolist())
    return clip


def render_static_html(scene: Scene) -> str:
    """MeshCat's static page of ``scene``, from a server started and stopped for it."""
    with _meshcat_server() as vis:
        try:
            send_scene(vis, scene)
            page: str = vis.static_html()
        except zmq.ZMQError as exc:
            raise MobmanError(f"the MeshCat server did not answer: {exc}") from exc
    return page


# Aims the viewer's orbit controls at the animated target node whenever the animation moves it (so the
# user can still pan when it is paused), and shows the clock node's x as the simulated time.
_JS = """
<script>
(() => {
  const camera = JSON.parse(document.getElementById("mobman-camera").textContent);
  const three = (p) => [p[0], p[2], -p[1]];  // world (z up) -> three.js (y up)
  viewer.controls.target.set(...three(camera.target));
  viewer.camera.position.set(...three(camera.position));
  viewer.camera.far = camera.far;
  viewer.controls.update();
  const aim = viewer.scene_tree.find(["meshcat", "%(target)s"]).object.position;
  const clock = viewer.scene_tree.find(["meshcat", "%(clock)s"]).object.position;
  const shown = document.getElementById("mobman-time");
  let aimed = null;
  const render = viewer.render.bind(viewer);
  viewer.render = () => {
    if (viewer.animator.actions.length > 0 && (aimed === null || !aim.equals(aimed))) {
      aimed = aim.clone();
      viewer.controls.target.set(aim.x, aim.z, -aim.y);
    }
    shown.textContent = "t = " + clock.x.toFixed(2) + " s";
    render();
  };
  viewer.set_dirty();
})();
</script>
"""
_BOX = (
    "position: absolute; left: 8px; padding: 4px 7px; font: 12px sans-serif; color: #fff; "
    "background: rgba(0, 0, 0, 0.5); border-radius: 3px; pointer-events: none;"
)


def _swatch(colour: int, loop: bool = False, style: str = "line") -> str:
    """A small sample of a line drawn in ``colour`` (0xRRGGBB).

    A bar, a box outline for ``loop``, a dashed bar for ``style`` ``"dashed"``, a thick bar for ``"rod"``.
    """
    hex_colour = f"#{colour:06x}"
    if loop:
        shape = f"width: 10px; height: 6px; border: 2px solid {hex_colour}"
    elif style == "dashed":
        shape = f"width: 16px; height: 0; border-top: 3px dashed {hex_colour}"
    elif style == "rod":
        shape = f"width: 16px; height: 6px; background: {hex_colour}; border-radius: 3px"
    else:
        shape = f"width: 16px; height: 3px; background: {hex_colour}"
    return (
        f'<span class="mobman-swatch" data-colour="{hex_colour}" style="display: inline-block; {shape}; '
        'margin: 0 6px 2px 0; vertical-align: middle"></span>'
    )


def _legend(title: str, scene: Scene) -> str:
    """The legend box: title, duration, the simulated time shown, and every line in its colour."""
    rows = [
        '<div class="mobman-entry">'
        + "".join(_swatch(c, entry.loop, entry.style) for c in (entry.colour, *entry.more_colours))
        + f"{html.escape(entry.label)}</div>"
        for entry in sorted(scene.legend, key=lambda e: e.loop)  # paths first, then the outline
    ]
    axes = "".join(_swatch(colour) for _, colour in WORLD_AXES_COLOURS)
    names = ", ".join(name for name, _ in WORLD_AXES_COLOURS)
    rows.append(f'<div class="mobman-entry">{axes}world axes at the origin ({names})</div>')
    return (
        f'<div id="mobman-legend" style="{_BOX} top: 8px; line-height: 17px">'
        f'<div id="mobman-title" style="font-weight: bold">{html.escape(title)}</div>'
        f'<div>{scene.duration_s:.3g} s of motion; <span id="mobman-time">t = 0.00 s</span></div>'
        f"{''.join(rows)}</div>"
    )


def _decorate(page: str, title: str, scene: Scene) -> str:
    """Tab title, the camera's first target and position, the legend, and a caption saying how to play."""
    page = page.replace("<title>MeshCat</title>", f"<title>{html.escape(f'{title}: mobman animation')}</title>", 1)
    distance = float(np.linalg.norm(scene.camera_positions - scene.camera_targets, axis=1).max())
    camera = {
        "target": [round(float(v), 6) for v in scene.camera_targets[0]],
        "position": [round(float(v), 6) for v in scene.camera_positions[0]],
        "far": max(100.0, round(4.0 * distance, 3)),
        "fov_deg": CAMERA_FOV_DEG,
    }
    caption = html.escape(
        f"{scene.frame_count} frames, played once at {scene.speed:g}x real time on opening; replay or scrub: "
        "Open Controls > Animations > default. While it plays the camera moves with the robot; pause to orbit."
    )
    extra = (
        f'\n<script id="mobman-camera" type="application/json">{json.dumps(camera)}</script>\n'
        f"{_legend(title, scene)}\n"
        f'<div id="mobman-caption" style="{_BOX} bottom: 8px">{caption}</div>\n'
        f"{_JS % {'clock': CLOCK_NODE, 'target': CAMERA_TARGET_NODE}}"
    )
    head, sep, tail = page.rpartition("</body>")
    if not sep:
        return page + extra
    return head + extra + sep + tail
