"""Projects from Python: finding, making, safe edits with the confirmation as an argument."""
import pytest

import bulgekit


def test_init_and_find_from_a_folder_inside(tmp_path):
    project = bulgekit.init_project(tmp_path / "hero")
    assert project.misc_data.is_dir() and project.wire.is_dir()
    inside = project.wire / "deep"
    inside.mkdir()
    assert bulgekit.find_project(start=inside).root == project.root
    assert bulgekit.find_project(project_dir=project.root).root == project.root
    read = project.load()
    assert read.ok and read.catalogue.find(5).name == "Generic"


def test_no_project_raises_project_error(tmp_path, monkeypatch):
    monkeypatch.delenv("BULGE_PROJECT", raising=False)
    with pytest.raises(bulgekit.ProjectError, match="bulge init"):
        bulgekit.find_project(start=tmp_path)


def test_an_edit_is_saved_with_a_backup(tmp_path):
    project = bulgekit.init_project(tmp_path / "p")
    before = project.catalogue_path.read_text()
    summary = project.edit(lambda c: bulgekit.rename_definition(c, 5, "Generic Bulge"))
    assert summary.status == "saved"
    assert project.load().catalogue.find(5).name == "Generic Bulge"
    assert (project.misc_data / "bulge_types.bak").read_text() == before


def test_an_exception_inside_the_edit_leaves_the_file_and_is_raised_again(tmp_path):
    project = bulgekit.init_project(tmp_path / "p")
    before = project.catalogue_path.read_text()

    def edit(catalogue):
        bulgekit.rename_definition(catalogue, 5, "Changed")
        raise KeyError("stop")

    with pytest.raises(KeyError):
        project.edit(edit)
    assert project.catalogue_path.read_text() == before


def test_a_change_to_a_referenced_definition_needs_yes(demo_project):
    project = bulgekit.find_project(project_dir=demo_project)
    (reference,) = [r for r in project.references() if r.code == 2]
    catalogue_before = project.catalogue_path.read_text()
    rename = lambda c: bulgekit.rename_definition(c, 2, "Renamed")
    with pytest.raises(bulgekit.ConfirmationRequired) as refused:
        project.edit(rename, touched_codes=[2])
    assert refused.value.references[0].joint == reference.joint
    assert reference.joint in str(refused.value)
    assert project.catalogue_path.read_text() == catalogue_before
    assert project.edit(rename, touched_codes=[2], yes=True).status == "saved"
    assert project.load().catalogue.find(2).name == "Renamed"
    # Back as it was, for the other tests that share the demo project.
    project.edit(lambda c: bulgekit.rename_definition(c, 2, "Biceps"), touched_codes=[2], yes=True)
