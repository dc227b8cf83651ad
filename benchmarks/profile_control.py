"""Where the control-law time goes: cProfile and a stage-by-stage timing of the three benchmarked laws.

Usage::

    python benchmarks/profile_control.py [--calls 2000] [--top 12]

For each law (paper mode ``LinearizingController.compute``, paper robot and
TIAGo ``WholeBodyController.compute``):

1. cProfile over ``--calls`` calls: the functions with the largest own time,
   in microseconds per law call (cProfile's own overhead inflates small Python
   functions; the stage timing below has none);
2. stage timing: each step of the law re-executed on its own with mobman's
   public objects at the same states, microseconds per call (best of 7 means).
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
import pinocchio as pin

HERE = Path(__file__).resolve().parent
if str(HERE) not in sys.path:
    sys.path.insert(0, str(HERE))

import bench_cases  # noqa: E402
import lean_prototypes  # noqa: E402

from mobman import _linalg  # noqa: E402
from mobman.control import ControlOutput, Gains, LinearizingController  # noqa: E402
from mobman.coordination import WholeBodyController  # noqa: E402
from mobman.outputs import OutputMap, OutputState  # noqa: E402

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


def over_states(fn: Callable[..., Any], args: Sequence[tuple[Any, ...]]) -> Callable[[int], Any]:
    """``i -> fn(*args[i])``."""
    return lambda i: fn(*args[i])


def _output_stages(outputs: OutputMap, qs: list[Any], vs: list[Any]) -> list[Stage]:
    """The statements of :meth:`OutputMap.evaluate`, each on its own (a private copy of its model)."""
    m, fids = bench_cases.output_model(outputs.robot.model, outputs.outputs)
    data = m.createData()
    zeros = np.zeros(m.nv)
    lwa = pin.LOCAL_WORLD_ALIGNED
    rows = [slice(None, o.dims) for o in outputs.outputs]

    def frames(i: int) -> None:
        for fid, r in zip(fids, rows):
            pin.getFrameJacobian(m, data, fid, lwa)[:3][r]
            pin.getFrameClassicalAcceleration(m, data, fid, lwa).linear[r]

    def assemble(i: int) -> OutputState:
        js = [pin.getFrameJacobian(m, data, fid, lwa)[:3][r] for fid, r in zip(fids, rows)]
        jac = np.vstack(js)
        return OutputState(
            y=np.concatenate([data.oMf[f].translation[r] for f, r in zip(fids, rows)]),
            y_dot=np.concatenate([j @ vs[i] for j in js]),
            jacobian=jac,
            phi=jac @ outputs.S,
            phi_dot_nu=np.concatenate(
                [pin.getFrameClassicalAcceleration(m, data, f, lwa).linear[r] for f, r in zip(fids, rows)]
            ),
        )

    return [
        ("  forwardKinematics(q, v, 0)", lambda i: pin.forwardKinematics(m, data, qs[i], vs[i], zeros)),
        ("  computeJointJacobians", lambda i: pin.computeJointJacobians(m, data, qs[i])),
        ("  updateFramePlacements", lambda i: pin.updateFramePlacements(m, data)),
        (f"  getFrameJacobian + ClassicalAcceleration x{len(fids)} (+ slicing)", frames),
        ("  y, y', J stacking, Phi = J S, OutputState (incl. the getters again)", assemble),
    ]


def _torque_stages(law: LinearizingController, qs: list[Any], nus: list[Any], us: list[Any]) -> list[Stage]:
    """The statements of :meth:`ReducedDynamics.linearizing_torque`, each on its own."""
    dyn = law.dynamics
    m = dyn.robot.model
    data = m.createData()
    s = dyn.S
    lower = np.tril_indices(m.nv, -1)
    mm = pin.crba(m, data, qs[0]).copy()
    hh = np.zeros(m.nv)

    def symmetrize(i: int) -> None:
        x = data.M.copy()
        x[lower] = x.T[lower]

    return [
        ("  crba", lambda i: pin.crba(m, data, qs[i])),
        ("  M copy + symmetrize (fancy indexing)", symmetrize),
        ("  v = S nu for nonLinearEffects", lambda i: s @ nus[i]),
        ("  nonLinearEffects", lambda i: pin.nonLinearEffects(m, data, qs[i], s @ nus[i])),
        ("  H = S^T M S, S^T h", lambda i: (s.T @ mm @ s, s.T @ hh)),
        ("  tau = H u + bias", lambda i: (s.T @ mm @ s) @ us[i] + s.T @ hh),
    ]


def paper_stages(case: bench_cases.LawCase) -> list[Stage]:
    """Stages of ``LinearizingController.compute`` (paper mode)."""
    law: LinearizingController = case.controller
    args = case.law_args
    qs = [a[0] for a in args]
    nus = [a[1] for a in args]
    vs = [law.dynamics.S @ nu for nu in nus]
    outs = [law.outputs.evaluate(q, v) for q, v in zip(qs, vs)]
    w = [a[4] + law.kd @ (a[3] - o.y_dot) + law.kp @ (a[2] - o.y) - o.phi_dot_nu for a, o in zip(args, outs)]
    us = [law.solve_decoupling(o.phi, wi)[0] for o, wi in zip(outs, w)]
    return [
        ("whole law: compute()", lambda i: law.compute(*args[i])),
        ("v = S nu", lambda i: law.dynamics.S @ nus[i]),
        ("outputs.evaluate", lambda i: law.outputs.evaluate(qs[i], vs[i])),
        *_output_stages(law.outputs, qs, vs),
        (
            "v_cmd = ydd + Kd (yd - y') + Kp (y - y)",
            lambda i: args[i][4] + law.kd @ (args[i][3] - outs[i].y_dot) + law.kp @ (args[i][2] - outs[i].y),
        ),
        ("solve_decoupling", lambda i: law.solve_decoupling(outs[i].phi, w[i])),
        ("  smallest_singular_value", lambda i: _linalg.smallest_singular_value(outs[i].phi)),
        ("  _linalg.solve", lambda i: _linalg.solve(outs[i].phi, w[i])),
        ("dynamics.linearizing_torque", lambda i: law.dynamics.linearizing_torque(qs[i], nus[i], us[i])),
        *_torque_stages(law, qs, nus, us),
        (
            "ControlOutput(...)",
            lambda i: ControlOutput(tau=us[i], u=us[i], v_cmd=w[i], outputs=outs[i], sigma_min=1.0, damped=False),
        ),
    ]


def full_stages(case: bench_cases.LawCase) -> list[Stage]:
    """Stages of ``WholeBodyController.compute`` (full mode)."""
    wb: WholeBodyController = case.controller
    inner = LinearizingController(wb.dynamics, wb.outputs, Gains(1.0, 1.0))  # as WholeBodyController builds it
    args = case.law_args
    qs = [a[0] for a in args]
    nus = [a[1] for a in args]
    vs = [wb.dynamics.S @ nu for nu in nus]
    outs = [wb.outputs.evaluate(q, v) for q, v in zip(qs, vs)]
    d = wb.dims

    def gains(i: int) -> Any:
        out, target = outs[i], args[i][2]
        y_e, yd_e, y_r, yd_r = out.y[:d], out.y_dot[:d], out.y[d:], out.y_dot[d:]
        a_e = target.acceleration + wb.kd_e @ (target.velocity - yd_e) + wb.kp_e @ (target.position - y_e)
        a_r = a_e[:2] + wb.kd_r @ (yd_e[:2] - yd_r) + wb.kp_r @ (y_e[:2] - y_r)
        return np.concatenate([a_e, a_r])

    w = [gains(i) - outs[i].phi_dot_nu for i in range(len(args))]
    us = [inner.solve_decoupling(outs[i].phi, w[i])[0] for i in range(len(args))]
    phi0 = outs[0].phi
    stages: list[Stage] = [
        ("whole law: compute()", lambda i: wb.compute(*args[i])),
        ("v = S nu", lambda i: wb.dynamics.S @ nus[i]),
        ("outputs.evaluate", lambda i: wb.outputs.evaluate(qs[i], vs[i])),
        *_output_stages(wb.outputs, qs, vs),
        ("a_e, a_r, v_cmd (gain arithmetic)", gains),
        ("solve_decoupling", lambda i: inner.solve_decoupling(outs[i].phi, w[i])),
        (
            f"  smallest_singular_value ({phi0.shape[0]}x{phi0.shape[1]}: SVD)",
            lambda i: _linalg.smallest_singular_value(outs[i].phi),
        ),
    ]
    if phi0.shape[0] == phi0.shape[1]:
        stages.append(("  _linalg.solve (numpy LU)", lambda i: _linalg.solve(outs[i].phi, w[i])))
    else:
        stages.append(
            (
                "  Phi^T (Phi Phi^T)^-1 w",
                lambda i: outs[i].phi.T @ np.linalg.solve(outs[i].phi @ outs[i].phi.T, w[i]),
            )
        )
    if wb.redundant:
        stages.append(("null-space term: 2nd solve_decoupling", lambda i: inner.solve_decoupling(outs[i].phi, w[i])))
    stages += [
        ("torque: H u + S^T h (linearizing_torque)", lambda i: wb.dynamics.linearizing_torque(qs[i], nus[i], us[i])),
        *_torque_stages(inner, qs, nus, us),
    ]
    return stages


def profile_case(case: bench_cases.LawCase, calls: int, top: int) -> str:
    """cProfile table of ``calls`` calls of the law: top ``top`` functions by own time, us per law call."""
    prof = cProfile.Profile()
    args = case.law_args
    law = case.law
    prof.enable()
    for i in range(calls):
        law(*args[i % len(args)])
    prof.disable()
    stats = pstats.Stats(prof)
    rows = []
    for (file, line, func), (_cc, nc, tt, ct, _callers) in stats.stats.items():  # type: ignore[attr-defined]
        where = func if file == "~" else f"{Path(file).name}:{line} {func}"
        rows.append((tt, ct, nc, where))
    rows.sort(reverse=True)
    total = sum(r[0] for r in rows)
    lines = [
        f"  {'own us/call':>11} {'cum us/call':>11} {'calls/law':>9}  function  (total {1e6 * total / calls:.1f} us)"
    ]
    for tt, ct, nc, where in rows[:top]:
        lines.append(f"  {1e6 * tt / calls:>11.2f} {1e6 * ct / calls:>11.2f} {nc / calls:>9.1f}  {where}")
    return "\n".join(lines)


def main(argv: Sequence[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--calls", type=int, default=2000, help="law calls per measurement (default 2000)")
    parser.add_argument("--top", type=int, default=12, help="cProfile rows per law (default 12)")
    parser.add_argument("--duration", type=float, default=2.0, help="simulated s of the runs giving the states")
    args = parser.parse_args(argv)
    logs = {
        "paper_mode": bench_cases.run_paper_mode(args.duration),
        "paper_full": bench_cases.run_full_mode("paper", args.duration),
        "tiago_full": bench_cases.run_full_mode("tiago", args.duration),
    }
    n_states = min(args.calls, 500)
    for case in bench_cases.all_law_cases(logs, n_states):
        print(f"\n=== {case.name}: {case.label}")
        print(f"cProfile, {args.calls} calls:")
        print(profile_case(case, args.calls, args.top))
        stages = paper_stages(case) if case.name == "paper_mode" else full_stages(case)
        print(f"stage timing (best of 7 means over {n_states} calls, us per call):")
        for label, fn in stages:
            print(f"  {best_us(fn, n_states):>8.2f}  {label}")
        print("prototypes of the suggested optimizations (benchmarks/lean_prototypes.py; same torques):")
        base = best_us(over_states(case.law, case.law_args), n_states)
        print(f"  {base:>8.2f}  mobman compute() (reference)")
        for label, fn in lean_prototypes.prototypes(case).items():
            t = best_us(over_states(fn, case.law_args), n_states)
            gap = lean_prototypes.max_torque_gap(case, fn)
            print(f"  {t:>8.2f}  {label}  ({base / t:.1f}x faster; max relative torque gap {gap:.1e})")
    return 0


if __name__ == "__main__":
    sys.exit(main())
