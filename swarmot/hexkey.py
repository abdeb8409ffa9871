"""Mission key text: the one hex decoder and the one minimum length (pure, stdlib only).

On the ground floor because two cores read key text: the mission loader (`key_file`) and the
swarm's key loading (`swarm/keys.py`: key files, $SWARMOT_KEY). Each checks the length
against `MIN_KEY_BYTES` and says what is wrong in its own words.
"""

MIN_KEY_BYTES = 16  # 128 bits: the packets' HMAC is only as strong as its key


def key_from_hex(text: str) -> bytes:
    """The key bytes of hex key text (whitespace anywhere ignored); ValueError if not hex."""
    return bytes.fromhex("".join(text.split()))
