"""MAVLink 2 signing: the key from a command-line argument, and signing set up on a connection."""

from __future__ import annotations

import hashlib
import re
import time
from collections.abc import Mapping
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


def signing_advice(counts: Mapping[str, int], have_key: bool) -> str | None:
    """What to tell the user when the vehicle signs and we cannot talk to it (None: fine).

    ``counts`` are a link's: ``signed_no_key`` (signed packets read without a key of ours),
    ``bad_signature`` (packets signed with another key), ``signed_ok`` (with ours)."""
    if not have_key and counts.get("signed_no_key", 0):
        return (
            f"the vehicle signs its packets (MAVLink 2 signing; {counts['signed_no_key']} "
            "signed so far) and gpsnav has no key: ArduPilot ignores unsigned packets on "
            "every link but its first, so nothing gpsnav sends is taken here; pass "
            "--signing-key with the key set on the vehicle (SETUP_SIGNING), 64 hex digits, "
            "@FILE or the passphrase"
        )
    if have_key and counts.get("bad_signature", 0) and not counts.get("signed_ok", 0):
        return (
            f"{counts['bad_signature']} packets from the vehicle are signed with another key "
            "and none with ours: --signing-key is not the vehicle's key"
        )
    return None
