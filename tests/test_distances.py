"""Distances, witness points, Jacobians and drifts of mobman.core.distances, against closed forms and finite
differences."""

from __future__ import annotations

import math

import numpy as np
import pinocchio as pin
import pytest

from mobman import se2
from mobman.core.distances import (
    DistanceModel,
    DistanceOptions,
    Footprint,
    floor_distance,
    obstacle_floor_shape,
    parts,
    robot_footprint,
    vertices,
)
from mobman.description.obstacles import BoxObstacle, CylinderObstacle
from mobman.errors import InputError


def _rot(phi):
    return np.array([[math.cos(phi), -math.sin(phi)], [math.sin(phi), math.cos(phi)]])


# ----------------------------------------------------------------------------- floor plane
def test_floor_distance_circles():
    d, pa, pb, n = floor_distance(np.array([[0.0, 0.0]]), 0.5, np.array([[3.0, 4.0]]), 1.0)
    assert d == pytest.approx(5.0 - 1.5, abs=1e-14)
    np.testing.assert_allclose(n, [0.6, 0.8], atol=1e-15)
    np.testing.assert_allclose(pa, [0.3, 0.4], atol=1e-15)
    np.testing.assert_allclose(pb, [2.4, 3.2], atol=1e-15)


@pytest.mark.parametrize(
    ("centre", "expected"),
    [
        ((3.0, 0.5), 3.0 - 1.0 - 0.25),  # beside the edge x = 1
        ((2.0, 3.0), math.hypot(1.0, 1.0) - 0.25),  # off the corner (1, 2)
        ((0.9, 0.0), -(0.1 + 0.25)),  # centre inside, 0.1 from the edge x = 1
    ],
)
def test_floor_distance_circle_to_rectangle(centre, expected):
    rect = Footprint.rectangle((-1.0, 1.0), (-2.0, 2.0))
    d, pa, pb, n = floor_distance(np.asarray(rect.vertices_m), 0.0, np.array([centre]), 0.25)
    assert d == pytest.approx(expected, abs=1e-14)
    assert d == pytest.approx(float(n @ (pb - pa)), abs=1e-14)


def test_floor_distance_rectangles_separated_and_overlapping():
    a = np.asarray(Footprint.rectangle((0.0, 1.0), (0.0, 1.0)).vertices_m)
    turned = np.array([[0.5, 0.0], [0.0, 0.5], [-0.5, 0.0], [0.0, -0.5]])[::-1]  # a diamond, counter-clockwise
    d, *_ = floor_distance(a, 0.0, turned[::-1] + [2.5, 0.5], 0.0)  # its left vertex 1.0 from the edge x = 1
    assert d == pytest.approx(1.0, abs=1e-14)
    d, pa, pb, n = floor_distance(a, 0.0, np.asarray(Footprint.rectangle((0.8, 2.0), (0.2, 0.6)).vertices_m), 0.0)
    assert d == pytest.approx(-0.2, abs=1e-14)  # overlap 0.2 along x, 0.4 along y
    np.testing.assert_allclose(n, [1.0, 0.0], atol=1e-15)


# ----------------------------------------------------------------------------- footprints
def test_paper_footprint_is_the_chassis_and_wheels_rectangle(paper_robot):
    fp = robot_footprint(paper_robot)
    # chassis box 2.0 x 1.3 centred at x = 0.3; wheels at y = +-0.75, 0.08 wide
    np.testing.assert_allclose(fp.vertices_m, [(-0.7, -0.79), (1.3, -0.79), (1.3, 0.79), (-0.7, 0.79)], atol=1e-12)
    assert fp.radius_m == 0.0


def test_tiago_footprint_is_a_circle_round_its_base(tiago):
    fp = robot_footprint(tiago)
    assert len(fp.vertices_m) == 1
    assert np.hypot(*fp.vertices_m[0]) < 1e-3
    assert 0.2505 <= fp.radius_m <= 0.26  # base mesh hull radius 0.2505 m; the torso's box corners 0.256 m


