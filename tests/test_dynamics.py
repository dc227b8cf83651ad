import numpy as np
import pytest

from mobman.core.dynamics import ReducedDynamics
from mobman.core.paper_coordinates import to_paper
from mobman.description.paper_model import holonomic_combination
from mobman.description.parameters import PlatformParameters
from mobman.errors import InputError
from mobman.sim.integrators import integrate
from tests.conftest import random_coords


@pytest.mark.parametrize("robot_name", ["paper_robot", "panda_on_platform", "tiago"])
@pytest.mark.parametrize("mode", ["full", "paper"])
def test_reduced_inertia_is_symmetric_positive_definite(robot_name, mode, request, rng):
    robot = request.getfixturevalue(robot_name)
    dyn = ReducedDynamics(robot, mode)
    for _ in range(20):
        q = dyn.robot.configuration(random_coords(dyn.robot, rng))
        terms = dyn.terms(q, rng.normal(size=dyn.robot.n_nu))
        np.testing.assert_allclose(terms.H, terms.H.T, atol=1e-12)
        assert np.linalg.eigvalsh(terms.H).min() > 0


def test_linearizing_feedback_gives_the_commanded_acceleration(paper_robot, rng):
    for mode in ("full", "paper"):
        dyn = ReducedDynamics(paper_robot, mode)
        q = dyn.robot.configuration(random_coords(dyn.robot, rng))
        nu, u = rng.normal(size=dyn.robot.n_nu), rng.normal(size=dyn.robot.n_nu)
        tau = dyn.linearizing_torque(q, nu, u)
        np.testing.assert_allclose(dyn.acceleration(q, nu, tau), u, atol=1e-10)  # eq. (17)


def test_drift_f2_is_the_zero_torque_acceleration(paper_robot, rng):
    dyn = ReducedDynamics(paper_robot)
    q = dyn.robot.configuration(random_coords(dyn.robot, rng))
    nu = rng.normal(size=dyn.robot.n_nu)
    np.testing.assert_allclose(dyn.terms(q, nu).f2, dyn.acceleration(q, nu, np.zeros(dyn.robot.n_nu)), atol=1e-12)


def test_paper_mode_drops_exactly_the_arm(paper_robot):
    dyn = ReducedDynamics(paper_robot, "paper")
    assert dyn.robot.n_nu == 2 and dyn.robot.nv == 5
    masses = sum(dyn.robot.model.inertias[j].mass for j in range(1, dyn.robot.model.njoints))
    assert masses == pytest.approx(PlatformParameters().total_mass, rel=1e-14)


def test_unknown_mode_is_refused(paper_robot):
    with pytest.raises(InputError, match="mode"):
        ReducedDynamics(paper_robot, "kinematic")


def _free_motion(dyn, coords, nu, seconds, dt):
    energy, combo = [dyn.kinetic_energy(dyn.robot.configuration(coords), nu)], []
    c = PlatformParameters().c
    combo.append(holonomic_combination(c, to_paper(dyn.robot, coords)))
    tau = np.zeros(dyn.robot.n_nu)
    for _ in range(int(round(seconds / dt))):
        coords, nu = integrate(dyn, coords, nu, tau, dt)
        energy.append(dyn.kinetic_energy(dyn.robot.configuration(coords), nu))
        combo.append(holonomic_combination(c, to_paper(dyn.robot, coords)))
    return np.array(energy), np.array(combo)


@pytest.mark.parametrize("mode", ["paper", "full"])
def test_zero_torque_motion_conserves_energy_and_the_holonomic_combination_for_60_s(paper_robot, mode):
    dyn = ReducedDynamics(paper_robot, mode)
    coords = dyn.robot.neutral_coordinates(x=0.3, y=-0.2, heading=0.4)
    if mode == "full":
        coords[dyn.robot.arm_v_indices] = (0.3, -1.2)
        nu = np.array([2.0, -1.0, 1.5, -2.0])  # the arm swings and pushes the platform around
    else:
        nu = np.array([2.0, -1.0])
    energy, combo = _free_motion(dyn, coords, nu, 60.0, 2e-3)
    # RK4 at 2 ms on motions with time scales ~0.5 s: the measured relative energy drift is ~1e-10;
    # 1e-8 leaves margin while still catching any modelling error (a wrong term changes energy at O(1)).
    assert np.abs(energy / energy[0] - 1).max() < 1e-8
    # phi - c (theta_r - theta_l) is a linear invariant of the ODE, which RK4 keeps to round-off
    assert np.abs(combo - combo[0]).max() < 1e-11
