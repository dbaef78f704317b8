"""The serial frame to the servo controller (``firmware/frame.h`` is the C side).

Three bytes per update; only the first has its top bit set, so the controller finds the next
frame by itself after a lost or corrupted byte::

    byte 0  1 0 0 0 T T T V   T = type (0 steer, 1 release), V = bit 7 of the value
    byte 1  0 v v v v v v v   the value's bits 6..0 (steer: the duty byte)
    byte 2  0 c c c c c c c   CRC-7 (x^7 + x^3 + 1, as MMC/SD cards) of bytes 0 and 1
"""

from __future__ import annotations

FRAME_BYTES = 3
FRAME_START = 0x80
TYPE_STEER = 0
TYPE_RELEASE = 1
_CRC7_POLY = 0x09


def crc7(b0: int, b1: int) -> int:
    """CRC-7 (polynomial x^7 + x^3 + 1, initial 0, MSB first) of two bytes."""
    crc = 0
    data = (b0 << 8) | b1
    for i in range(15, -1, -1):
        top = (crc >> 6) & 1
        crc = (crc << 1) & 0x7F
        if ((data >> i) & 1) ^ top:
            crc ^= _CRC7_POLY
    return crc


def encode_frame(frame_type: int, value: int) -> bytes:
    """One frame of ``frame_type`` (0..7) carrying ``value`` (0..255)."""
    if not 0 <= frame_type <= 7 or not 0 <= value <= 255:
        raise ValueError(f"frame type {frame_type} / value {value} out of range")
    b0 = FRAME_START | (frame_type << 1) | (value >> 7)
    b1 = value & 0x7F
    return bytes((b0, b1, crc7(b0, b1)))


def steer_frame(duty: int) -> bytes:
    """The frame that sets the servo to duty byte ``duty`` (0..255, 127 neutral)."""
    return encode_frame(TYPE_STEER, duty)


def release_frame() -> bytes:
    """The frame that hands the servo back to the pilot's receiver."""
    return encode_frame(TYPE_RELEASE, 0)


def decode_frames(data: bytes) -> list[tuple[int, int]]:
    """(type, value) of every valid frame in ``data``; bad or partial frames are skipped."""
    out: list[tuple[int, int]] = []
    buf: list[int] = []
    for b in data:
        if b & FRAME_START:
            buf = [b]
        elif buf:
            buf.append(b)
            if len(buf) == FRAME_BYTES:
                b0, b1, check = buf
                buf = []
                if check == crc7(b0, b1) and not b0 & 0x70:
                    out.append(((b0 >> 1) & 7, ((b0 & 1) << 7) | b1))
    return out
