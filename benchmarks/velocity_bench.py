"""The velocity-level law's latency case: TIAGo's figure-eight at 1 m/s through its velocity interface.

The law is :class:`mobman.control.velocity_qp.LimitedVelocityLaw` (URDF limits, TIAGo's base profile, the command
accelerations make_drive derives and their braking curves), built as a run builds it
(:func:`mobman.sim.actuation.make_drive`) for each backend: "native" gives its compiled twin
(:class:`mobman.backends.native.velocity_law.NativeLimitedVelocityLaw`). Its command depends on three states besides
(q, nu): the twist rows' last command, the acceleration rows' last rate command and the arm_leads integral. The run's
states are replayed in order through the Python law once, and each timed call first restores the three states of its
period, so that every timed call is the call of the run at that period (whether it solves the QP included).
"""

from __future__ import annotations

from typing import Any

import bench_cases

from mobman.backends.native import Backend
from mobman.description.base_profile import tiago_base_profile
from mobman.description.limits import urdf_limits
from mobman.description.robots import tiago
from mobman.sim.actuation import ActuationOptions, make_drive
from mobman.sim.results import SimulationResult
from mobman.studies.scenarios import named_path, run_named

#: The velocity run: the figure-eight at 1 m/s (the limited law's path) through TIAGo's velocity interface.
ACTUATION = ActuationOptions(mode="velocity", base_profile=tiago_base_profile())


def run_velocity(duration_s: float, backend: Backend = "auto") -> SimulationResult:
    """``run_named("tiago", "figure8", speed_m_s=1.0)`` through the velocity interface with TIAGo's base profile."""
    return run_named("tiago", bench_cases.LIMITED_PATH, "full", duration_s=duration_s,
                     speed_m_s=bench_cases.LIMITED_SPEED_M_S, backend=backend, actuation=ACTUATION)  # fmt: skip


def _velocity_law(backend: Backend) -> Any:
    """The run's velocity law for ``backend`` (the Python reference or its compiled twin)."""
    robot = tiago()
    pref, _, _, base = bench_cases._whole_body_law(robot)
    coords0 = robot.neutral_coordinates(arm=pref.arm_q)
    drive = make_drive(base, base, ACTUATION, coords0, urdf_limits(robot), bench_cases.CONTROL_PERIOD_S,
                       backend=backend)  # fmt: skip
    return drive.law


def velocity_case(name: str, label: str, log: SimulationResult, n_calls: int, backend: Backend) -> bench_cases.LawCase:
    """The velocity law of ``backend`` at the states of ``log`` (:func:`run_velocity`), its three states restored.

    ``qp_mask``: whether the call solved the QP (``relaxation.limited``); ``extra["qp_mask_log_mismatches"]`` counts
    the states where it differs from the run's ``limited`` column.
    """
    robot = tiago()
    pref, dims, dynamics, base = bench_cases._whole_body_law(robot)
    path = named_path(bench_cases.LIMITED_PATH, pref.end_effector_m[:dims].copy(),
                      speed_m_s=bench_cases.LIMITED_SPEED_M_S)  # fmt: skip
    replay, law = _velocity_law("python"), _velocity_law(backend)
    twist, steps, free = replay.twist, replay.accelerations, replay.law
    replay.reset()
    wanted = set(bench_cases.sample_indices(len(log), n_calls).tolist())
    states: dict[int, tuple[Any, ...]] = {}
    for i in range(max(wanted) + 1):  # the run's calls in order: each period's last commands and integral
        args = (log["q"][i].copy(), log["nu"][i].copy(), path.sample(float(log.t[i])), log["coords"][i].copy())
        if i in wanted:
            states[i] = (*args, twist.previous, steps.previous.copy(), free.pr_integral.copy())
        replay.compute(*args)
    reference = getattr(law, "reference", law)  # the twin keeps its states in its reference
    twist_rows, acceleration_rows, free_law = reference.twist, reference.accelerations, reference.law

    def call(q: Any, nu: Any, target: Any, coords: Any, previous: tuple[float, float], last: Any, z: Any) -> Any:
        twist_rows.previous, free_law.pr_integral = previous, z  # the states of the run at this period
        acceleration_rows.previous = last
        return law.compute(q, nu, target, coords)

    law_args = [states[i] for i in sorted(states)]
    qp_mask = [bool(call(*args).relaxation.limited) for args in law_args]
    mismatches = sum(m != bool(log["limited"][i]) for m, i in zip(qp_mask, sorted(states)))
    return bench_cases.LawCase(
        name=name,
        label=label,
        law=call,
        law_args=law_args,
        floor=bench_cases.make_floor(dynamics, base.outputs.outputs),
        floor_args=[(a[0], dynamics.S @ a[1]) for a in law_args],
        controller=law,
        qp_mask=qp_mask,
        extra={"qp_mask_log_mismatches": mismatches},
    )


def velocity_cases(logs: dict[str, SimulationResult], n_calls: int) -> list[bench_cases.LawCase]:
    """TIAGo's velocity law with each backend (the compiled one first when built), at the states of the run."""
    if "tiago_velocity" not in logs:
        return []
    backends: tuple[Backend, ...] = ("native", "python") if bench_cases.native_available() else ("python",)
    cases = []
    for backend in backends:
        suffix = "" if backend == backends[0] else "_python"
        kind = "compiled kernels" if backend == "native" else "Python"
        cases.append(
            velocity_case(
                f"tiago_velocity{suffix}",
                f"TIAGo, velocity law ({kind}; LimitedVelocityLaw, urdf_limits, TIAGo's base profile, command "
                "accelerations, figure8 at 1 m/s through the velocity interface)",
                logs["tiago_velocity"],
                n_calls,
                backend,
            )
        )
    return cases


__all__ = ["run_velocity", "velocity_case", "velocity_cases"]