@pytest.mark.parametrize("pose", [(0.0, 0.0, 0.0), (1.5, -2.0, 0.7), (-3.0, 1.0, -2.5)])
def test_footprint_against_cylinder_closed_form(paper_robot, tiago, pose):
    x, y, phi = pose
    p = np.array([x, y])
    # paper robot: a cylinder 0.5 m ahead of the front edge x = 1.3, on the heading line
    c = p + _rot(phi) @ [1.3 + 0.5 + 0.1, 0.2]
    dm = DistanceModel(paper_robot, [CylinderObstacle(tuple(c), 0.1, 1.0)], DistanceOptions(influence_m=1.0))
    pair = dm.evaluate(paper_robot.configuration(paper_robot.neutral_coordinates(x=x, y=y, heading=phi)), _v0(dm))
    assert pair.pairs[0].kind == "footprint"
    assert pair.pairs[0].distance_m == pytest.approx(0.5, abs=1e-12)
    # TIAGo: circle of radius R about c0
    fp = robot_footprint(tiago)
    c0 = p + _rot(phi) @ fp.vertices_m[0]
    c = c0 + _rot(0.3) @ [fp.radius_m + 0.1 + 0.4, 0.0]
    dm = DistanceModel(tiago, [CylinderObstacle(tuple(c), 0.1, 0.4)], DistanceOptions(influence_m=1.0))
    cl = dm.evaluate(tiago.configuration(tiago.neutral_coordinates(x=x, y=y, heading=phi)), _v0(dm))
    assert cl.pairs[0].distance_m == pytest.approx(0.4, abs=1e-12)


def _v0(dm):
    return np.zeros(dm.robot.nv)


def test_round_footprint_closed_forms_are_floor_distance(tiago, rng):
    """TIAGo's footprint is a disk: its closed forms against a cylinder's disk and a box's rectangle give
    floor_distance's distance, witness points and normal, apart, overlapping and with the centre inside the box."""
    box, cylinder = BoxObstacle((0.3, -0.2), (0.8, 0.5), 0.5, yaw_rad=0.6), CylinderObstacle((-0.4, 0.5), 0.2, 0.5)
    dm = DistanceModel(tiago, [box, cylinder], DistanceOptions(influence_m=10.0, self_collision=False))
    fp = dm.footprint
    poses = [(0.3, -0.2, 0.0), (0.45, -0.1, 1.0), (-0.4, 0.6, 2.0)]  # centre inside the box, near its centre
    poses += [(*rng.uniform(-1.5, 1.5, 2), rng.uniform(-math.pi, math.pi)) for _ in range(40)]
    for x, y, heading in poses:
        q = tiago.configuration(tiago.neutral_coordinates(x=x, y=y, heading=heading))
        pairs = [p for p in dm.evaluate(q, rng.normal(size=tiago.nv)).pairs if p.kind == "footprint"]
        assert [p.name_b for p in pairs] == ["obstacle 0", "obstacle 1"]
        verts = se2.platform_to_world(x, y, heading, np.asarray(fp.vertices_m))
        for pair, obstacle in zip(pairs, (box, cylinder)):
            d, pa, pb, n = floor_distance(verts, fp.radius_m, *obstacle_floor_shape(obstacle))
            assert pair.distance_m == pytest.approx(d, abs=1e-12)
            np.testing.assert_allclose(pair.point_a_m, [*pa, 0.0], atol=1e-12)
            np.testing.assert_allclose(pair.point_b_m, [*pb, 0.0], atol=1e-12)
            np.testing.assert_allclose(pair.normal, [*n, 0.0], atol=1e-9)  # |n| error ~ 1e-16 m / |core gap|


@pytest.mark.parametrize("name", ["paper_robot", "tiago"])
def test_bounding_sphere_centres_follow_the_state(request, rng, name):
    """evaluate reads the parts' bounding-sphere centres in W through one view of the memory Pinocchio updates: at
    every call they are where the parts' joints put them."""
    robot = request.getfixturevalue(name)
    dm, data = DistanceModel(robot), robot.model.createData()
    assert dm._sphere_centres_view is not None
    for _ in range(3):
        q, v = _state(robot, rng, 2.0)
        dm.evaluate(q, v)
        pin.forwardKinematics(robot.model, data, q)
        expected = [data.oMi[p.joint].act(p.sphere_center) for p in dm._parts]
        np.testing.assert_allclose(dm._sphere_centres_view, expected, atol=1e-12)
    assert parts._stacked_view([np.zeros(3), np.zeros(3)]) is None  # copies: stacked at each call instead


