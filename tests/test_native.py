"""The compiled kernels against the Python code they replace: same plant, same outputs, same torque.

The kernels (a pybind11 extension module built into the user cache) run the same Pinocchio
algorithms in the same order on a copy of the model, so they
agree with the Python path to rounding. Tolerances: one RK4 step to 1e-12 (absolute on states of
order 1-10; measured <= 1.3e-14), outputs and torques to 1e-11 relative (measured ~1e-15), the
decoupling solve to 1e-10 (see its test), whole 2 s runs to 1e-9 (rounding grows over 2000 steps;
measured ~1e-14 to 1e-12).

In CI (``MOBMAN_REQUIRE_NATIVE=1``) a missing build fails these tests instead of skipping them.
"""

import subprocess
import sys
import sysconfig

import numpy as np
import pinocchio as pin
import pytest

from mobman.backends.native import NativeModel, library, native_model
from mobman.backends.native.laws import CompiledQp, NativeLimitedLaw, NativeWholeBodyLaw
from mobman.control.linearizing import DecouplingSolver, Gains
from mobman.control.whole_body import CoordinationGains, WholeBodyController
from mobman.core.dynamics import ReducedDynamics
from mobman.core.outputs import OutputMap, OutputState, end_effector, reference_point
from mobman.description import robots
from mobman.description.parameters import PaperRobotParameters, PlatformParameters
from mobman.errors import BuildError, InputError, ModelError, SingularityError
from mobman.paths import PathSample
from mobman.sim.integrators import integrate_state
from mobman.sim.simulation import SimulationOptions
from mobman.studies.scenarios import run_named
from tests.conftest import (
    load_native_or_skip,
    matrix_with_singular_values,
    obstacles_near,
    random_coords,
    state_within_limits,
)

ROBOTS = ["paper_robot", "tiago", "panda_on_platform", "ur5_on_platform"]


@pytest.fixture(scope="module", autouse=True)
def _library():
    load_native_or_skip()


@pytest.fixture(scope="module")
def ur5_on_platform():
    return robots.ur5_on_platform()


@pytest.mark.parametrize("robot_name", ROBOTS)
def test_terms_match_pinocchio(robot_name, request, rng):
    robot = request.getfixturevalue(robot_name)
    dyn = ReducedDynamics(robot, "full")
    native = NativeModel(robot, dyn.S)
    for _ in range(5):
        q = robot.configuration(random_coords(robot, rng))
        v = rng.normal(size=robot.nv)
        mass, bias = native.terms(q, v)
        np.testing.assert_allclose(mass, dyn.mass_matrix(q), rtol=0, atol=1e-12 * np.abs(mass).max())
        np.testing.assert_allclose(bias, dyn.nonlinear_effects(q, v), rtol=0, atol=1e-12 * np.abs(bias).max())


@pytest.mark.parametrize("robot_name", ROBOTS)
@pytest.mark.parametrize("substeps", [1, 4])
def test_rk4_step_matches_python(robot_name, substeps, request, rng):
    robot = request.getfixturevalue(robot_name)
    dyn = ReducedDynamics(robot, "full")
    native = NativeModel(robot, dyn.S)
    for _ in range(5):
        x = np.concatenate([random_coords(robot, rng), rng.normal(size=robot.n_nu)])
        tau = rng.normal(scale=5.0, size=robot.n_nu)
        expected = integrate_state(dyn, x, tau, 2e-3, substeps)
        got = native.integrate_state(x, tau, 2e-3, substeps)
        assert np.abs(got - x).max() > 1e-4  # the step moves the state
        np.testing.assert_allclose(got, expected, rtol=0, atol=1e-12)


