"""MAVLink 2 signing: the key from a command-line argument, and signing set up on a connection."""

from __future__ import annotations

import hashlib
import re
import time
from pathlib import Path
from typing import Any

SIGNING_EPOCH_S = 1420070400
"""Signing timestamps count 10 µs units from 2015-01-01 UTC (this, in Unix seconds)."""
_HEX_KEY = re.compile(r"[0-9a-fA-F]{64}")


def signing_key_from_arg(text: str) -> bytes:
    """32-byte signing key from 64 hex digits, ``@FILE`` (hex text or 32 raw bytes) or a passphrase.

    A passphrase is hashed with SHA-256, as MAVProxy's ``signing setup PASSPHRASE`` does, so the
    same words give the same key in both.
    """
    if text.startswith("@"):
        path = Path(text[1:])
        try:
            data = path.read_bytes()
        except OSError as e:
            raise ValueError(f"cannot read signing key file {path}: {e.strerror}") from e
        stripped = data.strip()
        if _HEX_KEY.fullmatch(stripped.decode("ascii", errors="replace")):
            return bytes.fromhex(stripped.decode("ascii"))
        if len(data) == 32:
            return data
        raise ValueError(
            f"signing key file {path}: expected 64 hex digits or 32 raw bytes,"
            f" got {len(data)} bytes"
        )
    if _HEX_KEY.fullmatch(text):
        return bytes.fromhex(text)
    if not text:
        raise ValueError("empty signing key")
    return hashlib.sha256(text.encode("utf-8")).digest()


def _allow_unsigned(mav: Any, msg_id: int) -> bool:
    """pymavlink hook when signing is on but unsigned input is allowed: accept everything."""
    return True


def setup_signing(
    conn: Any, key: bytes, *, require_signed: bool, link_id: int, after_timestamp: int
) -> None:
    """Sign everything ``conn`` sends with ``key``; refuse unsigned input if ``require_signed``.

    The first timestamp is now, and later than ``after_timestamp`` (the last one used before a
    reconnect), so the peer never sees time go back.
    """
    now = int((time.time() - SIGNING_EPOCH_S) * 100_000)
    conn.setup_signing(
        key,
        sign_outgoing=True,
        allow_unsigned_callback=None if require_signed else _allow_unsigned,
        initial_timestamp=max(now, after_timestamp + 1),
        link_id=link_id,
    )