@pytest.mark.parametrize("name", ["paper_robot", "tiago"])
def test_evaluate_does_not_depend_on_the_previous_call(request, rng, name):
    """DistanceModel reuses its Pinocchio data, coal transforms and results from call to call: evaluating at A, then
    B, then A again gives exactly a fresh model's results at A and at B."""
    robot = request.getfixturevalue(name)
    (qa, va), (qb, vb) = _state(robot, rng, 1.5), _state(robot, rng, 1.5)
    world = _world_near(robot, rng, qa) + _world_near(robot, rng, qb)
    options = DistanceOptions(influence_m=1.0)
    reused = DistanceModel(robot, world, options)
    results = [reused.evaluate(q, v) for q, v in ((qa, va), (qb, vb), (qa, va))]
    fresh = [DistanceModel(robot, world, options).evaluate(q, v) for q, v in ((qa, va), (qb, vb), (qa, va))]
    assert len(results[0].pairs) > 0 and len(results[1].pairs) > 0
    for got, expected in zip(results, fresh):
        assert got.skipped == expected.skipped
        assert [p[:3] for p in got.pairs] == [p[:3] for p in expected.pairs]
        for p, e in zip(got.pairs, expected.pairs):
            assert p.distance_m == e.distance_m and p.drift_m_s2 == e.drift_m_s2
            for k in range(4, 8):
                np.testing.assert_array_equal(p[k], e[k])


# ----------------------------------------------------------------------------- links against cylinders
@pytest.mark.parametrize(
    ("centre", "radius", "expected"),
    [
        ((2.0, 0.0), 0.1, 0.4 - 0.1),  # ahead of the second link's end cap at x = 1.6
        ((1.35, 0.5), 0.1, 0.5 - 0.025 - 0.1),  # beside the second link's side
        ((1.35, 0.1), 0.1, 0.1 - 0.025 - 0.1),  # overlapping it by 2.5 cm
    ],
)
def test_paper_link_against_cylinder_closed_form(paper_robot, centre, radius, expected):
    # arm straight ahead at zero: link 2 spans x in [1.1, 1.6] at z = 0.4, radius 0.025
    dm = DistanceModel(paper_robot, [CylinderObstacle(centre, radius, 1.0)], DistanceOptions(influence_m=0.5))
    cl = dm.evaluate(paper_robot.configuration(paper_robot.neutral_coordinates()), _v0(dm))
    link2 = [p for p in cl.pairs if p.kind == "obstacle" and p.name_a == "arm_link2_0"]
    assert len(link2) == 1
    assert link2[0].distance_m == pytest.approx(expected, abs=1e-6)  # coal's GJK/EPA tolerance
    assert link2[0].distance_m == pytest.approx(float(link2[0].normal @ (link2[0].point_b_m - link2[0].point_a_m)))


# ----------------------------------------------------------------------------- Jacobians and drifts
def _state(robot, rng, spread):
    z = robot.neutral_coordinates(arm=rng.uniform(-spread, spread, robot.n_arm))
    z[robot.wheel_v_indices] = rng.uniform(-3, 3, 2)
    return robot.configuration(z), rng.normal(size=robot.nv)


def _world_near(robot, rng, q):
    """Obstacles near the end effector and beside the platform."""
    data = robot.model.createData()
    pin.framesForwardKinematics(robot.model, data, q)
    ee = data.oMf[robot.end_effector_frame_id].translation
    c = ee[:2] + rng.uniform(-0.2, 0.2, 2)
    return [
        CylinderObstacle(tuple(c), 0.08, abs(ee[2]) + 0.3),
        BoxObstacle((ee[0] + 0.15, ee[1] - 0.2), (0.2, 0.1), abs(ee[2]) + 0.2, yaw_rad=0.4),
    ]


