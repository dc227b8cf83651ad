"""The compiled distances against the Python DistanceModel they replace.

The module (``distances.cpp``) runs coal's C++ library, the one coal's Python bindings use, on hulls built from
the same points by the same qhull call, with the same prefilters and the same closed forms, so it finds the same
pairs in the same order and agrees with the Python path to rounding: the arithmetic of the transforms, Jacobians
and drifts differs only in its order. Tolerance 1e-12 (absolute, on quantities of order 1; measured <= 7e-15 over
320 random states of four robots and 18650 pairs, <= 4.3e-14 with 225825 vertex pairs more, and 2e-15 over 2000
states of the avoiding scenario).

In CI (``MOBMAN_REQUIRE_NATIVE=1``) a missing build fails these tests instead of skipping them.
"""

from __future__ import annotations

import dataclasses

import numpy as np
import pinocchio as pin
import pytest

from mobman.backends.native import library
from mobman.backends.native.distances import NativeDistanceModel, distance_model
from mobman.control.clearance import ClearanceOptions, barrier_rows
from mobman.core.distances import DistanceModel, DistanceOptions, Footprint, is_polytope
from mobman.core.dynamics import ReducedDynamics
from mobman.description import robots
from mobman.description.obstacles import BoxObstacle, CylinderObstacle, load_world
from mobman.errors import BuildError, InputError
from mobman.studies.scenarios import run_named
from tests.conftest import load_native_or_skip

ROBOTS = ["paper_robot", "tiago", "panda_on_platform", "ur5_on_platform"]
TOLERANCE = 1e-12


@pytest.fixture(scope="module", autouse=True)
def _library():
    load_native_or_skip(library.DISTANCES, "compiled distances")


@pytest.fixture(scope="module")
def ur5_on_platform():
    return robots.ur5_on_platform()


def _state(robot, rng):
    z = robot.neutral_coordinates(arm=rng.uniform(-1.5, 1.5, robot.n_arm))
    z[robot.wheel_v_indices] = rng.uniform(-3, 3, 2)
    return robot.configuration(z), rng.normal(size=robot.nv)


def _world(robot, rng, q):
    """Obstacles at the end effector (arm pairs) and beside or under the platform (footprint pairs, overlapping
    ones too)."""
    data = robot.model.createData()
    pin.framesForwardKinematics(robot.model, data, q)
    ee = data.oMf[robot.end_effector_frame_id].translation
    base = data.oMi[1].translation[:2]
    return [
        CylinderObstacle(tuple(ee[:2] + rng.uniform(-0.2, 0.2, 2)), 0.08, abs(ee[2]) + 0.3),
        BoxObstacle((ee[0] + 0.15, ee[1] - 0.2), (0.2, 0.1), abs(ee[2]) + 0.2, yaw_rad=0.4),
        BoxObstacle(tuple(base + rng.uniform(-0.4, 0.4, 2)), (0.3, 0.2), 0.5, yaw_rad=float(rng.uniform(-3, 3))),
        CylinderObstacle(tuple(base + rng.uniform(-0.4, 0.4, 2)), 0.05, 0.3),
    ]


def _assert_same(got, expected):
    assert got.kinds == expected.kinds and got.names == expected.names and got.skipped == expected.skipped
    for field in ("distances_m", "points_a_m", "points_b_m", "normals", "jacobians", "drifts_m_s2"):
        np.testing.assert_allclose(getattr(got, field), getattr(expected, field), rtol=0, atol=TOLERANCE, err_msg=field)


@pytest.mark.parametrize("name", ROBOTS)
@pytest.mark.parametrize("footprint", [None, Footprint.rectangle((-0.35, 0.3), (-0.3, 0.3))], ids=["urdf", "box"])
@pytest.mark.parametrize("band", [None, 0.05], ids=["pairs", "vertices"])
def test_the_compiled_pairs_are_the_python_pairs(request, rng, name, footprint, band):
    """Every pair, its witness points, normal, Jacobian and drift, at random states (the robot's own footprint, a
    disk for TIAGo, and a rectangle), footprint, obstacle, self and (with a band) vertex pairs, apart and
    overlapping."""
    robot = request.getfixturevalue(name)
    kinds = set()
    for _ in range(6):
        q, v = _state(robot, rng)
        world = _world(robot, rng, q)
        options = DistanceOptions(influence_m=1.0, footprint=footprint, vertex_band_m=band)
        expected = DistanceModel(robot, world, options).evaluate(q, v)
        _assert_same(NativeDistanceModel(robot, world, options).evaluate(q, v), expected)
        kinds |= set(expected.kinds)
        kinds |= {"overlap"} if (expected.distances_m < 0).any() else set()
    layout = DistanceModel(robot).layout()
    polytopes = any(is_polytope(layout.parts[i].shape) for i in layout.near_parts)  # the paper arm's are cylinders
    assert {"footprint", "obstacle", "self"} | ({"vertex"} if band and polytopes else set()) <= kinds


