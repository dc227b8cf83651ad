from dataclasses import astuple

import numpy as np
import pytest

from mobman.control.gains import Gains
from mobman.sim.metrics import summarize
from mobman.sim.record import PlatformRecord
from mobman.studies.scenarios import preferred_reference_point


def test_preferred_reference_point_is_0_8_m_ahead_and_0_5_m_right_of_pc(paper_robot):
    pr = preferred_reference_point(paper_robot)
    pc = np.asarray(paper_robot.platform_com_m)
    np.testing.assert_allclose(pr - pc, (0.8, -0.5), atol=1e-12)


def test_case_i_moves_p0_backward_at_the_start(paper_cases):
    res = paper_cases["case_i"]
    s = summarize(res)
    assert s.backward_motion_start_s is not None and s.backward_motion_start_s < 0.05
    assert 0.5 < s.backward_motion_s < 2.0  # "for a short period of time at the very beginning"
    t, v = res.t, res["v_p0"]
    assert v[(t > 0.1) & (t < 0.5)].max() < 0  # backward throughout the first half second
    assert v[t > 2.0].min() > 0  # then forward for good


def test_case_ii_never_moves_p0_backward(paper_cases):
    res = paper_cases["case_ii"]
    assert res["v_p0"].min() > -1e-9
    assert summarize(res).backward_motion_s == 0.0


@pytest.mark.parametrize("case", ["case_i", "case_ii"])
def test_reference_point_converges_onto_the_end_effector_path(paper_cases, case):
    res = paper_cases[case]
    err = np.linalg.norm(res["y_des"] - res["y"], axis=1)
    assert err[res.t >= 5.0].max() < 1e-3
    # the desired Pr is the end effector, which the kinematic arm keeps on the path
    np.testing.assert_allclose(res["ee"], res["ee_des"], atol=1e-12)


@pytest.mark.parametrize("case", ["case_i", "case_ii"])
def test_manipulability_dips_then_recovers_to_within_one_percent(paper_cases, case):
    res = paper_cases[case]
    w = res["manipulability"] / res.info.max_manipulability
    assert w.min() < 0.999  # the early manoeuvre costs some manipulability
    assert w.min() > 0.9
    assert w[-1] > 0.99


@pytest.mark.parametrize("case", ["case_i", "case_ii"])
def test_log_has_the_documented_fields_and_record(paper_cases, case):
    res = paper_cases[case]
    n = len(res)
    assert n == 10001
    shapes = {
        "q_paper": (n, 5),
        "nu": (n, 2),
        "tau": (n, 2),
        "y": (n, 2),
        "y_des": (n, 2),
        "p0": (n, 2),
        "v_p0": (n,),
        "manipulability": (n,),
        "arm_q": (n, 2),
        "t": (n,),
    }
    for key, shape in shapes.items():
        assert res[key].shape == shape, key
        assert np.all(np.isfinite(res[key])), key
    info = res.info
    assert isinstance(info.platform_parameters, PlatformRecord)  # the seed's m_c, m_w, r, b, d, I_c, I_w, I_m
    assert astuple(info.platform_parameters) == pytest.approx((30.0, 1.0, 0.15, 0.75, 0.3, 15.625, 0.005, 0.0025))
    assert info.reference_point_pc_frame_m == pytest.approx((0.8, -0.5))
    assert info.control_rate_hz == 1000.0 and info.mode == "paper"
    assert info.gains == Gains(4.0, 4.0)


def test_p0_velocity_is_the_derivative_of_p0(paper_cases):
    res = paper_cases["case_i"]
    t, p0, phi = res.t, res["p0"], res["q_paper"][:, 2]
    vel = np.gradient(p0, t, axis=0)
    forward = vel[:, 0] * np.cos(phi) + vel[:, 1] * np.sin(phi)
    np.testing.assert_allclose(forward[5:-5], res["v_p0"][5:-5], atol=2e-3)  # central differences at 1 ms


def test_holonomic_combination_stays_constant_in_closed_loop(paper_cases):
    from mobman.description.paper_model import holonomic_combination
    from mobman.description.parameters import PlatformParameters

    c = PlatformParameters().c
    qp = paper_cases["case_i"]["q_paper"]
    combo = np.array([holonomic_combination(c, row) for row in qp[::100]])
    assert np.abs(combo - combo[0]).max() < 1e-12


def test_logged_velocity_is_the_derivative_of_the_logged_coordinates(paper_cases):
    res = paper_cases["case_i"]
    t, z, v = res.t, res["coords"], res["v"]
    zdot = np.gradient(z, t, axis=0)
    c, s = np.cos(z[:, 2]), np.sin(z[:, 2])
    # the root's velocity is logged in the platform frame: rotate the world-frame rates into it
    local = np.column_stack([c * zdot[:, 0] + s * zdot[:, 1], -s * zdot[:, 0] + c * zdot[:, 1], zdot[:, 2:]])
    np.testing.assert_allclose(local[5:-5], v[5:-5], atol=5e-3)  # central differences at 1 ms


def test_a_full_mode_title_carries_the_options_that_change_the_physics():
    """Two runs into one folder with other physics no longer look alike: the limits, the plant, the interface, the
    sensing and the obstacles are in the title (and so in every figure and the animation)."""
    from mobman.description.obstacles import CylinderObstacle, World
    from mobman.sim.actuation import ActuationOptions
    from mobman.sim.sensing import SensingOptions
    from mobman.studies.scenarios import named_spec, run_title

    head = "TIAGo, circle path, full mode"
    assert run_title(head, "full") == f"{head}; no limits"
    assert run_title(head, "paper") == head  # paper mode has one physics
    world = World((CylinderObstacle(center_m=(1.0, 1.0), radius_m=0.1, height_m=0.4),) * 2)
    title = run_title(head, "full", limits="urdf", plant="mujoco", actuation=ActuationOptions(mode="velocity"),
                      sensing=SensingOptions(odometry=True), world=world, avoidance=False)  # fmt: skip
    assert title == f"{head}; URDF limits, MuJoCo plant, velocity interface, odometry, 2 obstacles (not avoided)"
    spec = named_spec("paper", "circle", "full", limits="urdf")
    assert spec.label.title == "paper robot, circle path, full mode; URDF limits"
