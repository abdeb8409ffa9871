"""The per-mission key: where it comes from and what counts as good enough.

A key file holds the key as hex text (one line; `generate_key_file` writes 32 random bytes,
creating the file with mode 0600, so it is never readable by others, not even for a moment).
The environment variable holds the same hex text. Keys shorter than `MIN_KEY_BYTES` (128 bits)
are refused: the HMAC is only as strong as its key.

`key_warnings` says what is wrong with a key that works but should not be flown with, like
ssh does for private keys: a key file that others may read (any group or other permission
bit, as ssh's "UNPROTECTED PRIVATE KEY FILE" check), and the demo key bundled with swarmot
(`missions/default.key`), which everyone who has swarmot has, used outside the bundled
missions. These are warnings, not errors: the bundled key is public by design, and a git
checkout cannot keep a file's mode, so refusing would stop every demo.
"""

from __future__ import annotations

import hashlib
import os
import pathlib
import secrets
import stat

from swarmot import files
from swarmot.errors import KeyLoadError as KeyLoadError  # defined there, imported from here too
from swarmot.files import ErrorFactory, FileRefused
from swarmot.hexkey import MIN_KEY_BYTES, key_from_hex

GENERATED_KEY_BYTES = 32
MAX_KEY_FILE_BYTES = 4096  # a key is 64 hex digits; anything much longer is not a key file
DEFAULT_KEY_ENV = "SWARMOT_KEY"
# SHA-256 of the bundled demo key's bytes (missions/default.key): recognised by content, so a
# copy of it under another name is still the public demo key.
DEMO_KEY_SHA256 = "a28acc513f19c0548062e79b04c116af3959408e67c122ae5bd96d723c05e33c"


def parse_key(text: str, source: str) -> bytes:
    """Decode hex key text from `source` (used in error messages) and check its length."""
    if not text.strip():
        raise KeyLoadError(f"mission key from {source} is empty")
    try:
        key = key_from_hex(text)
    except ValueError:
        raise KeyLoadError(f"mission key from {source} is not hex text") from None
    if len(key) < MIN_KEY_BYTES:
        raise KeyLoadError(
            f"mission key from {source} is {len(key)} bytes; at least {MIN_KEY_BYTES} are required"
        )
    return key


def read_key_file(path: str | os.PathLike[str], error: ErrorFactory = KeyLoadError) -> str:
    """A key file's text: a regular file of at most MAX_KEY_FILE_BYTES, ASCII (else `error`,
    naming the file: a link to /dev/zero or a FIFO is refused at once, `swarmot.files`)."""
    data = _read_bounded(path, MAX_KEY_FILE_BYTES, "mission key file", error)
    try:
        return data.decode("ascii")
    except UnicodeDecodeError:
        raise error(f"mission key file {os.fspath(path)!r} is not hex text") from None


def _read_bounded(path: str | os.PathLike[str], limit: int, what: str, error: ErrorFactory) -> bytes:
    """A key file's bytes through the bounded opener (`swarmot.files`: a FIFO or a link to
    /dev/zero is refused at once), its refusal worded as `error` naming `what` and the file."""
    name = os.fspath(path)
    try:
        return files.read_bytes(path, limit, FileRefused, what)
    except FileRefused as exc:
        problem = str(exc).removeprefix(f"{name}: ")
        if problem == "file not found":
            raise error(f"{what} {name!r} does not exist") from None
        raise error(f"cannot read {what} {name!r}: {problem}") from None


def load_key(path: str | os.PathLike[str] | None = None, env: str = DEFAULT_KEY_ENV) -> bytes:
    """Read the mission key from `path` if given, else from environment variable `env`."""
    if path is not None:
        text = read_key_file(path)
        return parse_key(text, f"file {os.fspath(path)!r}")
    env_text = os.environ.get(env)
    if env_text is None:
        raise KeyLoadError(f"no mission key: set ${env} or give a key file")
    return parse_key(env_text, f"${env}")


def generate_key_file(path: str | os.PathLike[str], *, overwrite: bool = False) -> bytes:
    """Write a fresh random key as hex to `path` (mode 0600) and return it."""
    key = secrets.token_bytes(GENERATED_KEY_BYTES)
    flags = os.O_WRONLY | os.O_CREAT | (os.O_TRUNC if overwrite else os.O_EXCL)
    try:
        fd = os.open(path, flags, 0o600)
    except FileExistsError:
        raise KeyLoadError(f"mission key file {os.fspath(path)!r} already exists") from None
    with os.fdopen(fd, "w", encoding="ascii") as handle:
        handle.write(key.hex() + "\n")
    return key


def is_demo_key(key: bytes) -> bool:
    """True for the demo key bundled with swarmot (public: it keeps stray swarms out, not attackers)."""
    return hashlib.sha256(key).hexdigest() == DEMO_KEY_SHA256


