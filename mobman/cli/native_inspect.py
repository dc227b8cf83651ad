"""``mobman native`` and ``mobman inspect``.

``mobman native`` builds the compiled kernels, or reports the compiler, headers and libraries; ``mobman inspect`` prints
what mobman reads in a URDF, with the loader's warnings.
"""

from __future__ import annotations

import argparse
from typing import Any

from mobman.cli.common import _add_urdf_options, _urdf_robot
from mobman.errors import BuildError, InputError, ModelError


def _inspect(args: argparse.Namespace) -> int:
    import warnings

    if (args.urdf is None) == (args.urdf_file is None):
        raise InputError("give the URDF file once: mobman inspect FILE, or mobman inspect --urdf FILE")
    args.urdf = args.urdf or args.urdf_file
    no_arm = None
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        try:
            robot = _urdf_robot(args)
        except ModelError as exc:
            if "the robot has no arm" not in str(exc):
                raise
            no_arm = exc  # the base alone, shown as the loader sees it; a run needs an arm
            args.end_effector_frame = _root_link(args.urdf)
            robot = _urdf_robot(args)
    print(robot.summary())
    if no_arm is not None:
        from mobman.cli.app import API_FLAGS

        print(f"no arm: {no_arm.spelled(API_FLAGS)}")
    print(f"package directories: {', '.join(robot.package_dirs) or '-'}")
    _print_limits(robot)
    _print_meshes(robot)
    for w in caught:
        print(f"warning: {w.message}")
    return 0


def _root_link(urdf: str) -> str:
    """The root link of the URDF file ``urdf`` (the base's frame, standing in for an end effector)."""
    from mobman.description.urdf_source import parse_urdf_xml, read_urdf_text

    root = parse_urdf_xml(*read_urdf_text(urdf))
    children = {c.get("link") for j in root.findall("joint") if (c := j.find("child")) is not None}
    return next(str(lk.get("name")) for lk in root.findall("link") if lk.get("name") not in children)


def _print_limits(robot: Any) -> None:
    """The URDF limits of the joints of nu: position range, velocity and effort, in each joint's units."""
    from mobman.description.limits import urdf_limits

    j = urdf_limits(robot).joints
    units = robot.actuated_units()
    print("joint limits (URDF; - = none):")
    for name, unit, lo, hi, vel, eff in zip(j.joint_names, units, j.lower, j.upper, j.velocity, j.effort):
        rotary = unit == "N m"
        span = "-" if lo is None and hi is None else f"[{lo:g}, {hi:g}] {'rad' if rotary else 'm'}"
        rate = "-" if vel is None else f"{vel:g} {'rad/s' if rotary else 'm/s'}"
        effort = "-" if eff is None else f"{eff:g} {unit}"
        print(f"  {name}: position {span}, velocity {rate}, effort {effort}")


def _print_meshes(robot: Any) -> None:
    """Whether the visual meshes resolve (the animation needs them), before a run looks for them."""
    from mobman.viz.geometry import visual_model

    try:
        geom = visual_model(robot)
    except ModelError as exc:
        print(f"meshes: not all found ({exc}); give --package-dir, or run with --no-html")
        return
    print(f"meshes: {geom.ngeoms} visual shapes, all found")


def _native(args: argparse.Namespace) -> int:
    from mobman.backends.native import library

    if args.action == "build":
        for path in library.build_all(force=args.force):
            print(path)
        return 0
    try:
        tc = library.find_toolchain()
    except BuildError as exc:
        print(f"compiler: none ({exc})")
        print("library:  not built (no compiler to build it; mobman runs in Python)")
        return 0
    print(f"compiler: {tc.compiler} ({tc.version})")
    print(f"headers:  {', '.join(tc.include_dirs)}")
    for extension in library.EXTENSIONS:
        path = library.library_path(tc, extension)
        state = "built" if path.is_file() else "not built: run `mobman native build`"
        print(f"library:  {path} ({extension.source.name}; {state})")
    return 0


def _add_native_and_inspect(sub: Any) -> None:
    nat = sub.add_parser("native", help="build or inspect the compiled plant (C++ on Pinocchio's headers)")
    nat.add_argument("action", choices=("build", "status"), help="build: compile it if not cached; status: report")
    nat.add_argument("--force", action="store_true", help="rebuild even if a cached library exists")
    nat.set_defaults(func=_native)

    ins = sub.add_parser("inspect", help="print what mobman sees in a URDF")
    ins.add_argument("urdf_file", nargs="?", metavar="FILE", help="path to the URDF file (or --urdf FILE)")
    ins.add_argument("--urdf", metavar="FILE", help="path to the URDF file")
    _add_urdf_options(ins, aliases=("--wheels", "--arm", "--end-effector"))
    ins.set_defaults(func=_inspect)
