"""What the URDF importer refuses, each in one line naming the file and the joint or link: joints it
cannot derive (mimic, floating, planar, unless locked), trees without a tip, chains that do not
connect, bad locks, bodies that move no inertia (H singular), malformed numbers and trees, and XML
with a DTD (entity expansion, external entities)."""

from __future__ import annotations

import pytest
from coopgen_derive.describe.fields import DescriptionError
from coopgen_derive.describe.urdf import load_urdf
from urdf_files import PANDA, example_robot, inertial, joint, link, robot, two_joint_arm

MIMIC = robot(*two_joint_arm()).replace(
    '<joint name="j2" type="revolute">', '<joint name="j2" type="revolute"><mimic joint="j1"/>'
)


def _floating(kind: str) -> str:
    return robot(
        link("world"),
        joint("free", kind, "world", "base"),
        *two_joint_arm(),
    )


TREE = robot(
    link("base"),
    link("left", inertial(1.0, "0.1 0 0")),
    link("right", inertial(1.0, "0.1 0 0")),
    joint("left_joint", "revolute", "base", "left"),
    joint("right_joint", "revolute", "base", "right"),
)
POINT_ON_AXIS = robot(
    link("base"),
    link("l1", inertial(1.0, "0 0 0", diag="0 0 0")),  # a point mass on the joint's axis
    joint("j1", "revolute", "base", "l1", axis="0 0 1"),
)
MASSLESS_SLIDE = robot(
    link("base"),
    link("l1", inertial(1.0, "0.1 0 0")),
    link("l2"),
    joint("j1", "revolute", "base", "l1"),
    joint("p2", "prismatic", "l1", "l2", axis="1 0 0"),
)
ZERO_AXIS = robot(*two_joint_arm()).replace('axis xyz="0 1 0"', 'axis xyz="0 0 0"')
TWO_PARENTS = robot(*two_joint_arm(joint("j3", "fixed", "base", "l2")))
BAD_INERTIA = robot(
    link("base"), link("l1", inertial(1.0, diag="0.01 0.01 0.05")), joint("j1", "revolute", "base", "l1")
)
NEGATIVE_MASS = robot(link("base"), link("l1", inertial(-1.0)), joint("j1", "revolute", "base", "l1"))
NAN_ORIGIN = robot(*two_joint_arm()).replace('xyz="0 0 0.2"', 'xyz="0 nan 0.2"')
UNKNOWN_TYPE = robot(*two_joint_arm()).replace('name="j2" type="revolute"', 'name="j2" type="screw"')
DUPLICATE_LINK = robot(*two_joint_arm(link("l1")))
DUPLICATE_JOINT = robot(*two_joint_arm(joint("j2", "fixed", "l2", "l3"), link("l3")))
MISSING_CHILD = robot(*two_joint_arm(joint("j3", "fixed", "l2", "nowhere")))
TWO_INERTIALS = robot(*two_joint_arm()).replace('<link name="l2">', '<link name="l2">' + inertial(1.0))
ENTITY_BOMB = (
    '<?xml version="1.0"?>\n<!DOCTYPE robot [\n<!ENTITY a "aaaaaaaaaa">\n'
    '<!ENTITY b "&a;&a;&a;&a;&a;&a;&a;&a;">\n'
    '<!ENTITY c "&b;&b;&b;&b;&b;&b;&b;&b;&b;">\n]>\n<robot name="&c;"><link name="base"/></robot>\n'
)
SECRET = "top-secret-value"


def _xxe(secret_file) -> str:
    return (
        f'<?xml version="1.0"?>\n<!DOCTYPE robot [<!ENTITY x SYSTEM "file://{secret_file}">]>\n'
        '<robot name="r"><link name="&x;"/></robot>\n'
    )


