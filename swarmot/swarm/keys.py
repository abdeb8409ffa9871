"""The per-mission key: where it comes from and what counts as good enough.

A key file holds the key as hex text (one line; `generate_key_file` writes 32 random bytes,
file mode 0600). The environment variable holds the same hex text. Keys shorter than
`MIN_KEY_BYTES` (128 bits) are refused: the HMAC is only as strong as its key.
"""

from __future__ import annotations

import os
import secrets
from pathlib import Path

MIN_KEY_BYTES = 16
GENERATED_KEY_BYTES = 32
DEFAULT_KEY_ENV = "SWARMOT_KEY"


class KeyLoadError(ValueError):
    """The mission key is missing, empty, malformed or too short (message says which and where)."""


def parse_key(text: str, source: str) -> bytes:
    """Decode hex key text from `source` (used in error messages) and check its length."""
    stripped = "".join(text.split())
    if not stripped:
        raise KeyLoadError(f"mission key from {source} is empty")
    try:
        key = bytes.fromhex(stripped)
    except ValueError:
        raise KeyLoadError(f"mission key from {source} is not hex text") from None
    if len(key) < MIN_KEY_BYTES:
        raise KeyLoadError(
            f"mission key from {source} is {len(key)} bytes; at least {MIN_KEY_BYTES} are required"
        )
    return key


def load_key(path: str | os.PathLike[str] | None = None, env: str = DEFAULT_KEY_ENV) -> bytes:
    """Read the mission key from `path` if given, else from environment variable `env`."""
    if path is not None:
        try:
            text = Path(path).read_text(encoding="ascii")
        except FileNotFoundError:
            raise KeyLoadError(f"mission key file {os.fspath(path)!r} does not exist") from None
        except UnicodeDecodeError:
            raise KeyLoadError(f"mission key file {os.fspath(path)!r} is not hex text") from None
        except OSError as exc:
            raise KeyLoadError(f"cannot read mission key file {os.fspath(path)!r}: {exc.strerror}") from None
        return parse_key(text, f"file {os.fspath(path)!r}")
    text = os.environ.get(env)
    if text is None:
        raise KeyLoadError(f"no mission key: set ${env} or give a key file")
    return parse_key(text, f"${env}")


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
