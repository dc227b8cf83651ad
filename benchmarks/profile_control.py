"""Where the time of a control period goes: cProfile and stage timings of the laws and of the plant.

Usage::

    python benchmarks/profile_control.py [--calls 2000] [--top 12] [--duration 2]

For each benchmarked law (``bench_cases.all_law_cases``):

1. cProfile over ``--calls`` calls: the functions with the largest own time, in
   microseconds per law call (cProfile's own overhead inflates small Python
   functions; the stage timings have none);
2. stage timings, for the full-mode laws: output evaluation, decoupling solve,
   torque and the whole call, each re-run on its own at the same states with
   mobman's public objects (best of 7 means, microseconds per call);
3. the plant of the same robot: one reduced-dynamics evaluation and one RK4 step (and, for the
   laws on the compiled kernels, the compiled RK4 step);
4. for TIAGo's limited law (states of a limited run on the figure8 path at 1 m/s, of which about
   a quarter in the first 2 s solve the QP): the unconstrained law, ``LimitedInput.apply`` where
   nothing binds and where the QP is solved, and the parts of the latter.
"""

from __future__ import annotations

import argparse
import cProfile
import pstats
import sys
import time
from collections.abc import Callable, Sequence
from pathlib import Path
from typing import Any

import numpy as np

HERE = Path(__file__).resolve().parent
if str(HERE) not in sys.path:
    sys.path.insert(0, str(HERE))

import bench_cases  # noqa: E402

from mobman.backends.native import NativeModel  # noqa: E402
from mobman.control.constrained import LimitedWholeBodyController  # noqa: E402
from mobman.control.rows.base import RowState, stacked  # noqa: E402
from mobman.control.whole_body import WholeBodyController  # noqa: E402
from mobman.sim.integrators import integrate_state  # noqa: E402

Stage = tuple[str, Callable[[int], Any]]


def best_us(fn: Callable[[int], Any], n: int, repeats: int = 7) -> float:
    """Best (smallest) over ``repeats`` of the mean wall time [us] of ``fn(i)`` for i in range(n).

    As with ``timeit``, the minimum is the figure least disturbed by other processes.
    """
    for i in range(min(n, 50)):
        fn(i)
    means = []
    for _ in range(repeats):
        t0 = time.perf_counter_ns()
        for i in range(n):
            fn(i)
        means.append((time.perf_counter_ns() - t0) / n / 1e3)
    return float(min(means))


def profile_top(case: bench_cases.LawCase, calls: int, top: int) -> list[tuple[str, float]]:
    """(function, own time [us per law call]) of the ``top`` largest own times under cProfile."""
    args = case.law_args
    prof = cProfile.Profile()
    prof.enable()
    for k in range(calls):
        case.law(*args[k % len(args)])
    prof.disable()
    stats = pstats.Stats(prof).stats  # type: ignore[attr-defined]
    rows = [(f"{Path(f).name}:{line}({name})", tt / calls * 1e6) for (f, line, name), (_, _, tt, _, _) in stats.items()]
    return sorted(rows, key=lambda r: -r[1])[:top]


def full_mode_stages(case: bench_cases.LawCase) -> list[Stage]:
    """The steps of :meth:`WholeBodyController.compute`, each on its own at the benchmark's states (the reference
    law's in Python and, when the case's law is compiled, the compiled kernels' of the same steps)."""
    law = case.controller
    wb: WholeBodyController = getattr(law, "reference", law)
    args = case.law_args
    s = wb.dynamics.S
    outs = [wb.outputs.evaluate(a[0], s @ a[1]) for a in args]
    ctrl = [wb.compute(*a) for a in args]
    w = [c.v_cmd - o.phi_dot_nu for c, o in zip(ctrl, outs)]
    stages: list[Stage] = [
        (f"whole compute() ({'compiled' if law is not wb else 'Python'})", lambda i: law.compute(*args[i])),
        (
            "OutputMap.evaluate (FK, jacobians, frames, Phi = J S; Python)",
            lambda i: wb.outputs.evaluate(args[i][0], s @ args[i][1]),
        ),
        ("DecouplingSolver (LAPACK)", lambda i: wb.solver(outs[i].phi, w[i])),
        (
            "linearizing torque (one rnea; Python)",
            lambda i: wb.dynamics.linearizing_torque_at(args[i][0], s @ args[i][1], ctrl[i].u),
        ),
    ]
    model = getattr(law, "model", None)
    if model is not None:  # the same steps in the kernels the compiled law calls
        weight_inv, eps = wb.solver.weight_inv, wb.solver.damping_threshold
        stages += [
            ("outputs (compiled)", lambda i: model.outputs(args[i][0], s @ args[i][1])),
            ("decoupling solve (Eigen, compiled)", lambda i: model.decoupling(outs[i].phi, w[i], weight_inv, eps)),
            (
                "linearizing torque (one rnea; compiled)",
                lambda i: model.reduced_rnea(args[i][0], s @ args[i][1], ctrl[i].u),
            ),
        ]
    return stages


