"""The controller under faults stays stable within documented bounds (docs/robustness.md)."""

import numpy as np
import pytest

from mobman.sim.faults import Faults
from mobman.sim.simulation import SimulationOptions, simulate_full_mode
from mobman.studies.robustness import FAULT_CASES, fault_study
from mobman.studies.scenarios import named_path, whole_body_setup

# Documented bounds after the 2 s transient, circle of radius 1 m at 0.3 m/s, 10 s at 1 kHz.
BOUNDS_EE_RMS_M = {
    "nominal": 1e-6,
    "sensor noise": 1e-4,
    "torque saturation": 1e-3,
    "5 kg payload": 0.05,
    "wheel radius -5 %": 0.01,
    "wheel radius +5 %": 0.01,
}


@pytest.fixture(scope="module")
def study():
    return {row.case: row for row in fault_study("tiago", "circle")}


@pytest.mark.parametrize("case", list(FAULT_CASES))
def test_every_fault_case_completes_within_its_bound(study, case):
    row = study[case]
    assert row.failed_at_s is None
    assert np.isfinite(row.ee_rms_m) and row.ee_rms_m < BOUNDS_EE_RMS_M[case]


def test_faults_degrade_tracking_compared_with_the_nominal_run(study):
    nominal = study["nominal"].ee_rms_m
    for case in ("sensor noise", "5 kg payload", "wheel radius -5 %"):
        assert study[case].ee_rms_m > 10 * nominal


def test_saturation_keeps_torques_at_the_effort_limits():
    """With the seed's coordination the wheels carry the end effector and ask more than their 6 N m."""
    setup = whole_body_setup("tiago")
    res = simulate_full_mode(
        setup.robot,
        named_path("circle", setup.start_point()),
        setup.preferred.reference_point_m,
        preferred_arm_q=setup.preferred.arm_q,
        coordination="seed",
        faults=Faults(torque_saturation=True),
        options=SimulationOptions(duration_s=1.0),
    )
    assert np.abs(res["tau"][:, :2]).max() <= 6.0 + 1e-12
    assert np.isclose(np.abs(res["tau"][:, :2]).max(), 6.0)  # the wheel limit of 6 N m is reached


def test_noisy_runs_are_bitwise_reproducible():
    setup = whole_body_setup("paper")
    runs = [
        simulate_full_mode(
            setup.robot,
            named_path("online", setup.start_point(), seed=5),
            setup.preferred.reference_point_m,
            preferred_arm_q=setup.preferred.arm_q,
            faults=Faults(coordinate_noise=1e-4, rate_noise=1e-3, seed=9),
            options=SimulationOptions(duration_s=0.5),
        )
        for _ in range(2)
    ]
    for key in runs[0].log:
        assert np.array_equal(runs[0][key], runs[1][key]), key
