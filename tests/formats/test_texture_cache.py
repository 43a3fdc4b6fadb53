"""The generated textures' disk cache (formats/texture_cache.py): an entry comes back as it
was written, and a stale, missing or damaged one reads as None (the caller paints again)."""

import json

import pytest

from treegen_addon.formats import texture_cache

PAYLOAD = b"\x89PNG\r\n\x1a\n" + bytes(range(256)) * 4


def _key(**extra):
    return texture_cache.make_key(what="image", part="bark", texture="furrowed", map="color",
                                  size=512, **extra)


def _files(folder):
    return sorted(folder.iterdir())


def test_an_entry_comes_back_as_written(tmp_path):
    assert texture_cache.write(tmp_path, _key(), PAYLOAD, {"mean": [0.1, 0.2, 0.3, 1.0]})
    assert texture_cache.read(tmp_path, _key()) == (PAYLOAD, {"mean": [0.1, 0.2, 0.3, 1.0]})
    # Another texture is another entry; it is not there yet.
    assert texture_cache.read(tmp_path, _key(texture_variant=2)) is None
    assert [p.suffix for p in _files(tmp_path)] == [".bin", ".json"]


def test_the_key_holds_the_version_and_the_painting_code(tmp_path, monkeypatch):
    key = _key()
    assert key["treegen"] and len(key["code"]) == 64
    texture_cache.write(tmp_path, key, PAYLOAD, {})
    # A new release reads none of the old entries (a new key, so another file name) ...
    monkeypatch.setattr(texture_cache, "_version", lambda: "99.0.0")
    assert texture_cache.read(tmp_path, _key()) is None
    # ... nor does an edited generator.
    monkeypatch.undo()
    monkeypatch.setattr(texture_cache, "code_digest", lambda: "0" * 64)
    assert texture_cache.read(tmp_path, _key()) is None


def test_an_entry_under_its_name_with_another_key_is_stale(tmp_path):
    texture_cache.write(tmp_path, _key(), PAYLOAD, {})
    head = next(p for p in _files(tmp_path) if p.suffix == ".json")
    doc = json.loads(head.read_text())
    doc["key"]["size"] = 256
    head.write_text(json.dumps(doc))
    assert texture_cache.read(tmp_path, _key()) is None


@pytest.mark.parametrize("damage", [
    lambda head, body: body.write_bytes(body.read_bytes()[:-1]),            # truncated
    lambda head, body: body.write_bytes(b"x" + body.read_bytes()[1:]),      # flipped bytes
    lambda head, body: body.unlink(),                                       # payload gone
    lambda head, body: head.unlink(),                                       # header gone
    lambda head, body: head.write_bytes(b"{not json"),
    lambda head, body: head.write_bytes(b"\xff\xfe\x00garbage"),
    lambda head, body: head.write_text("[1, 2]"),
    lambda head, body: head.write_text(json.dumps({**json.loads(head.read_text()),
                                                   "values": "no dict"})),
])
def test_a_damaged_entry_reads_as_none_and_is_replaced(tmp_path, damage):
    texture_cache.write(tmp_path, _key(), PAYLOAD, {"mean": [1, 1, 1, 1]})
    body, head = _files(tmp_path)
    damage(head, body)
    assert texture_cache.read(tmp_path, _key()) is None
    assert texture_cache.write(tmp_path, _key(), PAYLOAD, {"mean": [1, 1, 1, 1]})
    assert texture_cache.read(tmp_path, _key()) == (PAYLOAD, {"mean": [1, 1, 1, 1]})


def test_forget_removes_the_entry(tmp_path):
    texture_cache.write(tmp_path, _key(), PAYLOAD, {})
    texture_cache.forget(tmp_path, _key())
    assert _files(tmp_path) == [] and texture_cache.read(tmp_path, _key()) is None
    texture_cache.forget(tmp_path, _key())   # already gone: no error


def test_a_folder_that_cannot_be_written_is_no_cache(tmp_path):
    blocker = tmp_path / "file"
    blocker.write_text("a file where the folder should be")
    assert texture_cache.write(blocker / "textures", _key(), PAYLOAD, {}) is False
    assert texture_cache.read(blocker / "textures", _key()) is None


def test_default_folder(monkeypatch, tmp_path):
    monkeypatch.setenv(texture_cache.CACHE_DIR_ENV, str(tmp_path / "mine"))
    assert texture_cache.default_folder() == tmp_path / "mine"
    monkeypatch.delenv(texture_cache.CACHE_DIR_ENV)
    monkeypatch.setenv("XDG_CACHE_HOME", str(tmp_path / "xdg"))
    assert texture_cache.default_folder() == tmp_path / "xdg" / "treegen" / "textures"
