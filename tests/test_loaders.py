"""``robots.from_urdf``: robots the catalogue does not list, from their URDF files (example-robot-data's), the
catalogue's arms as calls to it, the refusals with the file, element and reason, and (slow) the README's
reach stack on a 3 cm circle in MuJoCo on arms loaded this way."""

import importlib.util
import os

import mujoco
import numpy as np
import pinocchio as pin
import pytest

import robots
from robots.urdf import example_robot_data_dir

ARM = """<robot name="two">
  <link name="base"/>
  <link name="l1"><inertial><mass value="1"/><origin xyz="0.1 0 0"/><inertia ixx="0.01" iyy="0.01" izz="0.01"
    ixy="0" ixz="0" iyz="0"/></inertial></link>
  <link name="l2"><inertial><mass value="0.5"/><origin xyz="0.1 0 0"/><inertia ixx="0.01" iyy="0.01" izz="0.01"
    ixy="0" ixz="0" iyz="0"/></inertial></link>
  <joint name="j1" type="{j1}"><parent link="base"/><child link="l1"/><axis xyz="0 0 1"/>{limit1}
    <dynamics damping="0.1" friction="{friction}"/></joint>
  <joint name="j2" type="revolute"><parent link="l1"/><child link="l2"/><origin xyz="0.2 0 0"/><axis xyz="0 1 0"/>
    <limit effort="5" velocity="2" lower="-2" upper="2"/>{extra}</joint>
</robot>"""


def _arm(j1="revolute", limit1='<limit effort="10" velocity="2" lower="-3" upper="3"/>', friction="0", extra=""):
    return ARM.format(j1=j1, limit1=limit1, friction=friction, extra=extra)


def _erd(rel):
    return os.path.join(example_robot_data_dir(), rel)


def test_a_urdf_text_gives_a_robot_both_models_agree_on():
    robot = robots.from_urdf(_arm(), verbose=False)
    assert robot.name == "two" and robot.na == 2 and robot.tool_frame == "l2"  # the end of the chain
    mj = robot.build_mujoco()
    data = mujoco.MjData(mj.model)
    rng = np.random.default_rng(1)
    for _ in range(3):
        q, v = rng.uniform(-1, 1, 2), rng.normal(size=2)
        mj.set_state(data, q, v)
        M = np.zeros((2, 2))
        mujoco.mj_fullM(mj.model, data, M)
        d = robot.model.createData()
        Mp = pin.crba(robot.model, d, q)
        np.testing.assert_allclose(M, np.triu(Mp) + np.triu(Mp, 1).T, atol=1e-10)
        h = pin.rnea(robot.model, d, q, v, np.zeros(2)) + robot.model.damping * v  # MuJoCo: damping is passive
        np.testing.assert_allclose(data.qfrc_bias - data.qfrc_passive, h, atol=1e-9)


def test_a_continuous_joint_is_one_hinge_angle_in_both_models():
    robot = robots.from_urdf(_arm(j1="continuous", limit1='<limit effort="10" velocity="2"/>'), verbose=False)
    assert robot.nq == 2 and robot.model.joints[1].shortname() == "JointModelRZ"
    assert robot.q_lower[0] == -robots.loaders.CONTINUOUS_RANGE and robot.q_upper[0] == robots.loaders.CONTINUOUS_RANGE
    assert any("continuous joint(s) ['j1']" in n for n in robot.model_notes)
    assert robot.mj_model.nq == 2
    kinova = robots.from_urdf(_erd("kinova_description/robots/kinova.urdf"), verbose=False)
    assert kinova.na == 6 and kinova.q_upper[0] == pytest.approx(2 * np.pi)  # the description's own limits kept


def test_coulomb_friction_is_removed_or_kept_and_said_so(capsys):
    removed = robots.from_urdf(_arm(friction="0.7"))
    assert "Coulomb joint friction removed from both models" in capsys.readouterr().err
    assert removed.mj_model.dof_frictionloss[0] == 0.0
    kept = robots.from_urdf(_arm(friction="0.7"), joint_friction="keep", verbose=False)
    assert "kept in MuJoCo only" in kept.model_notes[0] and "j1 0.7" in kept.model_notes[0]
    assert kept.mj_model.dof_frictionloss[0] == pytest.approx(0.7)
    assert robots.from_urdf(_arm(), verbose=False).model_notes == []


