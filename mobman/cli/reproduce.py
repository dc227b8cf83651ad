"""``mobman reproduce``: the seed's two cases, in paper mode or in full mode on a plant.

With their logs, figures, animations and summary.
"""

from __future__ import annotations

import argparse
import json
import time
from typing import Any

from mobman.cli.common import _add_interface_options, _check_positive, _ensure_dir, _interface, _keep_partial_log
from mobman.errors import InputError


def _reproduce(args: argparse.Namespace) -> int:
    from mobman.sim.metrics import summarize
    from mobman.studies.scenarios import PAPER_CASES, run_paper_case, run_paper_case_full
    from mobman.viz.animation import export_run_html
    from mobman.viz.figures import paper_figures

    _check_positive(args, "rate", "fps")
    interface = _interface(args)
    if args.plant is None and (interface["actuation"].mode != "torque" or not interface["sensing"].exact):
        raise InputError("--actuation, --odometry and the sensing flags need --plant exact or --plant mujoco")
    out = _ensure_dir(args.out)
    started = time.perf_counter()
    results, summaries = [], []
    for case in PAPER_CASES:
        where = "" if args.plant is None else f" (full mode on the {args.plant} plant)"
        print(f"running {case.title}{where} ...", flush=True)
        with _keep_partial_log(out, case.name):
            if args.plant is None:
                res = run_paper_case(case, control_rate_hz=args.rate, progress=not args.quiet)
            else:
                res = run_paper_case_full(case, control_rate_hz=args.rate, progress=not args.quiet, **interface)
        saved = res.save(out, case.name)
        print(f"  log: {saved.npz}, {saved.json}")
        if args.html:
            html = export_run_html(res, out / f"{case.name}.html", fps=args.fps)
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


def _add_reproduce(sub: Any) -> None:
    rep = sub.add_parser("reproduce", help="run the seed's two cases and write logs, figures and animations")
    rep.add_argument("--out", required=True, help="output directory")
    rep.add_argument("--rate", type=float, default=1000.0, help="control rate [Hz]")
    rep.add_argument("--no-html", dest="html", action="store_false", help="skip the MeshCat HTML animations")
    rep.add_argument("--fps", type=float, default=30.0, help="animation frame rate [1/s]")
    rep.add_argument("--quiet", action="store_true", help="no progress bars")
    _add_interface_options(rep, plant_default=None, plant_help=_REPRODUCE_PLANT_HELP)
    rep.set_defaults(func=_reproduce)


_REPRODUCE_PLANT_HELP = (
    "run the cases in full mode (the seed's coordination) on this plant: exact = mobman's coupled dynamics, "
    "mujoco = an independent MuJoCo model with wheel contacts; not given: the seed's paper mode"
)
