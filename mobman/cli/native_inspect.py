"""``mobman native`` and ``mobman inspect``.

``mobman native`` builds the compiled kernels, or reports the compiler, headers and libraries; ``mobman inspect`` prints
what mobman reads in a URDF, with the loader's warnings.
"""

from __future__ import annotations

import argparse
from typing import Any

from mobman.cli.common import _add_urdf_options, _urdf_robot
from mobman.errors import BuildError, InputError


def _inspect(args: argparse.Namespace) -> int:
    import warnings

    if (args.urdf is None) == (args.urdf_file is None):
        raise InputError("give the URDF file once: mobman inspect FILE, or mobman inspect --urdf FILE")
    args.urdf = args.urdf or args.urdf_file
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        robot = _urdf_robot(args)
    print(robot.summary())
    for w in caught:
        print(f"warning: {w.message}")
    return 0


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