@pytest.mark.parametrize("robot_name", ROBOTS)
def test_configuration_and_the_divergence_flag(robot_name, request, rng):
    robot = request.getfixturevalue(robot_name)
    native = NativeModel(robot, ReducedDynamics(robot, "full").S)
    for _ in range(5):
        coords = random_coords(robot, rng)
        expected = robot.configuration_unchecked(coords)
        np.testing.assert_allclose(native.configuration(coords), expected, rtol=0, atol=1e-15)  # cos, sin: 1 ulp
    x = np.concatenate([random_coords(robot, rng), rng.normal(size=robot.n_nu)])
    tau = np.zeros(robot.n_nu)
    new, bounded = native.integrate_bounded(x, tau, 1e-3, 1, 1e9)
    assert bounded and np.all(np.isfinite(new))
    assert not native.integrate_bounded(x, tau, 1e-3, 1, 0.5 * np.abs(x).max())[1]  # beyond a small bound
    x[-1] = np.nan
    assert not native.integrate_bounded(x, tau, 1e-3, 1, 1e9)[1]  # NaN is never within a bound


@pytest.mark.parametrize("robot_name", ROBOTS)
def test_outputs_and_torque_match_python(robot_name, request, rng):
    robot = request.getfixturevalue(robot_name)
    dyn = ReducedDynamics(robot, "full")
    points = [end_effector(robot, dims=3), reference_point(0.3, -0.1), end_effector(robot, dims=2)]
    points[2] = type(points[2])(name="ee_xy", frame=points[2].frame, dims=2, offset_m=(0.05, 0.0, 0.02))
    python_map = OutputMap(robot, points, dyn.S)
    native = NativeModel(robot, dyn.S)
    native.set_points(python_map.point_placements())
    for _ in range(5):
        q = robot.configuration(random_coords(robot, rng))
        nu = rng.normal(size=robot.n_nu)
        v = dyn.S @ nu
        expected, got = python_map.evaluate(q, v), OutputState(*native.outputs(q, v))
        assert (
            expected.hand is None and got.hand is None
        )  # a map without hand_motion (tests/test_native_orientation.py)
        for name, e, g in zip(expected._fields[:5], expected, got):
            np.testing.assert_allclose(g, e, rtol=1e-11, atol=1e-11 * max(1.0, np.abs(e).max()), err_msg=name)
        u = rng.normal(size=robot.n_nu)
        expected_tau = dyn.linearizing_torque_at(q, v, u)
        np.testing.assert_allclose(native.reduced_rnea(q, v, u), expected_tau, rtol=1e-11, atol=1e-10)


@pytest.mark.parametrize(("robot_name", "compensation"), [("paper", "full"), ("tiago", "full"), ("tiago", "arm")])
def test_full_mode_run_matches_python(robot_name, compensation):
    """Closed loop: with "full" compensation the whole law is one compiled call; with "arm" the law stays in
    Python and only the plant is compiled."""
    runs = {
        b: run_named(robot_name, "circle", "full", duration_s=2.0, compensation=compensation, backend=b)
        for b in ("python", "native")
    }
    assert runs["python"].info.backends.plant == "python"
    assert runs["native"].info.backends.plant == "native"
    for field in ("coords", "nu", "tau", "y"):
        a, b = runs["python"].log[field], runs["native"].log[field]
        np.testing.assert_allclose(b, a, rtol=0, atol=1e-9 * max(1.0, np.abs(a).max()), err_msg=field)


LAW_VARIANTS = ("default", "vector gains, weighted", "matrix gain")


def _law_kwargs(variant: str, dims: int, n_nu: int) -> dict:
    if variant == "vector gains, weighted":
        ee = Gains(tuple(np.linspace(90.0, 110.0, dims)), tuple(np.linspace(19.0, 21.0, dims)))
        return {"gains": CoordinationGains(end_effector=ee), "weight": np.diag(np.linspace(0.5, 3.0, n_nu))}
    if variant == "matrix gain":
        kp = np.diag(np.linspace(80.0, 100.0, dims))
        kp[0, 1] = kp[1, 0] = 5.0
        return {"gains": CoordinationGains(end_effector=Gains(tuple(map(tuple, kp)), 20.0))}
    return {}


