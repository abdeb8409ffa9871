"""A mission's `[signatures]` table (issue #23, item 4): every drone one well-formed key of its
own, `swarmot mission keys` makes them, the written mission loads back with them."""

from __future__ import annotations

import os
import stat
from pathlib import Path

import pytest

import swarmot.cli
from swarmot.errors import KeyLoadError
from swarmot.mission import MissionError, load_mission, mission_toml
from swarmot.swarm.keys import generate_drone_keys, load_drone_key, public_keys_toml, write_drone_key
from swarmot.swarm.signatures import private_key_from_bytes, public_bytes

from .mission_texts import VALID

K1, K2, K3 = ("11" * 32), ("22" * 32), ("33" * 32)


def table(**keys: str) -> str:
    return "\n[signatures.public_keys]\n" + "".join(f'"{d}" = "{k}"\n' for d, k in keys.items())


def keys_of(**keys: str) -> str:
    return VALID + table(**keys)


def test_a_mission_lists_each_drones_public_key(write_mission):
    mission = load_mission(write_mission(VALID + f'\n[signatures]\npublic_keys = {{ "1" = "{K1}", "2" = "{K2}" }}\n'))
    assert mission.signatures is not None
    assert mission.signatures.as_dict() == {1: bytes.fromhex(K1), 2: bytes.fromhex(K2)}
    assert load_mission(write_mission(VALID)).signatures is None  # HMAC only


@pytest.mark.parametrize(("text", "message"), [
    (keys_of(**{"1": K1}), r"signatures\.public_keys: no public key for drone\(s\) 2 \(`swarmot mission keys"),
    (keys_of(**{"1": K1, "2": K1}), r"signatures\.public_keys\.2: the same key as drone 1"),
    (keys_of(**{"1": K1, "2": K2, "3": K3}), r"public_keys\.3: not a drone of this mission \(drones: 1, 2\)"),
    (keys_of(**{"1": K1, "x": K2}), r"signatures\.public_keys\.x: not a drone"),
    (keys_of(**{"1": K1, "2": K2[:-2]}), r"public_keys\.2: expected an Ed25519 public key as 64 hex digits, got"),
    (keys_of(**{"1": K1, "2": "zz" * 32}), r"public_keys\.2: expected an Ed25519 public key as 64 hex digits, got "
                                           "other characters"),
    (VALID + f'\n[signatures]\npublic_keys = {{ "1" = "{K1}", "2" = 5 }}\n', r"public_keys\.2: expected an Ed25519"),
    (VALID + "\n[signatures]\n", r"signatures\.public_keys: missing \(required\)"),
    (VALID + f'\n[signatures]\nkeys = {{ "1" = "{K1}" }}\n', r"signatures\.public_keys: missing"),
    (VALID + f'\n[signatures]\npublic_keys = {{ "1" = "{K1}", "2" = "{K2}" }}\nmode = "x"\n',
     r"signatures\.mode: unknown key"),
    (VALID + '\n[signatures]\npublic_keys = "keys/"\n', r"signatures\.public_keys: expected a table"),
])
def test_bad_key_tables_are_one_line_errors_naming_the_field(write_mission, text, message):
    with pytest.raises(MissionError, match=message):
        load_mission(write_mission(text))


def test_a_signed_mission_survives_mission_toml(write_mission, tmp_path):
    mission = load_mission(write_mission(keys_of(**{"1": K1, "2": K2})))
    again = tmp_path / "again.toml"
    again.write_text(mission_toml(mission, tmp_path))
    assert load_mission(again).signatures == mission.signatures


def test_mission_keys_writes_private_keys_0600_and_the_table(write_mission, tmp_path, capsys, monkeypatch):
    monkeypatch.setattr(swarmot.cli, "SUBCOMMANDS", ["mission"])
    path = write_mission(VALID)
    out = tmp_path / "keys"
    assert swarmot.cli.main(["mission", "keys", str(path), "-o", str(out)]) == 0
    printed = capsys.readouterr().out
    assert printed == (out / "public_keys.toml").read_text()
    for drone in (1, 2):
        key_file = out / f"drone-{drone}.key"
        assert stat.S_IMODE(key_file.stat().st_mode) == 0o600
        raw = load_drone_key(key_file)
        assert f'"{drone}" = "{public_bytes(private_key_from_bytes(raw)).hex()}"' in printed
    assert stat.S_IMODE(out.stat().st_mode) == 0o700
    signed = write_mission(VALID + "\n" + printed, "signed.toml")  # pasted in, it loads
    assert load_mission(signed).signatures is not None
    # a second run does not overwrite them
    assert swarmot.cli.main(["mission", "keys", str(path), "-o", str(out)]) == 2
    assert "drone-1.key' already exists" in capsys.readouterr().err


def test_a_drone_key_readable_by_others_is_refused(tmp_path):
    path = tmp_path / "drone-1.key"
    write_drone_key(path, bytes(range(32)))
    assert load_drone_key(path) == bytes(range(32))
    for mode in (0o640, 0o604, 0o644):
        os.chmod(path, mode)
        with pytest.raises(KeyLoadError, match=f"is accessible to other users \\(mode {mode:04o}\\).*chmod 600"):
            load_drone_key(path)