@pytest.mark.parametrize("name", ["paper_robot", "tiago"])
def test_distance_jacobian_matches_finite_differences(request, rng, name):
    """Central differences along v with step h: truncation h^2 |d'''| / 6 ~ 1e-10 (|d'''| < 1e2 m per unit^3
    of v); between two curved shapes (a cylinder link and a cylinder obstacle) coal's witness normal at
    GJK_TOLERANCE is off by up to 1e-4 of |v| (measured: 1.0e-4 at |v| ~ 3, a TIAGo hull 2.1e-4), other pairs
    1e-7: tolerance 3e-4 apart. Overlapping pairs come from coal's EPA, whose polytope of a cylinder makes the
    depth's rate good to about 1e-3 (3.0e-3 measured): tolerance 1e-2. A wrong point or normal is off by O(1)."""
    robot = request.getfixturevalue(name)
    h, checked = 1e-4, 0
    for _ in range(8):
        q, v = _state(robot, rng, 1.5)
        dm = DistanceModel(robot, _world_near(robot, rng, q), DistanceOptions(influence_m=0.5))
        cl = dm.evaluate(q, v)
        plus = dm.evaluate(pin.integrate(robot.model, q, h * v), v)
        minus = dm.evaluate(pin.integrate(robot.model, q, -h * v), v)
        key = {(p.name_a, p.name_b): p.distance_m for p in plus.pairs}
        for p, m in ((p, {(x.name_a, x.name_b): x.distance_m for x in minus.pairs}) for p in cl.pairs):
            ident = (p.name_a, p.name_b)
            if ident in key and ident in m:
                fd = (key[ident] - m[ident]) / (2 * h)
                assert p.jacobian @ v == pytest.approx(fd, abs=3e-4 if p.distance_m > 0 else 1e-2), ident
                checked += 1
    assert checked >= 10


@pytest.mark.parametrize("name", ["paper_robot", "tiago"])
def test_drift_is_the_witness_points_acceleration(request, rng, name):
    """The drift n^T (a_pb - a_pa) is the second derivative, at constant v, of n^T (p_b - p_a) with n and the
    witness points frozen on their bodies: central second differences, step 1e-3, error h^2 |g''''| / 12
    ~ 1e-6 (|g''''| < 1e1)."""
    robot = request.getfixturevalue(name)
    model, data = robot.model, robot.model.createData()
    h = 1e-3
    q, v = _state(robot, rng, 1.5)
    dm = DistanceModel(robot, _world_near(robot, rng, q), DistanceOptions(influence_m=1.0))
    cl = dm.evaluate(q, v)
    assert cl.pairs
    pin.forwardKinematics(model, data, q)
    for pair in cl.pairs:
        joints = [_joint_of(dm, pair.name_a), _joint_of(dm, pair.name_b)]
        # the footprint's drift is its core polygon's witness point's (module docstring of mobman.core.distances)
        core_a = pair.point_a_m - (dm.footprint.radius_m if pair.kind == "footprint" else 0.0) * pair.normal
        local = [data.oMi[j].actInv(p) if j > 0 else p for j, p in zip(joints, (core_a, pair.point_b_m))]

        def g(t, joints=joints, local=local, n=pair.normal):
            d2 = model.createData()
            pin.forwardKinematics(model, d2, pin.integrate(model, q, t * v))
            pts = [d2.oMi[j].act(p) if j > 0 else p for j, p in zip(joints, local)]
            return float(n @ (pts[1] - pts[0]))

        second = (g(h) - 2 * g(0.0) + g(-h)) / h**2
        assert pair.drift_m_s2 == pytest.approx(second, abs=1e-5)


def _joint_of(dm, name):
    if name == "footprint":
        return 1
    if name.startswith("obstacle"):
        return 0
    return dm._parts[dm.part_names.index(name)].joint


def test_drift_is_exact_driving_straight_at_a_cylinder(paper_robot):
    """Driving straight at a cylinder ahead, n is constant and the witness points are the same material points:
    d'' = J_d v' + drift exactly, with d'' = -a for the forward acceleration a."""
    dm = DistanceModel(paper_robot, [CylinderObstacle((2.0, 0.0), 0.1, 1.0)], DistanceOptions(influence_m=1.0))
    q = paper_robot.configuration(paper_robot.neutral_coordinates())
    v = np.zeros(paper_robot.nv)
    v[0] = 0.7
    pair = dm.evaluate(q, v).pairs[0]
    assert pair.kind == "footprint"
    assert pair.drift_m_s2 == pytest.approx(0.0, abs=1e-14)
    assert pair.jacobian[0] == pytest.approx(-1.0, abs=1e-14)


