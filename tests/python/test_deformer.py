"""The deformer on numpy arrays: the same frames as `bulge deform`, no copies, the GIL released."""
import sys
import threading
import time

import numpy as np
import pytest

import bulgekit
from conftest import read_obj


@pytest.fixture(scope="module")
def arm(demo_project):
    catalogue = bulgekit.find_project(project_dir=demo_project).load().catalogue
    scene = bulgekit.load_scene(demo_project / "wire" / "arm.gltf")
    (primitive,) = scene.primitives
    skeleton = scene.skeleton(primitive.skin)
    return scene, catalogue, primitive, skeleton


def bind(arm, **changes):
    scene, catalogue, p, skeleton = arm
    arrays = dict(positions=p.positions, joints=p.joints, weights=p.weights, indices=p.indices,
                  normals=p.normals)
    arrays.update(changes)
    return bulgekit.bind(skeleton, catalogue, influences=p.influences, **arrays)


@pytest.mark.parametrize("time", [0.0, 0.5, 1.0, 1.4])
def test_numpy_frames_equal_the_command(arm, demo_project, bulge, tmp_path, time):
    scene = arm[0]
    bound = bind(arm)
    assert bound.copied == []
    pose = scene.pose(0, "elbow_bend", time)
    assert pose.shape == (bound.joint_count, 4, 4)
    positions = bound.deform(pose)
    obj = tmp_path / "arm.obj"
    assert bulge("deform", demo_project / "wire" / "arm.gltf", "-o", obj, "--time", time).returncode == 0
    np.testing.assert_allclose(positions, np.array(read_obj(obj)), atol=1e-6)


def test_frames_are_written_into_the_callers_array(arm):
    bound = bind(arm)
    pose = arm[0].pose(0, "elbow_bend", 1.0)
    out = np.empty((bound.vertex_count, 3), dtype=np.float32)
    normals = np.empty_like(out)
    result = bound.deform(pose, out=out, normals_out=normals)
    assert result is out or result.__array_interface__["data"][0] == out.__array_interface__["data"][0]
    assert np.isfinite(out).all()
    np.testing.assert_allclose(np.linalg.norm(normals, axis=1), 1.0, atol=1e-5)
    with pytest.raises(bulgekit.DeformError, match="float32"):
        bound.deform(pose, out=np.empty((bound.vertex_count, 3), dtype=np.float64))


def test_inputs_of_another_dtype_are_converted_and_said_so(arm):
    p = arm[2]
    bound = bind(arm, positions=p.positions.astype(np.float64), joints=p.joints.astype(np.int64))
    assert sorted(bound.copied) == ["joints", "positions"]
    pose = arm[0].pose(0, "elbow_bend", 1.0)
    np.testing.assert_array_equal(bound.deform(pose), bind(arm).deform(pose))


def test_amounts_follow_the_bend(arm):
    bound = bind(arm)
    (field,) = bound.fields
    assert field["code"] == 2
    rest = bound.amounts(arm[0].pose(0, "elbow_bend", 0.0))
    bent = bound.amounts(arm[0].pose(0, "elbow_bend", 1.0))
    assert rest[0] == pytest.approx(0.0, abs=1e-6)
    assert bent[0] > 0.5
    flat = bound.deform(arm[0].pose(0, "elbow_bend", 1.0), amounts=np.zeros(1, dtype=np.float32))
    assert np.abs(flat - bound.deform(arm[0].pose(0, "elbow_bend", 1.0))).max() > 1e-3


def test_bad_arrays_are_named(arm):
    p = arm[2]
    with pytest.raises(bulgekit.DeformError, match="weights"):
        bind(arm, weights=np.zeros(7, dtype=np.float32))
    with pytest.raises(bulgekit.DeformError, match=r"\(n, 4, 4\)"):
        bind(arm).deform(np.zeros((3, 3)))


def test_the_gil_is_released_while_a_frame_is_deformed(arm):
    """While one thread is inside deform, another runs Python code.

    The mesh is the arm 200 times over (about a million vertices, some
    milliseconds a frame on one thread). With a switch interval far longer
    than that (0.5 s), the only way the second thread can run during the call
    is that the call released the GIL. Then the call waits for the watcher to
    hand the GIL back, one switch interval later.
    """
    scene, catalogue, p, skeleton = arm
    copies = 200
    positions = np.concatenate([p.positions + np.float32(2 * i) * np.float32([1, 0, 0])
                                for i in range(copies)]).astype(np.float32)
    bound = bulgekit.bind(skeleton, catalogue, positions, np.tile(p.joints, (copies, 1)),
                          np.tile(p.weights, (copies, 1)), influences=p.influences)
    assert bound.vertex_count == copies * len(p.positions)
    pose = scene.pose(0, "elbow_bend", 1.0)
    out = np.empty((bound.vertex_count, 3), dtype=np.float32)
    bound.deform(pose, out=out)  # the first frame sizes the scratch
    # The watcher must be scheduled within the call (a millisecond or two),
    # which a loaded machine may not do for a while: ten tries in a row once
    # all missed while other tests ran on both cores. So up to 40 tries, 50 ms
    # apart, spread over two seconds of load; without the GIL released, every
    # one of them counts exactly 0.
    counts = []
    for _ in range(40):
        counts.append(count_while_inside(bound, pose, out))
        if counts[-1] > 0:
            break
        time.sleep(0.05)
    assert max(counts) > 0, counts


def count_while_inside(bound, pose, out):
    """How many loops another thread ran while this one was inside deform."""
    inside = threading.Event()
    counted = []

    def watcher():
        inside.wait()
        count = 0
        while inside.is_set():
            count += 1
        counted.append(count)

    thread = threading.Thread(target=watcher)
    thread.start()
    interval = sys.getswitchinterval()
    sys.setswitchinterval(0.5)
    try:
        inside.set()
        bound.deform(pose, out=out)
        inside.clear()
    finally:
        sys.setswitchinterval(interval)
    thread.join()
    return counted[0]