def test_a_dense_world_gives_the_python_pairs_through_the_broad_phase(tiago, rng):
    """40 obstacles within reach and 400 far away (the broad phase on in both): the same pairs as the Python model."""
    world = _world(tiago, rng, tiago.configuration(tiago.neutral_coordinates()))
    world += [CylinderObstacle(tuple(rng.uniform(-1.5, 1.5, 2)), 0.05, 0.6) for _ in range(36)]
    world += [CylinderObstacle(tuple(rng.uniform(6, 30, 2) * rng.choice([-1, 1], 2)), 0.2, 1.0) for _ in range(400)]
    options = DistanceOptions(influence_m=0.5)
    python, native = DistanceModel(tiago, world, options), NativeDistanceModel(tiago, world, options)
    assert python._grid is not None
    found = 0
    for _ in range(8):
        q, v = _state(tiago, rng)
        expected = python.evaluate(q, v)
        _assert_same(native.evaluate(q, v), expected)
        found += len(expected.kinds)
    assert found > 20


@pytest.mark.parametrize("name", ["paper_robot", "tiago"])
def test_the_compiled_rows_are_the_python_rows(request, rng, name):
    """The clearance rows (C1) the module forms in the call that finds the pairs against barrier_rows of the Python
    pairs, at random states with every kind of pair (vertex pairs too): the same names, and J_d S, the bounds and
    the headrooms to 1e-12 relative (absolute below 1; the bounds add k^2 (d - d_m) and 2 k J_d S nu, up to
    ~1e3 here)."""
    robot = request.getfixturevalue(name)
    s_matrix = ReducedDynamics(robot, "full").S
    options = ClearanceOptions(influence_m=1.0, arm_influence_m=1.0, vertex_band_m=0.05)
    kinds = set()
    for _ in range(6):
        q, _ = _state(robot, rng)
        nu = rng.normal(size=robot.n_nu)
        world = _world(robot, rng, q)
        distance_options = DistanceOptions(influence_m=1.0, arm_influence_m=1.0, vertex_band_m=0.05)
        clearances = DistanceModel(robot, world, distance_options).evaluate(q, s_matrix @ nu)
        expected = barrier_rows(clearances, s_matrix, nu, options)
        got = NativeDistanceModel(robot, world, distance_options).barrier_rows(q, nu, s_matrix, options)
        assert got.names == expected.names
        kinds |= set(clearances.kinds)
        for field in ("matrix", "lower", "headroom_m"):
            e = getattr(expected, field)
            np.testing.assert_allclose(getattr(got, field), e, rtol=1e-12, atol=1e-12, err_msg=field)
    assert {"footprint", "obstacle", "self"} <= kinds and ("vertex" in kinds) == (name == "tiago")


def test_one_model_follows_the_state_from_call_to_call(tiago, rng):
    """The module reads Pinocchio's placements through a view of the Data's memory and reuses its work arrays:
    evaluating one model at A, B, then A again gives the Python model's results each time."""
    (qa, va), (qb, vb) = _state(tiago, rng), _state(tiago, rng)
    world = _world(tiago, rng, qa) + _world(tiago, rng, qb)
    options = DistanceOptions(influence_m=1.0)
    compiled, python = NativeDistanceModel(tiago, world, options), DistanceModel(tiago, world, options)
    for q, v in ((qa, va), (qb, vb), (qa, va)):
        _assert_same(compiled.evaluate(q, v), python.evaluate(q, v))


