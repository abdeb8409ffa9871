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
    name = os.fspath(path)
    try:
        data = files.read_bytes(path, MAX_KEY_FILE_BYTES, FileRefused, "mission key file")
    except FileRefused as exc:
        problem = str(exc).removeprefix(f"{name}: ")
        if problem == "file not found":
            raise error(f"mission key file {name!r} does not exist") from None
        raise error(f"cannot read mission key file {name!r}: {problem}") from None
    try:
        return data.decode("ascii")
    except UnicodeDecodeError:
        raise error(f"mission key file {name!r} is not hex text") from None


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