# ----------------------------------------------------------------------------- pairs
def test_prefilter_keeps_every_pair_within_the_influence(tiago, rng):
    q, v = _state(tiago, rng, 2.0)
    world = _world_near(tiago, rng, q)
    everything = DistanceModel(tiago, world, DistanceOptions(influence_m=100.0)).evaluate(q, v)
    assert everything.skipped == 0
    near = DistanceModel(tiago, world, DistanceOptions(influence_m=0.15)).evaluate(q, v)
    assert near.skipped > 0
    expected = {(p.name_a, p.name_b) for p in everything.pairs if p.distance_m <= 0.15}
    assert {(p.name_a, p.name_b) for p in near.pairs} == expected
    assert near.jacobians.shape == (len(near.pairs), tiago.nv)


def test_ignored_pairs(paper_robot, tiago):
    paper = DistanceModel(paper_robot)
    assert paper.ignored_pairs[("arm_link1_0", "chassis_link_0")] == "adjacent"
    assert ("arm_link2_0", "chassis_link_0") in {
        (paper.part_names[a], paper.part_names[b]) for a, b in paper.self_pairs
    }
    dm = DistanceModel(tiago)
    reasons = dm.ignored_pairs
    assert reasons[("arm_1_link_0", "torso_lift_link_0")] == "adjacent"
    assert reasons[("arm_1_link_0", "torso_fixed_column_link_0")].startswith("in contact at the reference posture")
    q = tiago.configuration(tiago.neutral_coordinates())
    kept = dm.evaluate(q, np.zeros(tiago.nv))
    assert all(p.distance_m >= dm.options.contact_margin_m for p in kept.pairs if p.kind == "self")
    more = DistanceModel(tiago, options=DistanceOptions(ignore=(("arm_3_link", "torso_fixed_column_link"),)))
    assert more.ignored_pairs[("arm_3_link_0", "torso_fixed_column_link_0")] == "ignored by the caller"
    assert len(more.self_pairs) == len(dm.self_pairs) - 1
    with pytest.raises(InputError, match="'no_link'"):
        DistanceModel(tiago, options=DistanceOptions(ignore=(("arm_3_link", "no_link"),)))


@pytest.mark.parametrize(
    ("kwargs", "match"),
    [
        ({"influence_m": 0.0}, "influence_m"),
        ({"contact_margin_m": -1.0}, "contact_margin_m"),
        ({"reference_arm": (math.nan,)}, "reference_arm"),
        ({"ignore": (("a",),)}, "ignore"),
        ({"footprint": 1.0}, "footprint"),
        ({"vertex_band_m": -0.01}, "vertex_band_m"),
        ({"vertex_band_m": math.inf}, "vertex_band_m"),
    ],
)
def test_options_are_checked(kwargs, match):
    with pytest.raises(InputError, match=match):
        DistanceOptions(**kwargs)


def test_footprint_is_checked():
    with pytest.raises(InputError, match="counter-clockwise"):
        Footprint(((0.0, 0.0), (0.0, 1.0), (1.0, 0.0)))
    with pytest.raises(InputError, match="radius_m"):
        Footprint.circle((0.0, 0.0), -1.0)
    assert Footprint.circle((0.0, 0.0), 1.0).area_m2 == pytest.approx(math.pi)
    assert Footprint.rectangle((0.0, 2.0), (0.0, 1.0)).area_m2 == pytest.approx(2.0)


def test_a_round_footprint_turning_in_place_has_no_drift(tiago):
    """TIAGo's footprint is a disk about the axle: turning in place (v = 0, omega = 1 rad/s) leaves its distance to
    a cylinder constant, so d' = 0 and d'' = 0 exactly. The rim point's centripetal acceleration (omega^2 r =
    0.256 m/s^2) must not appear in the drift: it would over-estimate d'' and let a barrier pass its margin."""
    obstacles = [CylinderObstacle((0.6, 0.1), 0.1, 0.4)]
    dm = DistanceModel(tiago, obstacles, DistanceOptions(influence_m=1.0, self_collision=False))
    q = tiago.configuration(tiago.neutral_coordinates())
    v = np.zeros(tiago.nv)
    v[2] = 1.0  # the planar joint's yaw rate
    (pair,) = [p for p in dm.evaluate(q, v).pairs if p.kind == "footprint"]
    assert pair.jacobian @ v == pytest.approx(0.0, abs=1.2e-5)  # omega |centre offset|: the centre is 1.1e-5 m off
    assert pair.drift_m_s2 == pytest.approx(0.0, abs=2e-5)  # omega^2 |centre offset| = 1.1e-5