@pytest.mark.parametrize("robot_name", ["paper_robot", "tiago"])
@pytest.mark.parametrize("variant", LAW_VARIANTS)
@pytest.mark.parametrize("coordination", ["arm_leads", "seed"])
def test_whole_body_law_matches_python(robot_name, variant, coordination, request, rng):
    """The compiled law against WholeBodyController.compute in Python at random states, for both
    coordinations (Pr's feedforward 0 and 1): torques, u, commanded accelerations and outputs to 1e-9
    relative (a solve with condition number up to ~1e4)."""
    robot = request.getfixturevalue(robot_name)
    dims = 2 if robot_name == "paper_robot" else 3
    kwargs = {**_law_kwargs(variant, dims, robot.n_nu), "coordination": coordination}
    dyn = ReducedDynamics(robot, "full")
    pref = rng.uniform(-0.5, 0.5, robot.n_arm)
    common = {"ee_dims": dims, "preferred_arm_q": pref, **kwargs}
    python_law = WholeBodyController(dyn, (0.4, 0.05), **common)
    native_law = NativeWholeBodyLaw(python_law, NativeModel(robot, dyn.S))
    assert python_law.redundant == (robot_name == "tiago")
    for _ in range(10):
        coords = random_coords(robot, rng)
        q, nu = robot.configuration(coords), rng.normal(size=robot.n_nu)
        target = PathSample(rng.normal(size=dims), rng.normal(size=dims), rng.normal(size=dims))
        a, b = python_law.compute(q, nu, target, coords), native_law.compute(q, nu, target, coords)
        assert b.damped == a.damped
        assert b.sigma_min == pytest.approx(a.sigma_min, rel=1e-10)
        for name in ("tau", "u", "v_cmd"):
            ref = getattr(a, name)
            np.testing.assert_allclose(getattr(b, name), ref, rtol=1e-9, atol=1e-9 * np.abs(ref).max(), err_msg=name)
        assert a.outputs.hand is None and b.outputs.hand is None  # no orientation task
        for name, e, g in zip(a.outputs._fields[:5], a.outputs, b.outputs):
            np.testing.assert_allclose(g, e, rtol=1e-11, atol=1e-11 * max(1.0, np.abs(e).max()), err_msg=name)


@pytest.mark.parametrize("robot_name", ["paper_robot", "tiago"])
def test_whole_body_law_damps_as_in_python(robot_name, request, rng):
    """With a damping threshold above every sigma_min met here (eps = 10), both laws take the damped solve."""
    robot = request.getfixturevalue(robot_name)
    dims = 2 if robot_name == "paper_robot" else 3
    dyn = ReducedDynamics(robot, "full")
    common = {"ee_dims": dims, "damping_threshold": 10.0}
    python_law = WholeBodyController(dyn, (0.4, 0.0), **common)
    native_law = NativeWholeBodyLaw(python_law, NativeModel(robot, dyn.S))
    for _ in range(5):
        coords = random_coords(robot, rng)
        q, nu = robot.configuration(coords), rng.normal(size=robot.n_nu)
        target = PathSample(rng.normal(size=dims), rng.normal(size=dims), rng.normal(size=dims))
        a, b = python_law.compute(q, nu, target, coords), native_law.compute(q, nu, target, coords)
        assert a.damped and b.damped
        np.testing.assert_allclose(b.tau, a.tau, rtol=1e-9, atol=1e-9 * np.abs(a.tau).max())


def test_model_with_an_unknown_joint_type_is_refused(paper_robot, monkeypatch):
    dyn = ReducedDynamics(paper_robot, "full")
    monkeypatch.delitem(library.load().JOINT_CODES, "JointModelRZ")  # the module's table, read per model
    with pytest.raises(ModelError, match="do not support joint .* JointModelRZ"):
        NativeModel(paper_robot, dyn.S)
    assert native_model(paper_robot, dyn.S, "auto") is None  # auto falls back to Python
    with pytest.raises(ModelError):
        native_model(paper_robot, dyn.S, "native")


