"""bulgekit.stale_bakes / bulgekit.rebake / bulgekit.bake_provenance (docs/python.md, "Rebakes"),
checked against the real `bulge` command and hashlib."""
import hashlib
import shutil

import pytest

import bulgekit


@pytest.fixture()
def project(tmp_path, demo_project, bulge):
    """Three scenes using code 2 and one using code 5, nothing baked yet."""
    root = tmp_path / "proj"
    assert bulge("init", root).returncode == 0
    for name in "abcd":
        shutil.copy(demo_project / "wire" / "arm.gltf", root / "wire" / f"{name}.gltf")
    result = bulge("assign", root / "wire" / "d.gltf", "shoulder", "5")
    assert result.returncode == 0, result.stderr
    for backup in (root / "wire").glob("*.bak"):
        backup.unlink()
    return root


def stale_names(root, **options):
    return sorted(t.scene.name for t in bulgekit.stale_bakes([root], **options) if t.stale)


def test_stale_rebake_fresh(project, bulge):
    targets = bulgekit.stale_bakes([project])
    assert [t.scene.name for t in targets] == ["a.gltf", "b.gltf", "c.gltf", "d.gltf"]
    assert all(t.stale and [r.cause for r in t.reasons] == ["missing_output"] for t in targets)
    assert targets[0].output == project / "out" / "a_bulged.glb"

    seen = []
    result = bulgekit.rebake([project], jobs=2, progress=lambda done, total, scene:
                             seen.append((done, total, scene.name)))
    assert result.ok
    assert len(result.bakes) == 4 and all(b.ok and b.morph_targets == 1 for b in result.bakes)
    assert sorted(d for d, _, _ in seen) == [1, 2, 3, 4] and {t for _, t, _ in seen} == {4}
    assert stale_names(project) == []

    record = bulgekit.bake_provenance(project / "out" / "a_bulged.glb")
    scene_bytes = (project / "wire" / "a.gltf").read_bytes()
    assert record["scene_sha256"] == hashlib.sha256(scene_bytes).hexdigest()
    shown = bulge("show", "--project", project, "2", check=True).stdout
    assert record["definitions"] == [
        {"code": 2, "name": "Biceps", "sha256": hashlib.sha256(shown.encode()).hexdigest()}]
    assert record["options"] == {"tolerance": 0.001, "fps": 0.0, "quantize": False}
    # The same record that `bulge rebake --dry-run` trusts: nothing stale there either.
    dry = bulge("rebake", project, "--dry-run", check=True).stdout
    assert "0 of 4 bakes are stale" in dry

    # Definition 2 changes: exactly the three scenes that use it.
    catalogue = project / "misc_data" / "bulge_types"
    text = catalogue.read_text()
    assert "0.200000 0.190000 0.020000" in text
    catalogue.write_text(text.replace("0.200000 0.190000 0.020000", "0.200000 0.190000 0.030000"))
    stale = [t for t in bulgekit.stale_bakes([project]) if t.stale]
    assert [t.scene.name for t in stale] == ["a.gltf", "b.gltf", "c.gltf"]
    for t in stale:
        assert [(r.cause, r.code) for r in t.reasons] == [("definition_changed", 2)]
    d_before = (project / "out" / "d_bulged.glb").read_bytes()
    result = bulgekit.rebake([project])
    assert result.ok and sorted(b.target.scene.name for b in result.bakes) == [
        "a.gltf", "b.gltf", "c.gltf"]
    assert (project / "out" / "d_bulged.glb").read_bytes() == d_before
    assert bulgekit.rebake([project]).bakes == []

    # Options are part of the record.
    assert stale_names(project, quantize=True) == ["a.gltf", "b.gltf", "c.gltf", "d.gltf"]


def test_errors(project, tmp_path):
    with pytest.raises(bulgekit.ProjectError, match="misc_data"):
        bulgekit.stale_bakes([tmp_path / "nowhere"])
    with pytest.raises(bulgekit.ProjectError, match="not {project} or {name}"):
        bulgekit.stale_bakes([project], output_pattern="{project}/{scene}.glb")
    with pytest.raises(bulgekit.SceneError, match="tolerance"):
        bulgekit.rebake([project], tolerance=0)
    with pytest.raises(bulgekit.SceneError, match="no file"):
        bulgekit.bake_provenance(tmp_path / "missing.glb")
    assert bulgekit.bake_provenance(project / "wire" / "a.gltf") is None  # not a bake

    # A failing bake does not raise: its result says why.
    (project / "wire" / "a.gltf").write_text("{}")
    result = bulgekit.rebake([project])
    assert not result.ok
    failed = [b for b in result.bakes if not b.ok]
    assert [b.target.scene.name for b in failed] == ["a.gltf"]
    assert "asset" in failed[0].diagnostics[0].message


def test_progress_exception_is_raised(project):
    def progress(done, total, scene):
        raise RuntimeError("stop here")

    with pytest.raises(RuntimeError, match="stop here"):
        bulgekit.rebake([project], progress=progress)