@pytest.mark.parametrize("text,message", [
    ("<robot name='x'><link name='a'>", r"<URDF text>: not valid XML at line 1, column \d+"),
    ("<mujoco model='x'/>", r"the root element is <mujoco>, expected <robot> \(an MJCF model\?"),
    (_arm(extra='<mimic joint="j1"/>'), r"<joint name='j2'> has a <mimic> tag.*locked_joints=\['j2'\]"),
    (_arm(j1="planar"), r"<joint name='j1' type='planar'>: planar joints are not supported"),
    (_arm(limit1='<limit effort="0" velocity="2" lower="-3" upper="3"/>'),
     r"<joint name='j1'>: an actuated joint needs <limit effort> > 0.*got '0'"),
    (_arm().replace("</robot>", '<joint name="j3" type="fixed"><parent link="base"/><child link="l2"/></joint></robot>'),
     r"link 'l2' is the child of both 'j2' and 'j3': a closed kinematic chain"),
])
def test_a_description_it_cannot_use_is_refused_with_the_element_and_reason(text, message):
    with pytest.raises(robots.URDFError, match=message):
        robots.from_urdf(text, verbose=False)


def test_other_bad_arguments_are_named(tmp_path):
    with pytest.raises(FileNotFoundError, match="no URDF file"):
        robots.from_urdf(str(tmp_path / "none.urdf"))
    with pytest.raises(robots.URDFError, match=r"locked_joints names unknown joint\(s\) \['jx'\]"):
        robots.from_urdf(_arm(), locked_joints=["jx"], verbose=False)
    with pytest.raises(KeyError, match="unknown frame 'tcp'"):
        robots.from_urdf(_arm(), tool_frame="tcp", verbose=False)
    with pytest.raises(ValueError, match="joint_friction must be 'remove' or 'keep'"):
        robots.from_urdf(_arm(), joint_friction="model")
    path = tmp_path / "bad.urdf"
    path.write_text("<robot name='x'><link name='a'></robot>")
    with pytest.raises(robots.URDFError, match=r"bad.urdf: not valid XML at line 1"):
        robots.from_urdf(str(path))


def test_the_catalogue_arms_are_calls_to_the_loader():
    panda = robots.load("panda")
    mine = robots.from_urdf(_erd("panda_description/urdf/panda.urdf"), tool_frame="panda_hand_tcp",
                            locked_joints=["panda_finger_joint1", "panda_finger_joint2"], ft_frame="panda_link8",
                            q_home=panda.q_home, verbose=False)
    assert [f.name for f in mine.model.frames] == [f.name for f in panda.model.frames]
    q = pin.randomConfiguration(panda.model)
    np.testing.assert_allclose(pin.crba(mine.model, mine.model.createData(), q),
                               pin.crba(panda.model, panda.model.createData(), q), atol=0)
    assert mine.payload.mass == pytest.approx(panda.payload.mass)


def test_a_legged_robot_of_your_own_stands_on_its_feet():
    solo = robots.from_urdf(_erd("solo_description/robots/solo12.urdf"), floating_base=True, name="solo12",
                            feet=[robots.Foot(f"{leg}_FOOT", "point", radius=0.016) for leg in ("FL", "FR", "HL", "HR")],
                            verbose=False)
    d = solo.model.createData()
    pin.framesForwardKinematics(solo.model, d, solo.q_home)
    lowest = min(d.oMf[solo.frame_id(f.frame)].translation[2] for f in solo.feet)
    assert lowest == pytest.approx(0.016, abs=1e-9)  # the lowest foot sphere touches z = 0
    assert len(solo.contact_spheres) == 4


@pytest.mark.slow
@pytest.mark.parametrize("name", ["ur3", "ur10", "z1", "kinova", "so100"])
def test_the_reach_stack_tracks_a_circle_on_arms_from_their_urdf(name):
    """The README stack, tool on a 3 cm circle (one turn in 2 s), MuJoCo closed loop: RMS < 1 mm after 1 s."""
    spec = importlib.util.spec_from_file_location(
        "own_robot", os.path.join(os.path.dirname(__file__), "..", "examples", "own_robot.py"))
    own = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(own)
    m = own.track_circle(own.load_arm(name))
    assert m["rms"] < 1e-3, m


