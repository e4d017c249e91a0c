"""Collision avoidance (``tasks.CollisionAvoidance``): coal's distances against MuJoCo's ``mj_geomDistance`` (an
independent oracle), the row's Jacobian against a finite difference of the distance, the fade-in's continuity at
the edge of the band, the checks, and (slow) ``panda-obstacle`` in MuJoCo."""

import mujoco
import numpy as np
import pinocchio as pin
import pytest

import osc
import robots
import tasks
from osc.validation.scenarios.collision import measuring_shapes

LINKS = ["panda_link4", "panda_link5", "panda_link7", "panda_hand_tcp"]


@pytest.fixture(scope="module")
def panda():
    return robots.load("panda")


def _setup(panda, centre, radius=0.04, **kw):
    caps = tasks.link_capsules(panda, LINKS, 0.04)
    ob = tasks.Sphere(radius)
    ob.set_pose(centre)
    col = tasks.CollisionAvoidance([(c, ob) for c in caps], **kw)
    ctrl = osc.Controller(panda, [tasks.FrameTask("panda_hand_tcp"), tasks.PostureTask(), col, tasks.TorqueLimit()])
    return ctrl, col, caps, ob


def test_coal_distances_are_mujocos(panda):
    rng = np.random.default_rng(0)
    centre = np.array([0.3, 0.1, 0.55])
    ctrl, col, caps, ob = _setup(panda, centre, activation=1.0)
    _against_mujoco(panda, ctrl, col, caps, robots.SphereObstacle(tuple(centre), 0.04), rng, 5, 1e-6)


def _against_mujoco(panda, ctrl, col, caps, obst, rng, samples: int, tol: float):
    """The rows' distances (coal) against MuJoCo's mj_geomDistance from ``obst`` to the same capsules."""
    shapes = measuring_shapes(caps)
    mj = panda.build_mujoco([obst, shapes])
    data = mujoco.MjData(mj.model)
    fromto = np.zeros(6)
    for _ in range(samples):
        q = panda.q_home + rng.normal(scale=0.3, size=7)
        ctrl.step(q, np.zeros(7))
        mj.set_state(data, q)
        for k, g in enumerate(shapes.geom_ids):
            d_mj = mujoco.mj_geomDistance(mj.model, data, obst.geom_id, g, 2.0, fromto)
            assert col.error[k] == pytest.approx(d_mj, abs=tol)


def test_the_row_is_the_distance_rate(panda):
    """A q̇ = ḋ: the row against a central difference of the distance along a joint velocity."""
    centre = np.array([0.307, 0.1, 0.59])
    ctrl, col, caps, ob = _setup(panda, centre, activation=0.5)
    rng = np.random.default_rng(1)
    q, v = panda.q_home + rng.normal(scale=0.05, size=7), rng.normal(size=7)
    ctrl.step(q, v)
    rows, d0 = col.A_qdd.copy(), col.error.copy()
    h = 1e-6
    dists = []
    for s in (+1, -1):
        ctrl.reset()
        ctrl.step(pin.integrate(panda.model, q, s * h * v), v)
        dists.append(col.error.copy())
    fd = (dists[0] - dists[1]) / (2 * h)
    active = np.isfinite(d0) & (d0 < 0.5)
    assert active.sum() >= 2
    np.testing.assert_allclose(rows[active] @ v, fd[active], atol=1e-5)


def test_the_row_fades_in_without_a_step(panda):
    """At the edge of the band the bound is the loose floor; it tightens continuously as the distance shrinks."""
    ctrl, col, caps, ob = _setup(panda, [0.0, 0.0, 0.0], activation=0.1, margin=0.02)
    ctrl.step(panda.q_home, np.zeros(7))
    d = pin.Data(panda.model)
    pin.framesForwardKinematics(panda.model, d, panda.q_home)
    p = d.oMf[panda.frame_id("panda_hand_tcp")].translation
    lows = []
    for gap in (0.1 - 1e-5, 0.1 - 2e-5, 0.09, 0.08):  # the tool sphere's distance (its 1 mm segment points down)
        ob.set_pose(p + np.array([0.0, 0.0, -(0.04 + 0.04 + 1e-3 + gap)]))
        ctrl.step(panda.q_home, np.zeros(7))
        k = int(np.argmin(col.error))
        lows.append(col.lower[k])
    assert lows[0] == pytest.approx(-tasks.collision.FADE_FLOOR, rel=1e-3)
    assert abs(lows[1] - lows[0]) < 1.0 and lows[2] > lows[1] and lows[3] > lows[2]


