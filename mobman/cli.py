"""Command-line interface: ``mobman reproduce``, ``mobman inspect``.

Errors are printed as one line and the exit code is 2 (bad input or a failed
run); ``--debug`` shows the traceback instead.
"""

from __future__ import annotations

import argparse
import json
import sys
import time
from collections.abc import Sequence
from pathlib import Path

from mobman.errors import MobmanError, SimulationError


def _reproduce(args: argparse.Namespace) -> int:
    from mobman.figures import paper_figures
    from mobman.metrics import summarize
    from mobman.scenarios import PAPER_CASES, run_paper_case

    out = Path(args.out)
    try:
        out.mkdir(parents=True, exist_ok=True)
    except OSError as exc:
        raise MobmanError(f"cannot create output directory {out}: {exc.strerror or exc}") from None
    started = time.perf_counter()
    results, summaries = [], []
    for case in PAPER_CASES:
        print(f"running {case.title} ...", flush=True)
        try:
            res = run_paper_case(case, control_rate_hz=args.rate, progress=not args.quiet)
        except SimulationError as exc:
            if exc.partial_result is not None:
                saved = exc.partial_result.save(out, f"{case.name}_partial")
                print(f"partial log saved to {saved.npz}", file=sys.stderr)
            raise
        saved = res.save(out, case.name)
        print(f"  log: {saved.npz}, {saved.json}")
        if args.html:
            html = res.to_html(out / f"{case.name}.html", fps=args.fps)
            print(f"  animation: {html}")
        results.append(res)
        summaries.append(summarize(res, case.name))
    for path in paper_figures(results, out):
        print(f"  figure: {path}")
    (out / "summary.json").write_text(json.dumps([s.as_dict() for s in summaries], indent=2) + "\n", encoding="utf-8")
    print("\nsummary")
    for s in summaries:
        print("  " + s.line())
    print(f"done in {time.perf_counter() - started:.1f} s; results in {out}/")
    return 0


def _inspect(args: argparse.Namespace) -> int:
    import warnings

    from mobman.loader import load_urdf

    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        robot = load_urdf(
            args.urdf,
            wheel_joints=tuple(args.wheels) if args.wheels else None,
            arm_joints=tuple(args.arm) if args.arm else None,
            end_effector_frame=args.end_effector,
            package_dirs=tuple(args.package_dir or ()),
        )
    print(robot.summary())
    for w in caught:
        print(f"warning: {w.message}")
    return 0


def build_parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(prog="mobman", description=__doc__.splitlines()[0])
    parser.add_argument("--debug", action="store_true", help="show tracebacks")
    sub = parser.add_subparsers(dest="command", required=True)

    rep = sub.add_parser("reproduce", help="run the seed's two cases and write logs, figures and animations")
    rep.add_argument("--out", required=True, help="output directory")
    rep.add_argument("--rate", type=float, default=1000.0, help="control rate [Hz] (default 1000)")
    rep.add_argument("--no-html", dest="html", action="store_false", help="skip the MeshCat HTML animations")
    rep.add_argument("--fps", type=float, default=30.0, help="animation frame rate [1/s] (default 30)")
    rep.add_argument("--quiet", action="store_true", help="no progress bars")
    rep.set_defaults(func=_reproduce)

    ins = sub.add_parser("inspect", help="print what mobman sees in a URDF")
    ins.add_argument("urdf", help="path to the URDF file")
    ins.add_argument("--wheels", nargs=2, metavar=("RIGHT", "LEFT"), help="driving wheel joints")
    ins.add_argument("--arm", nargs="+", help="arm joints to control")
    ins.add_argument("--end-effector", help="end-effector frame")
    ins.add_argument("--package-dir", action="append", help="directory holding package:// paths")
    ins.set_defaults(func=_inspect)
    return parser


def main(argv: Sequence[str] | None = None) -> int:
    parser = build_parser()
    args = parser.parse_args(argv)
    try:
        return int(args.func(args))
    except MobmanError as exc:
        if args.debug:
            raise
        print(f"mobman: error: {exc}", file=sys.stderr)
        return 2


if __name__ == "__main__":  # pragma: no cover
    sys.exit(main())