# ----------------------------------------------------------------------------- vertex pairs
def test_prism_witnesses_are_the_nearest_points_of_the_prisms(rng):
    """For random points around a cylinder and a turned box: the distance is the prefilter's (_prism_distances), the
    nearest point lies on the prism (its own distance 0) at that distance from the point, the normal points from the
    point to it, and no other point of the prism (sampled: the prism's own points nearest to nearby points) is
    closer."""
    obstacles = [CylinderObstacle((0.3, -0.2), 0.15, 0.6), BoxObstacle((-0.4, 0.5), (0.5, 0.2), 0.8, yaw_rad=0.7)]
    prisms = vertices._prisms(obstacles)
    points = rng.uniform(-1.5, 1.5, (400, 3)) + np.array([0.0, 0.0, 0.5])
    for k in range(len(obstacles)):
        d, nearest, normal = vertices.prism_witnesses(points, prisms, k)
        np.testing.assert_allclose(d, vertices._prism_distances(points, prisms)[k], rtol=0, atol=1e-14)
        outside = d > 0
        assert outside.sum() > 300
        np.testing.assert_allclose(vertices._prism_distances(nearest, prisms)[k], 0.0, atol=1e-12)
        np.testing.assert_allclose(np.linalg.norm(nearest - points, axis=1)[outside], d[outside], atol=1e-12)
        np.testing.assert_allclose(normal[outside] * d[outside, None], (nearest - points)[outside], atol=1e-12)
        others = vertices.prism_witnesses(points + rng.normal(scale=0.05, size=points.shape), prisms, k)[1]
        assert (np.linalg.norm(others - points, axis=1) >= d - 1e-12).all()


def test_vertex_pairs_are_the_hull_vertices_near_the_pair_with_their_own_rates(tiago, rng):
    """With a vertex band, each polytope part near an obstacle adds its vertices within the band of its distance
    (not its witness point): each is no nearer than the pair (coal's distance is the hull's smallest), at most the
    band farther, and its Jacobian is the rate of the vertex's distance (central differences, step h = 1e-6: a vertex
    is a material point and its distance to the prism is C1 outside it; d'' jumps where the vertex crosses between
    the prism's face, edge and corner regions, so the truncation is up to h |jump| / 2, rounding 1e-10 / h; measured
    2.1e-6 at h = 1e-5 on a box edge: tolerance 1e-6 at h = 1e-6)."""
    band, h, checked = 0.03, 1e-6, 0
    for _ in range(6):
        q, v = _state(tiago, rng, 1.5)
        world = _world_near(tiago, rng, q)
        dm = DistanceModel(tiago, world, DistanceOptions(influence_m=0.5, vertex_band_m=band, self_collision=False))
        cl = dm.evaluate(q, v)
        plain = DistanceModel(tiago, world, DistanceOptions(influence_m=0.5, self_collision=False)).evaluate(q, v)
        assert [n for n, kind in zip(cl.names, cl.kinds) if kind != "vertex"] == list(plain.names)
        pair_distance = dict(zip(plain.names, plain.distances_m))
        plus, minus = (dm.evaluate(pin.integrate(tiago.model, q, s * h * v), v) for s in (1.0, -1.0))
        plus_d, minus_d = dict(zip(plus.names, plus.distances_m)), dict(zip(minus.names, minus.distances_m))
        for k in np.flatnonzero(np.array(cl.kinds) == "vertex"):
            name = cl.names[k]
            d_pair = pair_distance[(name[0].split(" vertex ")[0], name[1])]
            assert d_pair - 1e-9 <= cl.distances_m[k] <= d_pair + band
            if name in plus_d and name in minus_d:
                fd = (plus_d[name] - minus_d[name]) / (2 * h)
                assert cl.jacobians[k] @ v == pytest.approx(fd, abs=1e-6), name
                checked += 1
    assert checked >= 10