def test_bad_arguments_are_named(panda):
    sph = tasks.Sphere(0.1)
    cap = tasks.Capsule(0.05, [0, 0, 0], [0, 0, 0.1], frame="panda_link7")
    with pytest.raises(ValueError, match="has no robot shape"):
        tasks.CollisionAvoidance([(sph, tasks.Sphere(0.1))])
    with pytest.raises(TypeError, match=r"pairs must be \(Shape, Shape\) tuples"):
        tasks.CollisionAvoidance([(cap, "table")])
    with pytest.raises(ValueError, match=r"activation \(0.01 m\) must exceed margin \(0.02 m\)"):
        tasks.CollisionAvoidance([(cap, sph)], margin=0.02, activation=0.01)
    with pytest.raises(ValueError, match="only world shapes move"):
        cap.set_pose([0, 0, 0])
    with pytest.raises(ValueError, match="Sphere radius"):
        tasks.Sphere(-1.0)
    with pytest.raises(KeyError, match="unknown frame 'panda_link99'"):
        osc.Controller(panda, [tasks.CollisionAvoidance([(tasks.Sphere(0.1, frame="panda_link99"), sph)])])


@pytest.mark.slow
def test_panda_obstacle_keeps_the_margin_in_mujoco():
    from osc.validation import scenarios

    res = scenarios.get("panda-obstacle")()
    assert res.passed, "\n" + res.table()
    assert res.metrics["min_distance"].measured >= 0.02 - 1e-3


@pytest.mark.slow
def test_a_moving_obstacle_makes_the_elbow_yield_and_the_tool_hold():
    from osc.validation import scenarios

    res = scenarios.get("panda-moving-obstacle")()
    assert res.passed, "\n" + res.table()
    assert res.metrics["elbow_yield"].measured > 0.05  # the sphere's path crosses the elbow: it had to move


def test_self_collision_pairs_skip_neighbours_and_what_overlaps_by_construction():
    from osc.validation.scenarios.collision import G1_ARM

    g1 = robots.load("g1")
    shapes = tasks.link_capsules(g1, [f"left_{n}" for n in G1_ARM], 0.035)
    pairs = tasks.self_collision_pairs(g1, shapes)
    names = {(a.frame, b.frame) for a, b in pairs}
    assert ("left_shoulder_yaw_link", "left_elbow_link") not in names  # parent–child joints
    assert ("left_wrist_roll_link", "left_hand_contact") not in names  # the hand sphere ends its forearm capsule
    assert ("left_shoulder_yaw_link", "left_wrist_roll_link") in names


@pytest.mark.slow
def test_g1_crossing_its_hands_keeps_its_arms_apart_and_balances():
    from osc.validation import scenarios

    res = scenarios.get("g1-self-collision")()
    assert res.passed, "\n" + res.table()


def test_a_failed_tick_names_the_collision_pairs_at_their_margin(panda):
    """A hard tool target inside the obstacle: the relaxed QP keeps the margin (the task gives way) and the
    fallback names the pair that held it."""
    d = pin.Data(panda.model)
    pin.framesForwardKinematics(panda.model, d, panda.q_home)
    p = d.oMf[panda.frame_id("panda_hand_tcp")].translation
    caps = tasks.link_capsules(panda, LINKS, 0.04)
    ob = tasks.Sphere(0.04, name="ball")
    ob.set_pose(p + np.array([0.0, 0.0, -0.09]))  # 1 cm below the tool sphere's surface
    col = tasks.CollisionAvoidance([(c, ob) for c in caps], margin=0.02, activation=0.1)
    tool = tasks.PositionTask("panda_hand_tcp", kp=100.0, hard=True)
    ctrl = osc.Controller(panda, [tool, col, tasks.PostureTask(), tasks.TorqueLimit()])
    tool.set_position_reference(p + np.array([0.0, 0.0, -0.5]))  # straight through the ball, as hard as it gets
    _tau, res = ctrl.step(panda.q_home, np.zeros(7))
    assert res.fallback is not None and "collision pairs at their margin: " in res.fallback
    assert "capsule:panda_hand_tcp–ball" in res.fallback
    k = [c.frame for c, _ in col.pairs].index("panda_hand_tcp")
    assert col.A_qdd[k] @ res.qdd >= col.lower[k] - 1e-6  # the relaxed QP kept the row