def test_wrong_copy_is_refused(paper_robot):
    """The cross-check compares the copy with the model it was made from: a heavier chassis fails it."""
    dyn = ReducedDynamics(paper_robot, "full")
    native = NativeModel(paper_robot, dyn.S)
    heavier = robots.paper_robot(PaperRobotParameters(platform=PlatformParameters(m_c=40.0)))
    native.robot = heavier
    with pytest.raises(ModelError, match="disagrees with Pinocchio"):
        native._check_against_pinocchio()


def test_missing_compiler_and_bad_choices(paper_robot, monkeypatch, tmp_path):
    dyn = ReducedDynamics(paper_robot, "full")
    monkeypatch.setenv("CXX", str(tmp_path / "no-such-compiler"))
    with pytest.raises(BuildError, match="does not run"):
        library.find_toolchain()
    monkeypatch.delenv("CXX")
    monkeypatch.setenv("MOBMAN_CACHE_DIR", str(tmp_path / "empty"))
    with pytest.raises(BuildError, match="not built yet"):
        library.load()
    assert native_model(paper_robot, dyn.S, "auto") is None
    with pytest.raises(InputError, match="backend"):
        native_model(paper_robot, dyn.S, "fast")  # type: ignore[arg-type]
    with pytest.raises(InputError, match="backend"):
        SimulationOptions(backend="fast")  # type: ignore[arg-type]


@pytest.mark.parametrize(("robot_name", "m"), [("paper_robot", 4), ("tiago", 5), ("ur5_on_platform", 3)])
@pytest.mark.parametrize("weighted", [False, True])
@pytest.mark.parametrize("sigma_target", [None, 1e-3])
def test_decoupling_matches_the_python_solver(robot_name, m, weighted, sigma_target, request, rng):
    """Square (LU), redundant and weighted, regular and damped (sigma_min = 1e-3 < eps): the compiled
    solve against DecouplingSolver's LAPACK one. Both are backward stable; the condition number of the
    damped solve is up to (sigma_max / eps)^2 ~ 1e4, hence 1e-10 relative (measured ~1e-14)."""
    robot = request.getfixturevalue(robot_name)
    n = robot.n_nu
    native = NativeModel(robot, ReducedDynamics(robot, "full").S)
    weight = np.diag(rng.uniform(0.5, 5.0, n)) if weighted else None
    python_solver = DecouplingSolver(n, weight=weight)
    for _ in range(10):
        phi, s = matrix_with_singular_values(rng, m, n, sigma_target)
        w = rng.normal(size=m)
        u_ref, sigma_ref, damped_ref = python_solver(phi, w)
        u, sigma, damped = native.decoupling(phi, w, python_solver.weight_inv, python_solver.damping_threshold)
        assert damped == damped_ref == (sigma_target is not None)
        assert sigma == pytest.approx(sigma_ref, rel=1e-14 * (s[0] / sigma_ref) ** 2 + 1e-12)
        np.testing.assert_allclose(u, u_ref, rtol=1e-10, atol=1e-10 * np.abs(u_ref).max())


def test_decoupling_refuses_non_finite_and_exactly_singular(tiago):
    native = NativeModel(tiago, ReducedDynamics(tiago, "full").S)
    phi = np.zeros((5, tiago.n_nu))
    with pytest.raises(SingularityError, match="singular"):
        native.decoupling(phi, np.ones(5), None, 0.0)
    phi[0, 0] = np.nan
    with pytest.raises(SingularityError, match="not finite"):
        native.decoupling(phi, np.ones(5), None, 0.0)


def test_joint_codes_are_pinocchio_class_names():
    """The kernels' table of joint types is keyed by the C++ classes' names: the same as Pinocchio's Python
    shortname() of those joint types."""
    kernels = library.load()
    assert len(kernels.JOINT_CODES) == 13 and len(set(kernels.JOINT_CODES.values())) == 13
    for name in kernels.JOINT_CODES:
        assert getattr(pin, name)().shortname() == name
    assert set(kernels.AXIS_JOINT_CODES) == {kernels.JOINT_CODES[n] for n in kernels.JOINT_CODES if "Unaligned" in n}


