"""Scenes from Python: joints, assign, bake and deform, against the `bulge` command."""
import numpy as np
import pytest

import bulgekit
from conftest import read_obj


def test_joints_and_animations_of_the_demo_arm(demo_project):
    scene = bulgekit.load_scene(demo_project / "wire" / "arm.gltf")
    names = [j.name for j in scene.joints]
    assert names[:2] == ["shoulder", "elbow"]
    shoulder = scene.joints[0]
    assert shoulder.bulge is not None and shoulder.bulge.code == 2
    assert all(j.bulge is None for j in scene.joints[1:])
    assert [a.name for a in scene.animations] == ["elbow_bend"]


def test_assign_and_unassign_round_trip(demo_project, tmp_path):
    scene = bulgekit.load_scene(demo_project / "wire" / "arm.gltf")
    scene.assign("elbow", 5, factor=0.5, angle=45, mirror=True)
    scene.unassign("shoulder")
    path = tmp_path / "arm.glb"
    scene.save(path)
    again = bulgekit.load_scene(path)
    bulges = {j.name: j.bulge for j in again.joints}
    assert bulges["shoulder"] is None
    assert bulges["elbow"] == bulgekit.Bulge(5, factor=0.5, angle=45, mirror=True)
    with pytest.raises(bulgekit.SceneError, match="nowhere"):
        scene.assign("nowhere", 5)


def test_a_missing_scene_raises_scene_error(tmp_path):
    with pytest.raises(bulgekit.SceneError):
        bulgekit.load_scene(tmp_path / "none.gltf")


def test_bake_adds_a_target_per_bulged_joint(demo_project, bulge, tmp_path):
    catalogue = bulgekit.find_project(project_dir=demo_project).load().catalogue
    scene = bulgekit.load_scene(demo_project / "wire" / "arm.gltf")
    result = scene.bake(catalogue)
    assert [t["joint"] for t in result.targets] == ["shoulder"]
    assert result.animations == 1 and result.samples > 0
    ours = tmp_path / "ours.glb"
    scene.save(ours)
    theirs = tmp_path / "theirs.glb"
    assert bulge("bake", demo_project / "wire" / "arm.gltf", "-o", theirs).returncode == 0
    # The same file but for the provenance record `bulge bake` adds (docs/rebake.md): an
    # in-memory Scene may have been changed since it was read, so its bake records none.
    assert bulgekit.bake_provenance(ours) is None
    assert bulgekit.bake_provenance(theirs)["scene"] == "arm.gltf"
    assert glb_without_provenance(ours) == glb_without_provenance(theirs)


def glb_without_provenance(path):
    """A .glb's JSON (without asset.extras.bulgekit) and BIN chunk."""
    import json
    import struct
    data = path.read_bytes()
    json_length = struct.unpack("<I", data[12:16])[0]
    document = json.loads(data[20:20 + json_length])
    extras = document["asset"].get("extras", {})
    extras.pop("bulgekit", None)
    if not extras:
        document["asset"].pop("extras", None)
    return document, data[20 + json_length:]


@pytest.mark.parametrize("time", [0.0, 0.7, 1.0])
def test_deform_matches_the_command(demo_project, bulge, tmp_path, time):
    catalogue = bulgekit.find_project(project_dir=demo_project).load().catalogue
    scene = bulgekit.load_scene(demo_project / "wire" / "arm.gltf")
    (mesh,) = scene.deform(catalogue, animation="elbow_bend", time=time)
    obj = tmp_path / "arm.obj"
    result = bulge("deform", demo_project / "wire" / "arm.gltf", "-o", obj, "--time", time)
    assert result.returncode == 0, result.stderr
    expected = np.array(read_obj(obj), dtype=np.float64)
    assert mesh.positions.shape == expected.shape
    np.testing.assert_allclose(mesh.positions, expected, atol=1e-5)
    (plain,) = scene.deform(catalogue, time=time, bulges=False)
    if time > 0:
        assert np.abs(plain.positions - mesh.positions).max() > 1e-3


def test_an_unknown_animation_is_named(demo_project):
    catalogue = bulgekit.find_project(project_dir=demo_project).load().catalogue
    scene = bulgekit.load_scene(demo_project / "wire" / "arm.gltf")
    with pytest.raises(bulgekit.SceneError, match="elbow_bend"):
        scene.deform(catalogue, animation="walk")
