"""A scene file written by a user, outside systems/, with its own obstacle model.

Drake loads the directives from a string, so a model's ``file:`` must be a URL:
``package://...`` or ``file:///absolute/path.sdf``; a bare path is rejected.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from pc_drake.errors import SceneError
from pc_drake.paths import SYSTEMS_DIR
from pc_drake.scene import Scene

BOX_SDF = """<?xml version="1.0"?>
<sdf version="1.9">
  <model name="obstacle">
    <link name="base">
      <collision name="box"><pose>{x} 0 {z} 0 0 0</pose><geometry><box><size>{s} {s} {s}</size></box></geometry></collision>
      <visual name="box_visual"><pose>{x} 0 {z} 0 0 0</pose><geometry><box><size>{s} {s} {s}</size></box></geometry></visual>
    </link>
  </model>
</sdf>
"""


def write_user_scene(folder: Path, file_entry: str, name: str = "my_scene") -> Path:
    """arm4_crafted plus one more model, ``file_entry``, welded to the world."""
    text = (SYSTEMS_DIR / "arm4_crafted.yaml").read_text().rstrip("\n") + f"""
  - add_model:
      name: obstacle
      file: {file_entry}
  - add_weld:
      parent: world
      child: obstacle::base
"""
    path = folder / f"{name}.yaml"
    path.write_text(text)
    return path


@pytest.fixture(scope="module")
def user_files(tmp_path_factory):
    folder = tmp_path_factory.mktemp("user_scene")
    sdf = folder / "box.sdf"
    # Behind the arm (the crafted wall is at +x), at shoulder height, within reach.
    sdf.write_text(BOX_SDF.format(x=-0.25, z=0.3, s=0.2))
    return folder, sdf


@pytest.fixture(scope="module")
def user_scene(user_files):
    folder, sdf = user_files
    return Scene.load(write_user_scene(folder, sdf.as_uri()))


def test_user_scene_loads_from_a_path(user_scene, user_files):
    folder, _ = user_files
    assert user_scene.name == "my_scene"
    assert user_scene.config.path == (folder / "my_scene.yaml").resolve()
    assert user_scene.plant.HasModelInstanceNamed("obstacle")
    assert user_scene.dof == 4


def test_user_scene_hash_differs_from_builtin(user_scene, scene_by_name):
    builtin = scene_by_name("arm4_crafted")
    assert user_scene.hash != builtin.hash
    assert len(user_scene.hash) == 16


def test_hash_covers_the_model_files(user_files, tmp_path):
    """Same scene text, different obstacle file contents: the hash must change."""
    _, sdf = user_files
    other = tmp_path / "box.sdf"
    other.write_text(sdf.read_text())
    path = write_user_scene(tmp_path, other.as_uri())
    first = Scene.load(path).hash
    assert Scene.load(path).hash == first
    other.write_text(BOX_SDF.format(x=-0.25, z=0.3, s=0.25))
    assert Scene.load(path).hash != first


def test_extra_obstacle_only_removes_free_space(user_scene, scene_by_name):
    builtin = scene_by_name("arm4_crafted")
    q = builtin.sample_uniform(400, np.random.default_rng(5))
    free_builtin = builtin.is_free(q)
    free_user = user_scene.is_free(q)
    assert not np.any(free_user & ~free_builtin), "adding an obstacle made a configuration free"
    blocked = free_builtin & ~free_user
    assert blocked.any(), "the extra box blocks nothing; move it into the arm's reach"
    # The box is what blocks them: the user scene's environment clearance drops below d_min there.
    clear_user = user_scene.clearance(q[blocked], workers=1)
    clear_builtin = builtin.clearance(q[blocked], workers=1)
    assert np.all(clear_user.environment < user_scene.d_min)
    assert np.all(clear_builtin.environment >= builtin.d_min)
    np.testing.assert_allclose(clear_user.self, clear_builtin.self, atol=1e-9)


def test_bare_absolute_path_is_a_clean_scene_error(user_files, tmp_path):
    """Drake rejects ``file: /abs/path.sdf`` in directives read from a string; it must be a SceneError."""
    _, sdf = user_files
    path = write_user_scene(tmp_path, str(sdf), name="bare")
    try:
        scene = Scene.load(path)
    except SceneError as exc:
        message = str(exc)
        assert "\n" not in message
        assert str(sdf) in message and "directives" in message
    else:  # if pc_drake ever accepts bare paths, the obstacle must really be there
        assert scene.plant.HasModelInstanceNamed("obstacle")


PANDA_SCENE = """description: a Franka Panda from example-robot-data beside the user's own table
robot:
  model_instance: panda
  srdf: package://example-robot-data/robots/panda_description/srdf/panda.srdf
planning: {d_min: 0.01, d_max: 0.1, path_resolution: 0.01}
package_paths:
  my_cell: ./cell