def test_inputs_of_the_wrong_size_are_refused(paper_robot, rng):
    """The kernels check every array's size (a ValueError, an InputError where NativeModel names the call)."""
    dyn = ReducedDynamics(paper_robot, "full")
    native = NativeModel(paper_robot, dyn.S)
    x = np.concatenate([random_coords(paper_robot, rng), np.zeros(paper_robot.n_nu)])
    tau = np.zeros(paper_robot.n_nu)
    with pytest.raises(ValueError, match="x must have"):
        native.integrate_state(x[:-1], tau, 1e-3)
    with pytest.raises(ValueError, match="tau must have"):
        native.integrate_state(x, np.zeros(paper_robot.n_nu + 1), 1e-3)
    with pytest.raises(ValueError, match="coords must have"):
        native.configuration(x)
    q = paper_robot.configuration(x[: paper_robot.nv])
    with pytest.raises(ValueError, match="output points are not set"):
        native.outputs(q, dyn.S @ x[paper_robot.nv :])
    with pytest.raises(InputError, match="bad output points: point 0: joint 99"):
        native.set_points([(99, np.eye(4), 2)])
    with pytest.raises(InputError, match="whole-body law is not set"):
        native.whole_body(q, tau, x[: paper_robot.nv], np.zeros(2), np.zeros(2), np.zeros(2))
    with pytest.raises(InputError, match="cannot be set: the output points must be"):
        native.set_whole_body_law(2, np.eye(4), np.eye(4), 1.0, 1.0, np.zeros(2), [3, 4], None, 0.01, False)
    native.set_points([(1, np.eye(4), 2), (1, np.eye(4), 2)])
    with pytest.raises(InputError, match="cannot be set: kp must have 16 entries"):
        native.set_whole_body_law(2, np.eye(3), np.eye(4), 1.0, 1.0, np.zeros(2), [3, 4], None, 0.01, False)
    with pytest.raises(ValueError, match="phi must have shape"):
        native.decoupling(np.zeros((4, paper_robot.n_nu + 1)), np.zeros(4), None, 0.01)


def test_lists_and_strided_arrays_are_converted(tiago, rng):
    """Inputs that are not contiguous float64 arrays are converted, with the same results."""
    dyn = ReducedDynamics(tiago, "full")
    native = NativeModel(tiago, dyn.S)
    x = np.concatenate([random_coords(tiago, rng), rng.normal(size=tiago.n_nu)])
    tau = rng.normal(size=tiago.n_nu)
    strided = np.repeat(x, 2)[::2]
    np.testing.assert_array_equal(
        native.integrate_state(list(x), tau.astype(np.float32), 1e-3),
        native.integrate_state(x, tau.astype(np.float32).astype(float), 1e-3),
    )
    np.testing.assert_array_equal(native.integrate_state(strided, tau, 1e-3), native.integrate_state(x, tau, 1e-3))


def test_a_singular_reduced_mass_matrix_is_a_singularity_error(paper_robot, rng):
    S = ReducedDynamics(paper_robot, "full").S.copy()
    S[:, 0] = 0.0  # H = S^T M S has a zero row and column
    native = NativeModel(paper_robot, S)
    x = np.concatenate([random_coords(paper_robot, rng), np.zeros(paper_robot.n_nu)])
    with pytest.raises(SingularityError, match="not positive definite"):
        native.integrate_state(x, np.zeros(paper_robot.n_nu), 1e-3)


def test_a_model_the_kernels_refuse_is_a_model_error(paper_robot, monkeypatch):
    monkeypatch.setattr(paper_robot, "_q_from", paper_robot._q_from[:-1])
    with pytest.raises(ModelError, match="refused paper.*q_from must have"):
        NativeModel(paper_robot, ReducedDynamics(paper_robot, "full").S)


@pytest.fixture
def fresh_toolchain():
    """find_toolchain() again from scratch (it is cached per process), and afterwards."""
    library._find_toolchain.cache_clear()
    yield
    library._find_toolchain.cache_clear()


