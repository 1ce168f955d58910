"""Catalogues from Python: reading with diagnostics, writing back, and the edits."""
import pytest

import bulgekit

# Canonical definitions around one that is broken (angle 361): read and written
# back, the file must come out byte for byte.
TEXT = (
    'bulge: "Generic" code: 5\n'
    "angle: 0\n"
    "0.000000 0.000000 0.008335\n"
    "0.500000 0.500000 0.250000\n"
    "1.000000 1.000000 0.000000\n"
    "\n"
    'bulge: "Broken" code: 12\n'
    "angle: 361\n"
    "0 0 0\n"
    "1 1 0\n"
    "\n"
    'bulge: "Biceps" code: 7\n'
    "angle: 0\n"
    "0.000000 0.000000 0.000000\n"
    "1.000000 1.000000 0.000000\n"
)


def test_a_skipped_definition_is_reported_where_it_is_and_written_back_verbatim():
    read = bulgekit.read_catalogue(TEXT)
    assert not read.ok
    assert [d.name for d in read.catalogue.definitions] == ["Generic", "Biceps"]
    assert len(read.catalogue.skipped) == 1
    skipped = read.catalogue.skipped[0]
    assert skipped.before == 1
    assert skipped.text.startswith('bulge: "Broken" code: 12')
    (error,) = [d for d in read.diagnostics if d.severity == bulgekit.Severity.ERROR]
    # "angle: 361" is on line 8; the number starts at column 8.
    assert (error.line, error.column) == (8, 8)
    assert error.bulge == "Broken" and error.code == 12
    assert "361" in error.message
    assert error.format("bulge_types").startswith("bulge_types:8:8: error: ")
    assert bulgekit.write_catalogue(read.catalogue) == TEXT


def test_the_file_round_trip_keeps_every_byte(tmp_path):
    path = tmp_path / "bulge_types"
    path.write_text(TEXT)
    read = bulgekit.read_catalogue_file(path)
    bulgekit.save_catalogue_file(path, read.catalogue)
    assert path.read_text() == TEXT
    assert (tmp_path / "bulge_types.bak").read_text() == TEXT


def test_a_missing_file_raises_catalogue_error(tmp_path):
    with pytest.raises(bulgekit.CatalogueError, match="cannot read"):
        bulgekit.read_catalogue_file(tmp_path / "nothing_here")
    assert issubclass(bulgekit.CatalogueError, bulgekit.BulgeError)


def test_edits_change_the_catalogue_in_place():
    catalogue = bulgekit.read_catalogue(bulgekit.default_catalogue_text()).catalogue
    count = len(catalogue)
    report = bulgekit.add_definition(catalogue, "Triceps", like=5)
    assert len(catalogue) == count + 1
    added = catalogue.find(report.code)
    assert added.name == "Triceps"
    assert added.sections == catalogue.find(5).sections
    bulgekit.set_keypoint(catalogue, report.code, 0, 1, bulgekit.Keypoint(0.5, 0.6, 0.3))
    assert catalogue.find(report.code).sections[0].keypoints[1] == bulgekit.Keypoint(0.5, 0.6, 0.3)
    renamed = bulgekit.rename_definition(catalogue, report.code, "Generic")
    assert any("Generic" in w for w in renamed.warnings)
    bulgekit.remove_definition(catalogue, report.code)
    assert catalogue.find(report.code) is None and len(catalogue) == count


def test_a_refused_edit_leaves_the_catalogue_as_it_was():
    catalogue = bulgekit.read_catalogue(bulgekit.default_catalogue_text()).catalogue
    before = bulgekit.write_catalogue(catalogue)
    with pytest.raises(bulgekit.EditError):
        bulgekit.set_section(catalogue, 5, 0, [bulgekit.Keypoint(0.5, 0, 0), bulgekit.Keypoint(0.2, 1, 0)])
    assert bulgekit.write_catalogue(catalogue) == before


@pytest.mark.parametrize(
    "cli, edit",
    [
        (["rename", "5", 'bad"name'], lambda c: bulgekit.rename_definition(c, 5, 'bad"name')),
        (["recode", "5", "2147483648", "--yes"], lambda c: bulgekit.recode_definition(c, 5, 2147483648)),
        (["section", "5", "--angle", "400", "--keypoints", "0 0 0; 1 1 0"],
         lambda c: bulgekit.set_section(c, 5, 400, bulgekit.parse_keypoints("0 0 0; 1 1 0"))),
        (["rm", "99", "--yes"], lambda c: bulgekit.remove_definition(c, 99)),
    ],
)
def test_an_edit_raises_the_error_text_the_command_prints(tmp_path, bulge, cli, edit):
    project = bulgekit.init_project(tmp_path / "p")
    result = bulge(*cli, "--project", project.root)
    assert result.returncode == 1, result.stderr
    catalogue = project.load().catalogue
    with pytest.raises(bulgekit.EditError) as raised:
        edit(catalogue)
    assert str(raised.value)
    assert str(raised.value) in result.stderr