# ------------------------------------------------------------------------------------------------ MJCF
MJCF = os.path.join(os.path.dirname(__file__), "..", "examples", "models", "panda.xml")

TWO_LINK = """<mujoco model="two"><worldbody><body name="b0"><geom type="box" size="0.05 0.05 0.05" mass="1"/>
  <body name="l1" {body}><joint name="j1" type="{kind}" axis="0 1 0" {limit}/>
    <geom type="capsule" fromto="0 0 0 0.3 0 0" size="0.03"/></body></body></worldbody>{extra}</mujoco>"""


def _mjcf(tmp_path, kind="hinge", limit='actuatorfrcrange="-5 5"', body="", extra=""):
    path = tmp_path / "model.xml"
    path.write_text(TWO_LINK.format(kind=kind, limit=limit, body=body, extra=extra))
    return str(path)


def test_an_mjcf_file_gives_the_robot_its_urdf_gives():
    """The Panda as MJCF (motors with ctrlrange, armature): the torque limits come from the motors, the armature
    is in both models (checked against MuJoCo at load), the wrist payload is the URDF's."""
    panda = robots.load("panda")
    mine = robots.from_mjcf(MJCF, tool_frame="panda_hand_tcp", ft_frame="panda_link8", q_home=panda.q_home,
                            verbose=False)
    np.testing.assert_allclose(mine.effort_limit, panda.effort_limit)
    np.testing.assert_allclose(mine.model.armature, 0.1)
    assert mine.payload.mass == pytest.approx(panda.payload.mass)
    np.testing.assert_allclose(mine.payload.com, panda.payload.com, atol=1e-6)
    worst = robots.check_against_mujoco(mine)
    assert max(worst.values()) < 1e-9
    assert mine.mj_model.nu == 7 and mine.mj_model.ngeom == 1  # its motors replaced by ours, the tool sphere


def test_a_floating_base_mjcf_has_its_free_joint(tmp_path):
    go2 = robots.load("go2")
    spec = mujoco.MjSpec.from_string(robots.urdf.add_mujoco_compiler_block(go2.urdf))
    spec.worldbody.first_body().add_freejoint(name="floating_base")
    path = tmp_path / "go2.xml"
    path.write_text(spec.to_xml())
    pose = {j: go2.q_home[7 + k] for k, j in enumerate(go2.joint_names)}
    mine = robots.from_mjcf(str(path), feet=go2.feet, q_home=pose, verbose=False)
    assert mine.floating_base and mine.nv == 18
    np.testing.assert_allclose(mine.q_home[2], go2.q_home[2], atol=2e-4)  # (to_xml rounds to 6 digits)


@pytest.mark.parametrize("kw,message", [
    (dict(kind="ball", limit=""), r"<joint name='j1' type='ball'>: ball joints are not supported"),
    (dict(limit=""), r"<joint name='j1'> has no torque limit"),
    (dict(extra='<equality><joint joint1="j1"/></equality>'), r"1 <equality> constraint\(s\)"),
    (dict(body='gravcomp="1"'), r"pinocchio's model and MuJoCo's disagree: qdd by"),
])
def test_an_mjcf_it_cannot_use_is_refused(tmp_path, kw, message):
    with pytest.raises(robots.DescriptionError, match=message):
        robots.from_mjcf(_mjcf(tmp_path, **kw), verbose=False)


def test_an_unreadable_mjcf_names_the_file(tmp_path):
    path = tmp_path / "broken.xml"
    path.write_text("<mujoco><worldbody><body></worldbody></mujoco>")
    with pytest.raises(robots.MJCFError, match=r"broken.xml: MuJoCo cannot read it: .*"):
        robots.from_mjcf(str(path))
    with pytest.raises(FileNotFoundError, match="no MJCF file"):
        robots.from_mjcf(str(tmp_path / "none.xml"))


def test_mjcf_joint_friction_is_removed_or_kept(tmp_path, capsys):
    path = _mjcf(tmp_path, limit='actuatorfrcrange="-5 5" frictionloss="0.3"')
    removed = robots.from_mjcf(path, verbose=False)
    assert removed.mj_model.dof_frictionloss[0] == 0.0 and "removed from both models" in removed.model_notes[0]
    kept = robots.from_mjcf(path, joint_friction="keep", verbose=False)
    capsys.readouterr()
    assert kept.mj_model.dof_frictionloss[0] == pytest.approx(0.3)
    assert "differs from the controller's model" in capsys.readouterr().err  # said when the simulation is built