def test_the_toolchain_is_found_once_per_process(paper_robot, fresh_toolchain, monkeypatch):
    """Building a model neither runs the compiler nor hashes the headers again."""
    calls = []
    real_run = subprocess.run

    def counting_run(*args, **kwargs):
        calls.append(args)
        return real_run(*args, **kwargs)

    monkeypatch.setattr(subprocess, "run", counting_run)
    S = ReducedDynamics(paper_robot, "full").S
    for _ in range(3):
        NativeModel(paper_robot, S)
    assert len(calls) == 1  # c++ --version, for the first model only
    assert library.library_path() == library.library_path(library.find_toolchain())


def test_missing_pybind11_and_python_headers_say_what_to_install(fresh_toolchain, monkeypatch, tmp_path):
    monkeypatch.setitem(sys.modules, "pybind11", None)  # import pybind11 fails
    with pytest.raises(BuildError, match="pip install pybind11"):
        library.find_toolchain()
    monkeypatch.delitem(sys.modules, "pybind11")
    paths = {**sysconfig.get_paths(), "include": str(tmp_path)}
    monkeypatch.setattr(sysconfig, "get_paths", lambda: paths)
    with pytest.raises(BuildError, match="no Python.h .* install the python3-dev package"):
        library.find_toolchain()


FAKE_COMPILER = """#!/bin/sh
# stands in for c++: prints a version, or writes its -o file (or fails if FAKE_CXX_FAIL is set)
if [ "$1" = "--version" ]; then echo "fake c++ 1.0"; exit 0; fi
if [ -n "$FAKE_CXX_FAIL" ]; then echo "kernels.cpp:1: error: broken" >&2; exit 1; fi
while [ $# -gt 0 ]; do if [ "$1" = "-o" ]; then echo "not an ELF file" > "$2"; fi; shift; done
"""


def test_build_moves_the_module_into_the_cache_and_prunes_older_builds(fresh_toolchain, monkeypatch, tmp_path):
    """With a stand-in compiler: the build lands under the cache key, older builds for this Python and
    the untagged libraries of earlier versions are removed, other Pythons' builds and other files stay;
    a failing compiler is a BuildError with its output, a file that is no extension one that says so."""
    fake = tmp_path / "fake-c++"
    fake.write_text(FAKE_COMPILER)
    fake.chmod(0o755)
    cache = tmp_path / "cache"
    cache.mkdir()
    monkeypatch.setenv("CXX", str(fake))
    monkeypatch.setenv("MOBMAN_CACHE_DIR", str(cache))
    suffix = library.EXT_SUFFIX
    stale = [cache / f"mobman_native-{'0' * 16}.so", cache / f"mobman_native-{'1' * 16}{suffix}"]
    kept = [cache / "mobman_native-2222222222222222.cpython-399-other.so", cache / "notes.txt"]
    for f in stale + kept:
        f.write_text("old")
    monkeypatch.setenv("FAKE_CXX_FAIL", "1")
    with pytest.raises(BuildError, match="(?s)compiling kernels.cpp failed .*error: broken"):
        library.build(verbose=False)
    assert all(f.exists() for f in stale)  # nothing is pruned after a failed build
    monkeypatch.delenv("FAKE_CXX_FAIL")
    target = library.build(verbose=False)
    assert target == library.library_path() and target.parent == cache
    assert target.name.startswith("mobman_native-") and target.name.endswith(suffix)
    assert target.read_text() == "not an ELF file\n"
    assert not any(f.exists() for f in stale) and all(f.exists() for f in kept)
    assert sorted(p.name for p in cache.iterdir()) == sorted([target.name, "build.lock", *(f.name for f in kept)])
    assert library.build(verbose=False) == target  # cached: not built again
    with pytest.raises(BuildError, match="cannot load"):
        library.load()


def test_reduced_inertia_matches_python(tiago, rng):
    """H = S^T M S of the kernels (the limited law's QP) against ReducedDynamics.reduced_inertia, 1e-12 relative."""
    dyn = ReducedDynamics(tiago, "full")
    native = NativeModel(tiago, dyn.S)
    for _ in range(5):
        q = tiago.configuration(random_coords(tiago, rng))
        expected = dyn.reduced_inertia(q)
        np.testing.assert_allclose(native.reduced_inertia(q), expected, rtol=0, atol=1e-12 * np.abs(expected).max())


