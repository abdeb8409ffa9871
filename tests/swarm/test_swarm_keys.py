"""Mission key loading: file or environment, with clear errors."""

from __future__ import annotations

import os
import stat

import pytest

from swarmot.swarm import KeyLoadError, generate_key_file, load_key


def test_generated_key_file_loads_back_and_is_private(tmp_path):
    path = tmp_path / "mission.key"
    key = generate_key_file(path)
    assert len(key) == 32
    assert load_key(path) == key
    assert stat.S_IMODE(os.stat(path).st_mode) == 0o600


def test_generate_refuses_to_overwrite_unless_asked(tmp_path):
    path = tmp_path / "mission.key"
    first = generate_key_file(path)
    with pytest.raises(KeyLoadError, match="already exists"):
        generate_key_file(path)
    assert generate_key_file(path, overwrite=True) != first


def test_key_from_environment(monkeypatch):
    monkeypatch.setenv("SWARMOT_KEY", "ab" * 16)
    assert load_key() == bytes([0xAB]) * 16
    monkeypatch.setenv("OTHER_KEY_VAR", " " + "cd" * 20 + "\n")
    assert load_key(env="OTHER_KEY_VAR") == bytes([0xCD]) * 20


@pytest.mark.parametrize(
    "content, message",
    [("", "empty"), ("  \n", "empty"), ("abcd", "at least 16"), ("zz" * 16, "not hex"), ("abc", "not hex")],
)
def test_bad_key_files(tmp_path, content, message):
    path = tmp_path / "k"
    path.write_text(content)
    with pytest.raises(KeyLoadError, match=message):
        load_key(path)


def test_missing_file_and_missing_env(tmp_path, monkeypatch):
    with pytest.raises(KeyLoadError, match="does not exist"):
        load_key(tmp_path / "nope")
    monkeypatch.delenv("SWARMOT_KEY", raising=False)
    with pytest.raises(KeyLoadError, match=r"\$SWARMOT_KEY"):
        load_key()
    monkeypatch.setenv("SWARMOT_KEY", "")
    with pytest.raises(KeyLoadError, match="empty"):
        load_key()


def test_key_errors_are_value_errors_for_the_cli():
    assert issubclass(KeyLoadError, ValueError)


def test_unreadable_and_binary_key_files(tmp_path):
    with pytest.raises(KeyLoadError, match="cannot read"):
        load_key(tmp_path)  # a directory
    binary = tmp_path / "bin"
    binary.write_bytes(b"\xff\xfe" * 20)
    with pytest.raises(KeyLoadError, match="not hex"):
        load_key(binary)


def test_key_files_others_can_read_are_warned_about(tmp_path):
    from swarmot.swarm.keys import key_warnings

    path = tmp_path / "k.key"
    key = generate_key_file(path)
    assert key_warnings(key, path, bundled_mission=False) == []
    for mode in (0o644, 0o640, 0o604, 0o660):
        os.chmod(path, mode)
        (warning,) = key_warnings(key, path, bundled_mission=False)
        assert f"mode {mode:04o}" in warning and f"chmod 600 {path}" in warning


def test_the_bundled_demo_key_is_warned_about_outside_the_bundled_missions():
    from pathlib import Path

    from swarmot.swarm.keys import is_demo_key, key_warnings

    demo_file = Path(__file__).resolve().parents[2] / "missions" / "default.key"
    demo = load_key(demo_file)
    assert is_demo_key(demo) and not is_demo_key(b"x" * 32)
    assert key_warnings(demo, demo_file, bundled_mission=True) == []
    (warning,) = key_warnings(demo, demo_file, bundled_mission=False)
    assert "bundled demo key" in warning and "anyone can forge" in warning


def test_one_hex_key_decoder_for_key_files_and_missions(tmp_path):
    """The mission loader's key_file and `load_key` decode the same text the same way."""
    from swarmot import hexkey
    from swarmot.mission import loader
    from swarmot.swarm import keys

    assert loader.MIN_KEY_BYTES is keys.MIN_KEY_BYTES is hexkey.MIN_KEY_BYTES
    text = "00112233 44556677\n8899aabb ccddeeff\n"
    path = tmp_path / "k.key"
    path.write_text(text)
    assert hexkey.key_from_hex(text) == keys.load_key(path) == bytes.fromhex("00112233445566778899aabbccddeeff")