def test_far_pairs_are_dropped_by_the_broad_phase():
    from osc.validation import scenarios

    sc = scenarios.get("panda-obstacle")
    st = sc.setup(sc.resolve({"decoy_pairs": "46"}), 0.1)
    q, v = st.sim.state()
    _tau, res = st.controller.step(q, v)
    avoid = st.context["avoid"]
    assert res.solved and avoid.dim == 50
    assert np.all(np.isinf(avoid.error[4:]))  # the decoys 2 m away: no distance query
    assert np.all(np.isfinite(avoid.error[:4]) | np.isinf(avoid.error[:4]))


def _octahedron(path, a=0.05):
    v = [(a, 0, 0), (-a, 0, 0), (0, a, 0), (0, -a, 0), (0, 0, a), (0, 0, -a)]
    f = [(1, 3, 5), (3, 2, 5), (2, 4, 5), (4, 1, 5), (3, 1, 6), (2, 3, 6), (4, 2, 6), (1, 4, 6)]
    path.write_text("".join(f"v {x} {y} {z}\n" for x, y, z in v) + "".join(f"f {i} {j} {k}\n" for i, j, k in f))
    return str(path)


def test_a_mesh_obstacle_is_measured_as_mujoco_measures_it(panda, tmp_path):
    """A convex mesh (an octahedron, OBJ): coal's distances in the compiled rows against MuJoCo's to the same mesh."""
    path = _octahedron(tmp_path / "octa.obj")
    rng = np.random.default_rng(3)
    centre = np.array([0.35, 0.05, 0.6])
    caps = tasks.link_capsules(panda, LINKS, 0.04)
    mesh = tasks.Mesh(path, placement=centre, scale=1.0)
    col = tasks.CollisionAvoidance([(c, mesh) for c in caps], activation=1.0)
    ctrl = osc.Controller(panda, [tasks.FrameTask("panda_hand_tcp"), tasks.PostureTask(), col, tasks.TorqueLimit()])
    _against_mujoco(panda, ctrl, col, caps, robots.MeshObstacle(tuple(centre), path=path), rng, 4, 1e-5)
    with pytest.raises(FileNotFoundError, match="no mesh file"):
        tasks.Mesh(str(tmp_path / "none.stl"))


def test_the_robots_own_collision_meshes_make_a_self_collision_preset(panda):
    """The Panda's URDF collision geometry: 9 meshes (their convex hulls) and 8 finger boxes; parent–child links
    and the pairs touching at q_home left out; a controller with all of them solves within the tick."""
    shapes = tasks.robot_shapes(panda)
    assert len(shapes) == len(panda.collision_geometry) == 17
    assert sum(isinstance(s, tasks.Mesh) for s in shapes) == 9 and sum(isinstance(s, tasks.Box) for s in shapes) == 8
    pairs = tasks.self_collision_pairs(panda, shapes)
    names = {(a.frame, b.frame) for a, b in pairs}
    assert ("panda_link1", "panda_link2") not in names and ("panda_link2", "panda_link7") in names
    col = tasks.CollisionAvoidance(pairs, margin=0.01, activation=0.05)
    ctrl = osc.Controller(panda, [tasks.FrameTask("panda_hand_tcp"), tasks.PostureTask(), col, tasks.TorqueLimit()])
    _tau, res = ctrl.step(panda.q_home, np.zeros(7))
    assert res.solved
    queried = np.isfinite(col.error)
    assert queried.any() and np.all(col.error[queried] > 0.0)


@pytest.mark.parametrize("kind", ["box", "capsule"])
def test_box_and_capsule_obstacles_are_measured_as_mujoco_measures_them(panda, kind):
    rng = np.random.default_rng(4)
    centre = np.array([0.35, 0.05, 0.6])
    caps = tasks.link_capsules(panda, LINKS, 0.04)
    if kind == "box":
        shape, obst = tasks.Box([0.05, 0.03, 0.04], centre), robots.BoxObstacle(tuple(centre), half_extents=(0.05, 0.03, 0.04))
    else:
        shape = tasks.Capsule(0.03, centre - [0, 0, 0.1], centre + [0, 0, 0.1])
        obst = robots.CapsuleObstacle(tuple(centre), 0.03, half_length=0.1)
    col = tasks.CollisionAvoidance([(c, shape) for c in caps], activation=1.0)
    ctrl = osc.Controller(panda, [tasks.FrameTask("panda_hand_tcp"), tasks.PostureTask(), col, tasks.TorqueLimit()])
    _against_mujoco(panda, ctrl, col, caps, obst, rng, 4, 1e-6)