@pytest.mark.parametrize("pieces", [False, True])
def test_the_detoured_law_matches_python(tiago, rng, pieces):
    """The limited law on Pr's moved target (C3, C4 of mobman.control.detour) in one compiled call against the Python
    detour, at random states with a cylinder and a turned box near Pr's target (outside it, inside the box, beyond
    R), and with ``pieces`` also a wall of 20 boxes and 30 posts (several bodies, the broad phase): the same |delta|
    and, through the same QP, the same torques and inputs to 1e-9 relative (the decoupling solve's, as above)."""
    from mobman.control.constrained import LimitedWholeBodyController
    from mobman.core.distances.model import DistanceModel
    from mobman.core.distances.options import DistanceOptions
    from mobman.description.limits import no_limits
    from mobman.description.obstacles import BoxObstacle, CylinderObstacle

    dyn = ReducedDynamics(tiago, "full")
    laws = {}
    moved = []
    for k in range(12):
        coords = random_coords(tiago, rng)
        q, nu = tiago.configuration(coords), rng.normal(size=tiago.n_nu)
        data = tiago.model.createData()
        pin.framesForwardKinematics(tiago.model, data, q)
        target_xy = data.oMf[tiago.end_effector_frame_id].translation[:2] + (5.0 if k == 0 else 0.0)  # 0: beyond R
        world = obstacles_near(target_xy, rng)
        if pieces:  # a wall of 20 boxes edge to edge and 30 small cylinders: several bodies, the broad phase on
            x0, y0 = target_xy + rng.uniform(-0.6, 0.6, 2)
            wall = tuple(BoxObstacle((x0 + 0.05 * j, y0), (0.05, 0.1), 0.5) for j in range(20))
            posts = tuple(CylinderObstacle(tuple(target_xy + rng.uniform(-0.8, 0.8, 2)), 0.04, 0.4) for _ in range(30))
            world = world + wall + posts
        distances = DistanceModel(tiago, world, DistanceOptions(self_collision=False))
        base = WholeBodyController(dyn, (0.4, 0.05), ee_dims=3)
        laws["python"] = LimitedWholeBodyController(base, no_limits(tiago), dt_s=1e-3, distances=distances)
        laws["native"] = NativeLimitedLaw(laws["python"], NativeModel(tiago, dyn.S))
        assert laws["native"]._detour is not None and laws["python"].detour.radius_m > 0.0
        assert (laws["python"].detour.grid is not None) == pieces
        target = PathSample(rng.normal(size=3), rng.normal(size=3), rng.normal(size=3))
        a, b = (laws[k].compute(q, nu, target, coords) for k in ("python", "native"))
        assert b.relaxation.detour_m == pytest.approx(a.relaxation.detour_m, rel=1e-12, abs=1e-15)
        assert b.relaxation.limited == a.relaxation.limited
        moved.append(a.relaxation.detour_m)
        for name in ("tau", "u", "v_cmd"):
            ref = getattr(a, name)
            np.testing.assert_allclose(getattr(b, name), ref, rtol=1e-9, atol=1e-9 * np.abs(ref).max(), err_msg=name)
    assert moved[0] == 0.0 and sum(m > 0.0 for m in moved[1:]) >= 6