CASES = {
    # name: (file text, load_urdf keyword arguments, what the message must name)
    "mimic": (MIMIC, {}, ["joint 'j2' mimics joint 'j1'", "--lock j2="]),
    "floating": (_floating("floating"), {}, ["joint 'free' is floating", "--lock free=0"]),
    "planar": (_floating("planar"), {}, ["joint 'free' is planar"]),
    "tree without tip": (TREE, {}, ["'left_joint' and 'right_joint' branch at link 'base'", "--tip"]),
    "tip not below base": (
        robot(*two_joint_arm()),
        {"base": "l2", "tip": "l1"},
        ["--tip link 'l1' is not below --base link 'l2'"],
    ),
    "unknown tip": (robot(*two_joint_arm()), {"tip": "hand"}, ["--tip link 'hand' is not in the file"]),
    "unknown base": (robot(*two_joint_arm()), {"base": "floor"}, ["--base link 'floor' is not in the file"]),
    "tip at base": (
        robot(*two_joint_arm()),
        {"tip": "base"},
        ["no moving joint between link 'base' and link 'base'"],
    ),
    "unknown lock": (robot(*two_joint_arm()), {"locks": {"j9": 0.0}}, ["--lock j9: no joint 'j9'"]),
    "lock outside limits": (
        robot(*two_joint_arm()),
        {"locks": {"j2": 1.5}},
        ["--lock j2=1.5: outside the joint's limits [-1.0, 1.0]"],
    ),
    "lock a fixed joint": (
        robot(*two_joint_arm(link("t"), joint("t_joint", "fixed", "l2", "t"))),
        {"locks": {"t_joint": 0.0}},
        ["joint 't_joint' is fixed already"],
    ),
    "lock floating off origin": (
        _floating("floating"),
        {"locks": {"free": 0.5}},
        ["--lock free=0.5", "only at 0"],
    ),
    "everything locked": (
        robot(*two_joint_arm()),
        {"locks": {"j1": 0.0, "j2": 0.0}},
        ["no moving joint below link 'base'"],
    ),
    "massless subtree": (
        robot(*two_joint_arm()).replace(inertial(0.5, "0.1 0 0"), ""),
        {},
        ["joint 'j2' moves no inertia about its axis", "singular"],
    ),
    "point mass on the axis": (POINT_ON_AXIS, {}, ["joint 'j1' moves no inertia about its axis"]),
    "massless slide": (MASSLESS_SLIDE, {}, ["joint 'p2' moves no mass"]),
    "zero axis": (ZERO_AXIS, {}, ["joint 'j2' <axis xyz> = [0.0, 0.0, 0.0]: the axis has no length"]),
    "two parents": (TWO_PARENTS, {}, ["link 'l2' is the child of two joints, 'j2' and 'j3'"]),
    "inertia breaks the triangle inequality": (
        BAD_INERTIA,
        {},
        ["link 'l1' <inertia>", "triangle inequality"],
    ),
    "negative mass": (NEGATIVE_MASS, {}, ["link 'l1' <mass> = -1.0"]),
    "nan origin": (NAN_ORIGIN, {}, ["joint 'j2' <origin xyz>", "finite"]),
    "unknown joint type": (UNKNOWN_TYPE, {}, ["screw"]),
    "duplicate link": (DUPLICATE_LINK, {}, ["link 'l1' is defined twice"]),
    "duplicate joint": (DUPLICATE_JOINT, {}, ["joint 'j2' is defined twice"]),
    "missing child": (MISSING_CHILD, {}, ["joint 'j3': child link 'nowhere' is not defined"]),
    "two inertials": (TWO_INERTIALS, {}, ["link 'l2' has more than one <inertial> in <link>"]),
    "not xml": ("<robot name='x'><link name='a'></robot>", {}, ["not well-formed XML"]),
    "not a robot": ('<?xml version="1.0"?><sdf/>', {}, ["<sdf>", "expected <robot>"]),
    "entity expansion": (ENTITY_BOMB, {}, ["DTD and entity declarations are not accepted"]),
    "no links": ('<?xml version="1.0"?><robot name="r"></robot>', {}, ["the file defines no <link>"]),
    "no robot name": (
        robot(*two_joint_arm()).replace(' name="test_arm"', ""),
        {},
        ["<robot> element has no name", "--name"],
    ),
    "bad --name": (robot(*two_joint_arm()), {"name": "a/b"}, ["--name 'a/b'", "not a valid name"]),
    "system name": (
        robot(*two_joint_arm(), name="../"),
        {},
        ["the robot name '../' cannot name a system", "--name"],
    ),
}