def key_warnings(key: bytes, key_file: str | os.PathLike[str] | None, *, bundled_mission: bool) -> list[str]:
    """One line per reason not to fly with this key (empty: nothing to say)."""
    if is_demo_key(key):
        if bundled_mission:
            return []
        return ["the mission key is swarmot's bundled demo key, which everyone who has swarmot has: "
                "anyone can forge this swarm's packets. Generate a key of your own "
                "(`python3 -c 'import secrets; print(secrets.token_hex(32))' > my.key; chmod 600 my.key`)"]
    if key_file is None:
        return []
    try:
        mode = stat.S_IMODE(os.stat(key_file).st_mode)
    except OSError:
        return []
    if mode & 0o077:
        name = os.fspath(key_file)
        return [f"mission key file {name!r} is accessible to other users (mode {mode:04o}); "
                f"anyone who can read it can forge this swarm's packets: chmod 600 {name}"]
    return []


# -- per-drone signing keys (missions with [signatures]) --------------------------------------

DRONE_KEY_MAX_BYTES = 4096  # a drone key file is one line of 64 hex digits; never read more


def drone_key_name(drone: int) -> str:
    """The file name `swarmot mission keys` gives drone `drone`'s private key."""
    return f"drone-{drone}.key"


def load_drone_key(path: str | os.PathLike[str]) -> bytes:
    """The raw 32-byte Ed25519 private key in `path` (hex text), refused unless only its owner
    may read it: unlike the mission key (one per swarm, shared by design), a drone's key is
    what says "this drone", and a readable one makes any local user that drone. Read with the
    bounded opener (`swarmot.files`: a FIFO or /dev/zero is refused at once)."""
    name = os.fspath(path)
    data = _read_bounded(path, DRONE_KEY_MAX_BYTES, "drone key file", KeyLoadError)
    try:
        mode = stat.S_IMODE(os.stat(path).st_mode)
    except OSError as exc:
        raise KeyLoadError(f"cannot read drone key file {name!r}: {exc.strerror}") from None
    if mode & 0o077:
        raise KeyLoadError(f"drone key file {name!r} is accessible to other users (mode {mode:04o}); "
                           f"anyone who can read it can sign as this drone: chmod 600 {name}")
    try:
        raw = bytes.fromhex(data.decode("ascii").strip())
    except (UnicodeDecodeError, ValueError):
        raise KeyLoadError(f"drone key file {name!r} is not hex text") from None
    if len(raw) != 32:
        raise KeyLoadError(f"drone key file {name!r} holds {len(raw)} bytes; an Ed25519 private key is 32")
    return raw


def write_drone_key(path: str | os.PathLike[str], private_key: bytes, *, overwrite: bool = False) -> None:
    """Write a raw 32-byte private key as hex to `path`, created with mode 0600."""
    flags = os.O_WRONLY | os.O_CREAT | (os.O_TRUNC if overwrite else os.O_EXCL)
    try:
        fd = os.open(path, flags, 0o600)
    except FileExistsError:
        raise KeyLoadError(f"drone key file {os.fspath(path)!r} already exists") from None
    with os.fdopen(fd, "w", encoding="ascii") as handle:
        handle.write(private_key.hex() + "\n")


def generate_drone_keys(directory: str | os.PathLike[str], drones: list[int], *,
                        overwrite: bool = False) -> dict[int, bytes]:
    """One fresh private key per drone in `directory` (`drone-ID.key`, mode 0600; the directory
    is made 0700 if new); returns drone -> raw public key, the mission's [signatures] table."""
    from .signatures import new_private_key, public_bytes  # cryptography: only where keys are made

    folder = pathlib.Path(directory)
    folder.mkdir(mode=0o700, parents=True, exist_ok=True)
    public: dict[int, bytes] = {}
    for drone in drones:
        key = new_private_key()
        write_drone_key(folder / drone_key_name(drone), key.private_bytes_raw(), overwrite=overwrite)
        public[drone] = public_bytes(key)
    return public


OPERATOR_KEY_NAME = "operator.key"  # the operator's private key among the drones' (`swarmot mission keys`)


def generate_operator_key(directory: str | os.PathLike[str], *, overwrite: bool = False) -> bytes:
    """A fresh operator private key in `directory`/operator.key (mode 0600); returns its public
    key, the mission's `[signatures] operator`: what signs RETURN_ALL and LAND (a drone's key cannot)."""
    from .signatures import new_private_key, public_bytes

    folder = pathlib.Path(directory)
    folder.mkdir(mode=0o700, parents=True, exist_ok=True)
    key = new_private_key()
    write_drone_key(folder / OPERATOR_KEY_NAME, key.private_bytes_raw(), overwrite=overwrite)
    return public_bytes(key)


def public_keys_toml(public_keys: dict[int, bytes], operator: bytes | None = None) -> str:
    """The `[signatures.public_keys]` table of a mission listing these public keys (TOML's
    inline tables cannot span lines, so a table of its own: one line per drone), after the
    operator's key if given."""
    head = ["[signatures]", f'operator = "{operator.hex()}"', ""] if operator is not None else []
    lines = head + ["[signatures.public_keys]"] + [f'"{d}" = "{k.hex()}"' for d, k in sorted(public_keys.items())]
    return "\n".join(lines) + "\n"