def test_the_compiled_limited_input_matches_python(tiago, rng):
    """LimitedInput.apply with its bounds, tests and QP rows in the kernels (CompiledQp; only DAQP's solve in Python)
    against the Python class at random states: TIAGo's URDF limits with every platform limit, joints near their position
    limits, fast and slow, with clearance rows met, binding and infeasible. The same decision (u* kept or the QP
    solved), the same u and tau to 5e-8 relative (DAQP on QPs whose rows agree to rounding), the same relaxation."""
    from dataclasses import replace

    from mobman.control.clearance import ClearanceRows
    from mobman.control.constrained import LimitedInput, limit_rows
    from mobman.control.rows.base import RowState
    from mobman.description.limits import PlatformLimits, urdf_limits
    from tests.conftest import GivenRows

    dyn = ReducedDynamics(tiago, "full")
    native = NativeModel(tiago, dyn.S)
    platform = PlatformLimits(
        linear_speed_m_s=0.5, angular_speed_rad_s=1.0, linear_acceleration_m_s2=20.0, angular_acceleration_rad_s2=40.0
    )
    limits = replace(urdf_limits(tiago), platform=platform)
    g = dyn.constraints.base_from_wheels
    rows = limit_rows(tiago, limits, g, dt_s=1e-3)
    compiled = CompiledQp(LimitedInput(rows, n_nu=tiago.n_nu, ee_dims=3), native)
    base = WholeBodyController(dyn, (0.4, 0.05), ee_dims=3)
    _, velocity, lower, upper = limits.joints.arrays()
    seen = {"free": 0, "qp": 0, "soft": 0, "binding": 0}
    for k in range(60):
        coords, nu = state_within_limits(tiago, rng, k, velocity, lower, upper)
        q = tiago.configuration(coords)
        ee = base.outputs.evaluate(q, dyn.S @ nu)  # targets near the end effector (k even) and far from it
        scale = 1e-3 if k % 2 == 0 else 1.0
        target = PathSample(ee.y[:3] + scale * rng.normal(size=3), ee.y_dot[:3], scale * rng.normal(size=3))
        out = base.compute(q, nu, target, coords)
        big_h = dyn.reduced_inertia(q)
        extra = None
        if k % 4:  # clearance rows: met (k % 4 == 1), binding (2), infeasible with the efforts (3)
            matrix = rng.normal(size=(3, tiago.n_nu))
            lower_rows = matrix @ out.u + (-1.0, 0.5, 1e6)[k % 4 - 1]
            extra = ClearanceRows(matrix, lower_rows, np.zeros(3), (("a", "b"),) * 3)
        state = RowState(q, nu, coords, out.u, out.tau, (lambda h: lambda: h)(big_h))
        python = LimitedInput([*rows, GivenRows(extra)] if extra else rows, n_nu=tiago.n_nu, ee_dims=3)
        u_a, tau_a, rel_a = python.apply(state, out.outputs.phi)
        u_b, tau_b, rel_b = compiled.apply(state, out.outputs.phi, extra)
        # DAQP's solution moves by up to 1.4e-8 (relative) at these states for QP rows that differ from NumPy's in
        # rounding only (the kernels are compiled without FMA, see library._FLAGS): the Hessian's task weights span
        # 1e6 (LimitOptions), so a rounding of eps ~ 1e-16 in the rows moves the solution by ~eps cond(KKT) ~ 1e-8;
        # 5e-8 is that bound with a factor 3.5 over the largest seen. A clearance row the QP leaves at its bound may
        # then fall on the other side of the binding tolerance (once here). Where the QP had to soften rows (positions
        # softened last since they are physical stops, a second soft solve), DAQP's slack-weighted QP moves further:
        # 5.6e-8 at one state here, so 2e-7 (the same factor 3.5) for those
        assert rel_b.limited == rel_a.limited and abs(rel_b.clearance_rows - rel_a.clearance_rows) <= 1
        tol = 2e-7 if rel_a.soft_violation > 0.0 else 5e-8
        for got, expected in ((u_b, u_a), (tau_b, tau_a)):
            np.testing.assert_allclose(got, expected, rtol=tol, atol=tol * np.abs(expected).max())
        for field in ("end_effector_m_s2", "reference_point_m_s2", "soft_violation"):
            assert getattr(rel_b, field) == pytest.approx(getattr(rel_a, field), rel=tol, abs=tol), field
        seen["qp" if rel_a.limited else "free"] += 1
        seen["soft"] += rel_a.soft_violation > 0.0
        seen["binding"] += rel_a.clearance_rows > 0
    assert min(seen.values()) > 0, seen