def test_a_robot_name_becomes_a_plain_system_name(tmp_path):
    """The URDF's robot name names a folder: whatever it holds, the system name has no path in it."""
    for given, expected in (("UR5e", "ur5e"), ("my robot", "my_robot"), ("../escape", "r____escape")):
        path = tmp_path / "arm.urdf"
        path.write_text(robot(*two_joint_arm(), name=given))
        assert load_urdf(path).name == expected


@pytest.mark.parametrize("case", sorted(CASES))
def test_rejected_in_one_line_naming_the_culprit(case, tmp_path):
    text, kwargs, expected = CASES[case]
    path = tmp_path / "robot.urdf"
    path.write_text(text)
    with pytest.raises(DescriptionError) as err:
        load_urdf(path, **kwargs)
    message = str(err.value)
    assert "\n" not in message and message.startswith(str(path)), message
    for part in expected:
        assert part in message, message


def test_external_entities_are_never_read(tmp_path):
    """An XXE file naming a local file is refused before anything is read; so is the same file in
    UTF-16, which a byte search for '<!DOCTYPE' cannot see (defusedxml refuses the DTD itself)."""
    secret = tmp_path / "secret.txt"
    secret.write_text(SECRET)
    for encoding in ("utf-8", "utf-16"):
        path = tmp_path / f"xxe-{encoding}.urdf"
        text = _xxe(secret)
        path.write_bytes(
            text.replace('encoding="utf-8"', "")
            .replace("?>", f' encoding="{encoding}"?>', 1)
            .encode(encoding)
        )
        with pytest.raises(DescriptionError) as err:
            load_urdf(path)
        assert "DTD and entity declarations are not accepted" in str(err.value)
        assert SECRET not in str(err.value)


def test_an_off_chain_joint_that_moves_must_be_locked():
    """Panda with --tip at the hand but its fingers free: the fingers ride on the chain's last body."""
    with pytest.raises(DescriptionError) as err:
        load_urdf(example_robot(PANDA), tip="panda_hand")
    message = str(err.value)
    assert "\n" not in message
    assert (
        "joint 'panda_finger_joint1' (prismatic) below link 'panda_link7' moves but is not on the chain"
        in message
    )
    assert "--lock panda_finger_joint1=VALUE" in message


def test_panda_without_locks_names_the_finger_mimic():
    """Unlocked, the fingers branch off the hand: the first refusal is the mimic joint."""
    with pytest.raises(DescriptionError) as err:
        load_urdf(example_robot(PANDA), locks={"panda_finger_joint1": 0.0})
    assert "joint 'panda_finger_joint2' mimics joint 'panda_finger_joint1'" in str(err.value)


def test_branches_off_the_fixed_base_are_ignored_with_a_tip(tmp_path):
    """A second arm on the same fixed base does not move with the first: with --tip it is dropped."""
    path = tmp_path / "tree.urdf"
    path.write_text(TREE)
    desc = load_urdf(path, tip="left")
    assert [lk.name for lk in desc.links] == ["left"] and desc.joint_names == ["left_joint"]


def test_a_floating_joint_above_the_base_is_outside_the_chain(tmp_path):
    path = tmp_path / "floating.urdf"
    path.write_text(_floating("floating"))
    assert load_urdf(path, base="base").joint_names == ["j1", "j2"]
    assert load_urdf(path, locks={"free": 0.0}).joint_names == ["j1", "j2"]


def test_nonphysical_inertia_off_the_arm_is_ignored(tmp_path):
    """Only the links an arm carries must be physical bodies: a bad inertia on the fixed base (which
    the arm never moves) is not its concern, as Pinocchio takes it too."""
    text = robot(*two_joint_arm()).replace(
        '<link name="base"></link>', link("base", inertial(1.0, diag="0.01 0.01 0.05"))
    )
    path = tmp_path / "base.urdf"
    path.write_text(text)
    assert load_urdf(path).n == 2
    assert load_urdf(path, name="renamed").name == "renamed"