directives:
- add_model: {name: panda, file: "package://example-robot-data/robots/panda_description/urdf/panda.urdf"}
- add_weld: {parent: world, child: "panda::panda_link0"}
- add_model: {name: obstacle, file: "package://my_cell/table.sdf"}
- add_weld: {parent: world, child: "obstacle::base"}
"""


def test_any_example_robot_data_robot_and_the_users_own_package_load(tmp_path):
    """Panda's meshes are converted on first use like the UR5's (not a UR5-only subset), and
    `package_paths` registers the user's folder: its file counts in the scene hash."""
    (tmp_path / "cell").mkdir()
    (tmp_path / "cell" / "table.sdf").write_text(BOX_SDF.format(x=0.6, z=0.2, s=0.3))
    path = tmp_path / "panda.yaml"
    path.write_text(PANDA_SCENE)
    scene = Scene.load(path)
    assert scene.dof == 9 and "panda_joint1" in scene.joint_names  # 7 arm joints + 2 fingers
    q = np.array([0, 0, 0, -1.5, 0, 1.5, 0.7, 0.02, 0.02])
    assert scene.is_free(q)
    assert scene.clearance(q).environment[0] < 0.5  # the table is in the scene
    first = scene.hash
    (tmp_path / "cell" / "table.sdf").write_text(BOX_SDF.format(x=0.6, z=0.2, s=0.4))
    assert Scene.load(path).hash != first


@pytest.mark.parametrize("entry,match", [("package_paths: [a]", "must map package names"),
                                         ("package_paths: {my_cell: ./nowhere}", "no folder")])
def test_bad_package_paths_are_one_line_errors(tmp_path, entry, match):
    path = tmp_path / "bad.yaml"
    path.write_text(PANDA_SCENE.replace("package_paths:\n  my_cell: ./cell", entry))
    with pytest.raises(SceneError, match=match) as info:
        Scene.load(path)
    assert "\n" not in str(info.value)


def test_fixed_joints_are_welded_where_the_scene_says(tmp_path):
    """The Panda's fingers held at 2 cm (prismatic) and a revolute joint welded too: the robot keeps
    the other joints, and Drake's kinematics put the welded bodies where the positions say."""
    (tmp_path / "cell").mkdir()
    (tmp_path / "cell" / "table.sdf").write_text(BOX_SDF.format(x=0.6, z=0.2, s=0.3))
    text = PANDA_SCENE.replace("  srdf:", "  fixed_joints: {panda_finger_joint1: 0.02, panda_finger_joint2: 0.02}\n  srdf:")
    (tmp_path / "panda7.yaml").write_text(text)
    scene = Scene.load(tmp_path / "panda7.yaml")
    assert scene.dof == 7 and not any("finger" in j for j in scene.joint_names)
    poses = scene.body_poses(np.array([0, 0, 0, -1.5, 0, 1.5, 0.7]))
    left = np.linalg.inv(poses["panda_hand"]) @ poses["panda_leftfinger"]
    right = np.linalg.inv(poses["panda_hand"]) @ poses["panda_rightfinger"]
    np.testing.assert_allclose([left[1, 3], right[1, 3]], [0.02, -0.02], atol=1e-9)
    (tmp_path / "panda6.yaml").write_text(text.replace("{panda_finger_joint1: 0.02,", "{panda_joint7: 0.5, "
                                                                                    "panda_finger_joint1: 0.02,"))
    assert Scene.load(tmp_path / "panda6.yaml").dof == 6
    for bad, match in (("{nope: 0.1}", "no joint 'nope'"), ("{panda_joint1: .nan}", "finite positions")):
        (tmp_path / "bad.yaml").write_text(text.replace(
            "{panda_finger_joint1: 0.02, panda_finger_joint2: 0.02}", bad))
        with pytest.raises(SceneError, match=match):
            Scene.load(tmp_path / "bad.yaml")


