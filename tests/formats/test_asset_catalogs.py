"""formats/asset_catalogs.py: Blender's blender_assets.cats.txt read and merged - the
species' catalog deterministic, the user's catalogs (and comments, and order) kept
through a merge, nothing written twice, a file that is not a catalog file refused by name."""

from __future__ import annotations

import uuid

import pytest

from treegen_addon.formats import asset_catalogs as cats

USER_FILE = ("# my library\n"
             "VERSION 1\n"
             "\n"
             "0b8f2a34-1111-4222-8333-944455556666:Rocks/Granite:Rocks-Granite\n"
             "# trees I drew by hand\n"
             "6c3a9d10-aaaa-4bbb-8ccc-0123456789ab:Trees/Hand drawn:Trees-Hand drawn\n")


def test_a_species_catalog_is_the_same_every_run_and_differs_by_species():
    oak = cats.species_catalog("oak")
    assert oak == cats.species_catalog("oak")
    assert oak[1:] == ("TreeGen/oak", "TreeGen-oak")
    assert uuid.UUID(oak[0]).version == 5
    assert cats.species_catalog("birch")[0] != oak[0]


def test_a_label_cannot_break_the_line_format():
    u, path, simple = cats.species_catalog("my:odd/label")
    assert ":" not in path and path.count("/") == 1 and ":" not in simple
    (parsed,) = cats.parse(cats.merged(None, [(u, path, simple)]))
    assert parsed == (u, path, simple)


def test_a_new_file_has_the_version_line_and_the_catalog():
    oak = cats.species_catalog("oak")
    text = cats.merged(None, [oak])
    lines = [ln for ln in text.splitlines() if ln and not ln.startswith("#")]
    assert lines == ["VERSION 1", ":".join(oak)]


def test_merging_keeps_the_users_catalogs_line_for_line_and_appends_ours():
    oak, birch = cats.species_catalog("oak"), cats.species_catalog("birch")
    text = cats.merged(USER_FILE, [oak, birch, oak])
    assert text.startswith(USER_FILE)
    assert text[len(USER_FILE):] == f"{':'.join(oak)}\n{':'.join(birch)}\n"
    assert [c[1] for c in cats.parse(text)] == ["Rocks/Granite", "Trees/Hand drawn",
                                               "TreeGen/oak", "TreeGen/birch"]


def test_a_catalog_already_there_is_not_added_again_even_when_the_user_renamed_it():
    oak = cats.species_catalog("oak")
    assert cats.merged(cats.merged(USER_FILE, [oak]), [oak]) is None
    renamed = USER_FILE + f"{oak[0]}:Forest/Oaks:Forest-Oaks\n"
    assert cats.merged(renamed, [oak]) is None


def test_a_file_without_its_last_newline_still_gets_whole_lines():
    oak = cats.species_catalog("oak")
    text = cats.merged(USER_FILE.rstrip("\n"), [oak])
    assert text.endswith("\n" + ":".join(oak) + "\n")
    assert len(cats.parse(text)) == 3


@pytest.mark.parametrize("text, message", [
    ("0b8f2a34-1111-4222-8333-944455556666:Rocks:Rocks\n", "VERSION 1"),
    ("VERSION 2\n", "VERSION 1"),
    ("VERSION 1\nnot-a-uuid:Rocks:Rocks\n", "is not a UUID"),
    ("VERSION 1\njust some words\n", "not UUID:path:name"),
])
def test_a_file_that_is_not_a_catalog_file_is_refused_naming_the_line(text, message):
    with pytest.raises(cats.CatalogError, match=message) as err:
        cats.parse(text, "lib/blender_assets.cats.txt")
    assert "lib/blender_assets.cats.txt: line" in str(err.value)


def test_update_writes_atomically_and_only_when_something_is_missing(tmp_path):
    path = tmp_path / cats.FILE_NAME
    path.write_text(USER_FILE)
    path.chmod(0o640)
    oak = cats.species_catalog("oak")
    assert cats.update(tmp_path, [oak]) is True
    assert path.read_text() == USER_FILE + ":".join(oak) + "\n"
    assert path.stat().st_mode & 0o777 == 0o640
    stamp = path.stat().st_mtime_ns
    assert cats.update(tmp_path, [oak]) is False
    assert path.stat().st_mtime_ns == stamp
    assert sorted(p.name for p in tmp_path.iterdir()) == [cats.FILE_NAME]


def test_update_leaves_a_bad_file_as_it_was(tmp_path):
    path = tmp_path / cats.FILE_NAME
    path.write_bytes(b"\xff\xfe not text")
    with pytest.raises(cats.CatalogError, match="not UTF-8"):
        cats.update(tmp_path, [cats.species_catalog("oak")])
    assert path.read_bytes() == b"\xff\xfe not text"
    assert sorted(p.name for p in tmp_path.iterdir()) == [cats.FILE_NAME]