@pytest.mark.parametrize(("content", "message"), [
    ("", "holds 0 bytes"), ("zz\n", "not hex text"), ("00" * 31 + "\n", "holds 31 bytes"),
    ("0" * 5000, "5,000 bytes"),
])
def test_a_malformed_drone_key_file_is_refused_naming_it(tmp_path, content, message):
    path = tmp_path / "k"
    path.write_text(content)
    os.chmod(path, 0o600)
    with pytest.raises(KeyLoadError, match=f"drone key file '{path}'.*{message}"):
        load_drone_key(path)


def test_a_drone_key_that_is_not_a_regular_file_is_refused(tmp_path):
    fifo = tmp_path / "fifo"
    os.mkfifo(fifo, 0o600)
    with pytest.raises(KeyLoadError, match=r"FIFO.*not a regular file"):
        load_drone_key(fifo)
    with pytest.raises(KeyLoadError, match="does not exist"):
        load_drone_key(tmp_path / "none")


def test_generated_keys_are_distinct_and_match_the_table(tmp_path: Path):
    public = generate_drone_keys(tmp_path / "k", [1, 2, 3])
    assert len(set(public.values())) == 3
    for drone, key in public.items():
        assert public_bytes(private_key_from_bytes(load_drone_key(tmp_path / "k" / f"drone-{drone}.key"))) == key
    assert public_keys_toml(public).startswith("[signatures.public_keys]\n\"1\" = ")


def test_the_companion_needs_its_own_drone_key_on_a_signed_mission(write_mission, tmp_path, capsys, monkeypatch):
    monkeypatch.setattr(swarmot.cli, "SUBCOMMANDS", ["companion"])
    public = generate_drone_keys(tmp_path / "keys", [1, 2])
    signed = write_mission(VALID + public_keys_toml(public), "signed.toml")
    plain = write_mission(VALID)
    base = ["companion", "--id", "2", "--connect", "udpin://0.0.0.0:14999", "--flight", "ab" * 16,
            "--log", str(tmp_path / "log.jsonl")]
    cases = [
        ([*base, "--mission", str(signed)], "has per-drone signatures: give this drone its own key with --drone-key"),
        ([*base, "--mission", str(signed), "--drone-key", str(tmp_path / "keys" / "drone-1.key")],
         "the drone key is not drone 2's"),
        ([*base, "--mission", str(plain), "--drone-key", str(tmp_path / "keys" / "drone-2.key")],
         "has no [signatures] (HMAC only)"),
    ]
    for argv, message in cases:
        assert swarmot.cli.main(argv) == 2
        err = capsys.readouterr().err
        assert message in err and err.count("\n") == 1, err


# -- the operator's key (issue #22, item 5): what signs RETURN_ALL and LAND ---------------------

def test_the_operator_key_is_listed_next_to_the_drones_and_survives_mission_toml(write_mission, tmp_path):
    from swarmot.swarm.reports import OPERATOR_SENDER

    text = VALID + f'\n[signatures]\noperator = "{K3}"\npublic_keys = {{ "1" = "{K1}", "2" = "{K2}" }}\n'
    mission = load_mission(write_mission(text))
    assert mission.signatures is not None and mission.signatures.operator_key == bytes.fromhex(K3)
    assert mission.signatures.as_dict()[OPERATOR_SENDER] == bytes.fromhex(K3)
    again = tmp_path / "again.toml"
    again.write_text(mission_toml(mission, tmp_path))
    assert load_mission(again).signatures == mission.signatures


@pytest.mark.parametrize(("operator", "message"), [
    (K1, r"signatures\.operator: the same key as drone 1: a drone's key must not command the swarm"),
    (K1[:-2], r"signatures\.operator: expected the operator's Ed25519 public key as 64 hex digits"),
    ("zz" * 32, r"signatures\.operator: .* other characters"),
])
def test_a_bad_operator_key_is_a_one_line_error(write_mission, operator, message):
    text = VALID + f'\n[signatures]\noperator = "{operator}"\npublic_keys = {{ "1" = "{K1}", "2" = "{K2}" }}\n'
    with pytest.raises(MissionError, match=message):
        load_mission(write_mission(text))


def test_mission_keys_makes_the_operator_key_too(write_mission, tmp_path, capsys, monkeypatch):
    monkeypatch.setattr(swarmot.cli, "SUBCOMMANDS", ["mission"])
    out = tmp_path / "keys"
    assert swarmot.cli.main(["mission", "keys", str(write_mission(VALID)), "-o", str(out)]) == 0
    printed = capsys.readouterr().out
    key_file = out / "operator.key"
    assert stat.S_IMODE(key_file.stat().st_mode) == 0o600
    public = public_bytes(private_key_from_bytes(load_drone_key(key_file)))
    signed = load_mission(write_mission(VALID + "\n" + printed, "signed.toml"))
    assert signed.signatures is not None and signed.signatures.operator_key == public