# ------------------------------------------------------------------------------- feet, meshes, inertias
@pytest.mark.parametrize("rel,kind,frame,size", [
    ("a1_description/urdf/a1.urdf", "point", "FR_foot", 0.02),
    ("anymal_c_simple_description/urdf/anymal.urdf", "point", "LF_FOOT_contact", 0.03),  # sphere off the link origin
    ("g1_description/urdf/g1_29dof_rev_1_0.urdf", "surface", "left_ankle_roll_link_sole", (0.085, 0.025)),
])
def test_feet_are_found_from_the_descriptions_spheres(rel, kind, frame, size):
    robot = robots.from_urdf(_erd(rel), floating_base=True, feet="auto", fix_inertias=True, verbose=False)
    foot = next(f for f in robot.feet if f.frame == frame)
    assert foot.kind == kind
    if kind == "point":
        assert foot.radius == size and len(robot.feet) == 4
    else:
        assert (foot.half_length, foot.half_width) == pytest.approx(size) and len(robot.feet) == 2
        g1 = robots.load("g1")  # the catalogue's hand-placed sole: the same frame
        d, dg = robot.model.createData(), g1.model.createData()
        pin.framesForwardKinematics(robot.model, d, g1.q_home)
        pin.framesForwardKinematics(g1.model, dg, g1.q_home)
        np.testing.assert_allclose(d.oMf[robot.frame_id(frame)].translation,
                                   dg.oMf[g1.frame_id("left_sole")].translation, atol=1e-9)
    data = robot.model.createData()
    pin.framesForwardKinematics(robot.model, data, robot.q_home)
    assert min(data.oMf[robot.frame_id(f.frame)].translation[2] - f.radius for f in robot.feet) == pytest.approx(0, abs=1e-9)
    with pytest.raises(robots.URDFError, match="feet='auto' found no foot"):
        robots.from_urdf(_erd("go2_description/urdf/go2.urdf"), floating_base=True, feet="auto", verbose=False)


def test_the_visual_meshes_are_drawn_and_change_nothing_else():
    panda = robots.load("panda")
    assert any("replaced by the link's collision mesh" in n for n in panda.model_notes)  # its .dae visuals
    plain, drawn = panda.build_mujoco().model, panda.build_mujoco(visual=True).model
    assert plain.nmesh == 0 and drawn.nmesh >= 8
    robot_geoms = [g for g in range(drawn.ngeom) if drawn.geom_type[g] == mujoco.mjtGeom.mjGEOM_MESH]
    assert all(drawn.geom_contype[g] == 0 and drawn.geom_conaffinity[g] == 0 for g in robot_geoms)
    for m in (plain, drawn):
        d = mujoco.MjData(m)
        d.qpos[:] = panda.q_home
        mujoco.mj_forward(m, d)
        M = np.zeros((m.nv, m.nv))
        mujoco.mj_fullM(m, d, M)
        np.testing.assert_allclose(M, _full_M(panda, panda.q_home), atol=1e-12)


def _full_M(robot, q):
    M = pin.crba(robot.model, robot.model.createData(), q)
    return np.triu(M) + np.triu(M, 1).T


def test_impossible_inertias_are_refused_or_a_placeholder_made_massless():
    go1 = robots.from_urdf(_erd("go1_description/urdf/go1.urdf"), floating_base=True, feet="auto", verbose=False)
    assert any("placeholder mass" in n and "'base'" in n for n in go1.model_notes)
    assert go1.mj_model.nbody > 0  # MuJoCo compiles it
    bad = _arm().replace('<mass value="0.5"/>', '<mass value="0.5"/>').replace(
        'ixx="0.01" iyy="0.01" izz="0.01"\n    ixy="0" ixz="0" iyz="0"/></inertial></link>\n  <joint name="j1"',
        'ixx="0.01" iyy="0.01" izz="0.05"\n    ixy="0" ixz="0" iyz="0"/></inertial></link>\n  <joint name="j1"')
    with pytest.raises(robots.URDFError, match=r"<link name='l2'>: its inertia is not a rigid body's .*fix_inertias"):
        robots.from_urdf(bad, verbose=False)
    fixed = robots.from_urdf(bad, fix_inertias=True, verbose=False)
    assert any("lowered to the sum of the other two" in n for n in fixed.model_notes)
    assert fixed.mj_model.nbody > 0