def test_pairs_skipped_while_they_cannot_have_come_closer_are_the_same_pairs(tiago, rng):
    """The module measures a pair last found beyond its influence again only once its parts may have come within it
    (the motion bound of PairCache in distances.cpp). Along 300 small steps from one posture to another, with the
    arm's influence at 0.1 m so that pairs enter and leave it, every step finds the Python model's pairs."""
    (qa, _), (qb, _) = _state(tiago, rng), _state(tiago, rng)
    world = _world(tiago, rng, qa) + _world(tiago, rng, qb)
    options = DistanceOptions(influence_m=0.3, arm_influence_m=0.1, vertex_band_m=0.02)
    compiled, python = NativeDistanceModel(tiago, world, options), DistanceModel(tiago, world, options)
    v = np.zeros(tiago.nv)
    counts = []
    for s in np.linspace(0.0, 1.0, 300):
        q = pin.interpolate(tiago.model, qa, qb, s)
        expected = python.evaluate(q, v)
        _assert_same(compiled.evaluate(q, v), expected)
        counts.append(len(expected.kinds))
    assert len(set(counts)) > 3  # pairs came and went


def test_no_obstacles_and_no_self_pairs(tiago, rng):
    """Without obstacles and without self pairs nothing is measured, by either."""
    q, v = _state(tiago, rng)
    options = DistanceOptions(self_collision=False)
    got = NativeDistanceModel(tiago, (), options).evaluate(q, v)
    assert got.kinds == () and got.jacobians.shape == (0, tiago.nv) and got.skipped == 0
    _assert_same(got, DistanceModel(tiago, (), options).evaluate(q, v))


def test_distance_model_picks_the_backend(tiago):
    assert type(distance_model(tiago, backend="python")) is DistanceModel
    assert type(distance_model(tiago, backend="native")) is NativeDistanceModel
    assert type(distance_model(tiago, backend="auto")) is NativeDistanceModel  # built (the fixture)
    with pytest.raises(InputError, match="backend must be one of"):
        distance_model(tiago, backend="fast")


def test_the_avoiding_run_is_the_same_with_either(tmp_path):
    """The scenario's first 2 s (the distances are evaluated at every period, and Pr's target is already moved
    round the cylinder) with the compiled law and distances and with Python: the same run to 1e-9 (rounding over
    2000 steps, as tests/test_native.py allows), and the run's record says which distances ran."""
    world = load_world("examples/world_cylinder.json")
    runs = {
        backend: run_named(
            "tiago", "circle", "full", speed_m_s=0.3, limits="urdf", world=world, duration_s=2.0, backend=backend
        )
        for backend in ("native", "python")
    }
    assert runs["native"].info.backends.distances == "native"
    assert runs["python"].info.backends.distances == "python"
    assert runs["native"]["detour_m"].max() > 0.1  # Pr's target moved within these 2 s (0.18 m by t = 2 s)
    for key in ("coords", "nu", "tau", "ee"):
        np.testing.assert_allclose(runs["native"][key], runs["python"][key], rtol=0, atol=1e-9, err_msg=key)


def test_a_missing_coal_library_is_a_build_error_naming_it():
    """The distances' module links libcoal.so, the kernels libpinocchio_default.so: without them in the toolchain's
    library directories the build says so before the compiler runs."""
    tc = library.find_toolchain()
    bare = dataclasses.replace(tc, library_dirs=())
    with pytest.raises(BuildError, match=r"libcoal\.so not found in \[\]: distances\.cpp links it"):
        library._link_arguments(bare, library.DISTANCES)
    with pytest.raises(BuildError, match=r"libpinocchio_default\.so not found in \[\]: kernels\.cpp links it"):
        library._link_arguments(bare, library.KERNELS)
    for extension, flag in ((library.DISTANCES, "-lcoal"), (library.KERNELS, "-lpinocchio_default")):
        linked = library._link_arguments(tc, extension)
        assert flag in linked and any(a.startswith("-Wl,-rpath,") for a in linked)


def test_the_cache_key_follows_the_linked_libraries(tmp_path):
    """Another libpinocchio_default.so (or libcoal.so) found first is another build: the key holds the library's path
    and size."""
    tc = library.find_toolchain()
    for extension, lib in ((library.KERNELS, "pinocchio_default"), (library.DISTANCES, "coal")):
        (tmp_path / f"lib{lib}.so").write_bytes(b"another build")
        other = dataclasses.replace(tc, library_dirs=(str(tmp_path), *tc.library_dirs))
        assert library.library_path(other, extension) != library.library_path(tc, extension)