def test_an_srdf_planning_group_plans_its_joints_and_holds_the_rest(tmp_path):
    """`robot.group: arm` (the Panda SRDF's group of 7 joints): the fingers are held at the SRDF's
    'default' group state (finger 1 at 0.001 m), a finger without a stored value at 0 clipped into
    its limits, a `fixed_joints` entry over the state; a group state by name; a chain group; errors."""
    (tmp_path / "cell").mkdir()
    (tmp_path / "cell" / "table.sdf").write_text(BOX_SDF.format(x=0.6, z=0.2, s=0.3))
    text = PANDA_SCENE.replace("  srdf:", "  group: arm\n  srdf:")
    (tmp_path / "group.yaml").write_text(text)
    scene = Scene.load(tmp_path / "group.yaml")
    assert scene.joint_names == [f"panda_joint{i}" for i in range(1, 8)]
    q = np.array([0, 0, 0, -1.5, 0, 1.5, 0.7])
    poses = scene.body_poses(q)
    left = np.linalg.inv(poses["panda_hand"]) @ poses["panda_leftfinger"]
    right = np.linalg.inv(poses["panda_hand"]) @ poses["panda_rightfinger"]
    np.testing.assert_allclose([left[1, 3], right[1, 3]], [0.001, 0.0], atol=1e-9)
    # the same robot as welding the fingers by hand at those positions
    by_hand = PANDA_SCENE.replace("  srdf:", "  fixed_joints: {panda_finger_joint1: 0.001, panda_finger_joint2: 0.0}\n"
                                              "  srdf:")
    (tmp_path / "by_hand.yaml").write_text(by_hand)
    other = Scene.load(tmp_path / "by_hand.yaml")
    for name, pose in other.body_poses(q).items():
        np.testing.assert_allclose(poses[name], pose, atol=1e-12)
    assert scene.clearance(q[None]).environment[0] == pytest.approx(other.clearance(q[None]).environment[0])
    # fixed_joints overrides the state for a joint outside the group, and may not hold a group joint
    (tmp_path / "over.yaml").write_text(text.replace("  group: arm\n", "  group: arm\n  fixed_joints: "
                                                     "{panda_finger_joint2: 0.03}\n"))
    poses = Scene.load(tmp_path / "over.yaml").body_poses(q)
    right = np.linalg.inv(poses["panda_hand"]) @ poses["panda_rightfinger"]
    assert right[1, 3] == pytest.approx(-0.03)
    srdf = tmp_path / "chain.srdf"
    srdf.write_text('<robot name="panda"><group name="shoulder"><chain base_link="panda_link0" '
                    'tip_link="panda_link3"/></group><group name="wrist"><joint name="panda_joint7"/>'
                    '<group name="shoulder"/></group><group_state name="ready" group="wrist">'
                    '<joint name="panda_joint4" value="-2.0"/></group_state></robot>')
    chain = text.replace("  group: arm\n", "  group: wrist\n  group_state: ready\n").replace(
        "package://example-robot-data/robots/panda_description/srdf/panda.srdf", str(srdf))
    (tmp_path / "chain.yaml").write_text(chain)
    wrist = Scene.load(tmp_path / "chain.yaml")
    assert wrist.joint_names == ["panda_joint1", "panda_joint2", "panda_joint3", "panda_joint7"]  # the plant's order
    for bad, match in (("  group: hands\n", "not a group of the SRDF .*arm"),
                       ("  group: arm\n  group_state: nope\n", "not a group state"),
                       ("  group: arm\n  fixed_joints: {panda_joint1: 0.1}\n", "holds joints of the planning group"),
                       ("  group: arm\n  fixed_joints: {nope: 0.1}\n", "no revolute or prismatic joint 'nope'")):
        (tmp_path / "bad.yaml").write_text(text.replace("  group: arm\n", bad))
        with pytest.raises(SceneError, match=match) as info:
            Scene.load(tmp_path / "bad.yaml")
        assert "\n" not in str(info.value)
    (tmp_path / "nosrdf.yaml").write_text(text.replace(
        "  srdf: package://example-robot-data/robots/panda_description/srdf/panda.srdf\n", ""))
    with pytest.raises(SceneError, match="needs robot.srdf"):
        Scene.load(tmp_path / "nosrdf.yaml")


def test_self_clearance_slows_the_robot_as_its_links_approach(tmp_path):
    """planning.self_clearance: the speed model's distance is min(environment, self), computed by
    Drake for both; without it the self-distance only matters at contact."""
    text = (SYSTEMS_DIR / "ur5_single_cabinet.yaml").read_text()
    assert "  path_resolution: 0.01\n" in text
    (tmp_path / "self.yaml").write_text(text.replace("  path_resolution: 0.01\n",
                                                     "  path_resolution: 0.01\n  self_clearance: true\n"))
    plain, with_self = Scene.load("ur5_single_cabinet"), Scene.load(tmp_path / "self.yaml")
    q = plain.sample_free(400, np.random.default_rng(3))
    s_plain, s_self = plain.speed(q), with_self.speed(q)
    clear = plain.clearance(q, influence=0.15)
    expected = np.clip(np.minimum(clear.environment, clear.self), plain.d_min, plain.d_max) / plain.d_max
    np.testing.assert_allclose(s_self, expected, atol=1e-9)
    assert np.all(s_self <= s_plain + 1e-12)
    assert np.any(s_self < s_plain - 0.05)  # some free configurations have links closer than the obstacles
    (tmp_path / "bad.yaml").write_text(text.replace("  path_resolution: 0.01\n",
                                                    "  path_resolution: 0.01\n  self_clearance: sometimes\n"))
    with pytest.raises(SceneError, match="self_clearance"):
        Scene.load(tmp_path / "bad.yaml")