def plant_stages(case: bench_cases.LawCase) -> list[Stage]:
    """One reduced-dynamics evaluation and one RK4 step of the plant at the benchmark's states."""
    law = case.controller
    wb: WholeBodyController = getattr(law, "reference", law)
    dyn = wb.dynamics
    args = case.law_args
    taus = [wb.compute(*a).tau for a in args]
    states = [np.concatenate([a[3], a[1]]) for a in args]
    stages: list[Stage] = [
        (
            "plant: ReducedDynamics.acceleration (crba, nle, S^T M S, dposv)",
            lambda i: dyn.acceleration(args[i][0], args[i][1], taus[i]),
        ),
        ("plant: one RK4 step (four evaluations; Python)", lambda i: integrate_state(dyn, states[i], taus[i], 1e-3)),
    ]
    if law is not wb:
        plant = NativeModel(dyn.robot, dyn.S)
        stages.append(("plant: one RK4 step (compiled)", lambda i: plant.integrate_state(states[i], taus[i], 1e-3)))
    return stages


def limited_stages(case: bench_cases.LawCase) -> list[tuple[str, Callable[[int], Any], int]]:
    """The steps of :meth:`LimitedWholeBodyController.compute`, each on its own: (label, fn(i), number of
    states); ``apply`` split into the states where nothing binds and those where the QP is solved (the reference's
    in Python, and the compiled QP's when the case's law is compiled)."""
    law = case.controller
    ref: LimitedWholeBodyController = getattr(law, "reference", law)
    limited, dyn = ref.limited, ref.base.dynamics
    args = case.law_args
    mask = case.qp_mask or [False] * len(args)
    outs = [ref.base.compute(*a) for a in args]
    free = [i for i, m in enumerate(mask) if not m]
    qp = [i for i, m in enumerate(mask) if m]
    inertias = {i: dyn.reduced_inertia(args[i][0]) for i in qp}

    def state(i: int) -> RowState:
        out, (q, nu, _, coords) = outs[i], args[i]
        return RowState(q, nu, coords, out.u, out.tau, lambda: inertias[i])

    def apply(i: int) -> Any:
        return limited.apply(state(i), outs[i].outputs.phi)

    def bounds(i: int) -> Any:
        st = state(i)
        return [rows.bounds(st) for rows in limited.rows]

    def solve_qp(i: int) -> Any:  # the bounds and the QP (Hessian, constraint rows, DAQP), as apply solves it
        st = state(i)
        bounds = [rows.bounds(st) for rows in limited.rows]
        return limited._solve_qp(st, outs[i].outputs.phi, bounds, stacked(bounds))

    kind = "compiled" if law is not ref else "Python"
    stages: list[tuple[str, Callable[[int], Any], int]] = [
        (f"whole limited compute ({kind}; all states)", lambda i: law.compute(*args[i]), len(args)),
        ("of which WholeBodyController.compute (u*, tau*; Python)", lambda i: ref.base.compute(*args[i]), len(args)),
        ("the row providers' bounds (Python)", bounds, len(args)),
    ]
    if free:
        stages.append(("LimitedInput.apply, nothing binds (bounds, check)", lambda k: apply(free[k]), len(free)))
    if qp:
        stages += [
            ("LimitedInput.apply, QP solved (H given)", lambda k: apply(qp[k]), len(qp)),
            ("of which the bounds and the QP (Hessian, rows, DAQP)", lambda k: solve_qp(qp[k]), len(qp)),
            (
                "H = S^T M S for the QP (crba, Python)",
                lambda k: dyn.reduced_inertia(args[qp[k]][0]),
                len(qp),
            ),
        ]
        compiled_qp = getattr(law, "qp", None)
        if compiled_qp is not None:
            stages.append(
                (
                    "CompiledQp.apply, QP solved (H given)",
                    lambda k: compiled_qp.apply(state(qp[k]), outs[qp[k]].outputs.phi),
                    len(qp),
                )
            )
    return stages


def main(argv: Sequence[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--calls", type=int, default=2000, help="law calls per profile and stage timing")
    ap.add_argument("--top", type=int, default=12, help="cProfile entries shown per law")
    ap.add_argument("--duration", type=float, default=2.0, help="simulated seconds of the runs giving the states")
    args = ap.parse_args(argv)
    logs = {
        "paper_mode": bench_cases.run_paper_mode(args.duration),
        "paper_full": bench_cases.run_full_mode("paper", args.duration),
        "tiago_full": bench_cases.run_full_mode("tiago", args.duration),
        "tiago_limited": bench_cases.run_limited("tiago", args.duration),
    }
    n_states = min(args.calls, 500)
    for case in bench_cases.all_law_cases(logs, n_states):
        print(f"\n== {case.name}: {case.label}")
        print(f"cProfile, own time [us per law call], {args.calls} calls:")
        for name, us in profile_top(case, args.calls, args.top):
            print(f"  {us:8.2f}  {name}")
        if isinstance(case.controller, WholeBodyController):
            print("stages [us per call, best of 7 means]:")
            for label, fn in full_mode_stages(case) + plant_stages(case):
                print(f"  {best_us(fn, len(case.law_args)):8.2f}  {label}")
        if isinstance(case.controller, LimitedWholeBodyController):
            share = sum(case.qp_mask or []) / len(case.law_args)
            print(f"stages [us per call, best of 7 means; the QP is solved at {100 * share:.0f} % of the states]:")
            for label, fn, n in limited_stages(case):
                print(f"  {best_us(fn, n):8.2f}  {label}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