def test_an_srdf_state_is_a_q_home():
    urdf = _erd("go1_description/urdf/go1.urdf")
    pose = robots.srdf_pose(urdf, _erd("go1_description/srdf/go1.srdf"), "standing")
    assert pose["FL_calf_joint"] == pytest.approx(-1.853)
    go1 = robots.from_urdf(urdf, floating_base=True, feet="auto", q_home=pose, verbose=False)
    assert go1.q_home[7 + go1.joint_index("FL_calf_joint")] == pytest.approx(-1.853)
    with pytest.raises(KeyError, match="no group_state 'sitting'"):
        robots.srdf_pose(urdf, _erd("go1_description/srdf/go1.srdf"), "sitting")


@pytest.mark.slow
def test_the_reach_stack_tracks_a_circle_on_an_arm_from_its_mjcf():
    spec = importlib.util.spec_from_file_location(
        "own_robot", os.path.join(os.path.dirname(__file__), "..", "examples", "own_robot.py"))
    own = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(own)
    panda = robots.from_mjcf(MJCF, tool_frame="panda_hand_tcp", q_home=robots.load("panda").q_home, verbose=False)
    m = own.track_circle(panda)
    assert m["rms"] < 1e-3, m


@pytest.mark.slow
def test_a_legged_robot_from_its_urdf_stands_and_sways():
    """examples/own_legged.py: the Go1 (not in the catalogue) tracks its CoM sway within 5 mm RMS (MuJoCo's CoM)."""
    import subprocess
    import sys

    out = subprocess.run([sys.executable, os.path.join(os.path.dirname(__file__), "..", "examples", "own_legged.py")],
                         capture_output=True, text=True, timeout=300, check=True).stdout
    rms = float(out.split("rms ")[1].split(" mm")[0])
    assert rms < 5.0, out


def test_a_urdf_mujoco_cannot_build_names_the_element():
    massless = _arm().replace('<mass value="0.5"/><origin xyz="0.1 0 0"/><inertia ixx="0.01" iyy="0.01" izz="0.01"',
                              '<mass value="0"/><origin xyz="0.1 0 0"/><inertia ixx="0" iyy="0" izz="0"')
    robots.from_urdf(massless, check=False, verbose=False)  # pinocchio builds it
    with pytest.raises(robots.URDFError, match=r"<URDF text>: MuJoCo cannot build it: .*'l2'"):
        robots.from_urdf(massless, verbose=False)


def test_unaligned_revolute_and_prismatic_axes_agree_with_mujoco():
    import osc
    import tasks

    text = _arm().replace('<axis xyz="0 0 1"/>', '<axis xyz="0.6 0 0.8"/>').replace(
        '<joint name="j2" type="revolute"><parent link="l1"/><child link="l2"/><origin xyz="0.2 0 0"/><axis xyz="0 1 0"/>',
        '<joint name="j2" type="prismatic"><parent link="l1"/><child link="l2"/><origin xyz="0.2 0 0"/>'
        '<axis xyz="0 0.6 0.8"/>')
    robot = robots.from_urdf(text, verbose=False)  # (checked against MuJoCo at load)
    assert [j.shortname() for j in robot.model.joints][1:] == ["JointModelRevoluteUnaligned",
                                                              "JointModelPrismaticUnaligned"]
    assert max(robots.check_against_mujoco(robot, samples=5).values()) < 1e-9
    tau, res = osc.Controller(robot, [tasks.PostureTask(kp=10.0), tasks.TorqueLimit()]).step(robot.q_home, np.zeros(2))
    g = pin.computeGeneralizedGravity(robot.model, robot.model.createData(), robot.q_home)
    np.testing.assert_allclose(tau, g, atol=1e-9)  # holding still at the reference: gravity compensation


def test_load_takes_a_path_too():
    ur3 = robots.load(_erd("ur_description/urdf/ur3_robot.urdf"), tool_frame="tool0", verbose=False)
    assert ur3.na == 6 and ur3.tool_frame == "tool0"
    assert robots.load(MJCF, verbose=False).na == 7
    with pytest.raises(FileNotFoundError, match="no URDF file"):
        robots.load("/nowhere/robot.urdf")
