"""MAVLink 2 signing keys, the per-key timestamp, and signing one frame (issue 20, part 1).

A key file holds either exactly 32 raw bytes (the secret key) or a passphrase: text whose SHA-256 is the
key, as MAVProxy's ``signing setup PASSPHRASE`` (``MAVProxy/modules/mavproxy_signing.py``:
``passphrase_to_key``) and Mission Planner derive it, so the same passphrase works in all three. One
trailing newline of a passphrase file is not part of the passphrase. A key file that its group or
others may read or write is refused (:func:`load_key`), and no message of this module contains key bytes.

Timestamps are MAVLink's: 10 µs units since 2015-01-01 00:00 UTC, strictly increasing per signed frame
and per key. The last one used is kept beside the key, in ``KEY.timestamp`` (:class:`TimestampStore`),
so a later run starts after it even when the clock went back.
"""

from __future__ import annotations

import hashlib
import os
import stat
import struct
import time
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from gcsplan.errors import GcsplanError

__all__ = [
    "KEY_BYTES",
    "MAVLINK_EPOCH_UNIX_S",
    "FrameSigner",
    "SigningError",
    "SigningKey",
    "TimestampStore",
    "load_key",
    "now_timestamp_10us",
    "passphrase_to_key",
    "signature_valid",
]

#: the length of a MAVLink 2 secret key
KEY_BYTES = 32
#: 2015-01-01 00:00:00 UTC, the origin of MAVLink signing timestamps (as ArduPilot and MAVProxy use it)
MAVLINK_EPOCH_UNIX_S = 1_420_070_400
_IFLAG_SIGNED = 0x01
_V2 = 0xFD
_V1 = 0xFE


class SigningError(GcsplanError):
    """A key file is missing, unsafe or unreadable, or a frame cannot be signed."""


@dataclass(frozen=True, slots=True, kw_only=True)
class SigningKey:
    """A secret key and the file it came from. ``repr`` never shows the key."""

    path: Path
    secret: bytes = field(repr=False)
    from_passphrase: bool

    @property
    def origin(self) -> str:
        """How the file was read, for messages: ``'32 raw bytes'`` or ``'passphrase (SHA-256)'``."""
        return "passphrase (SHA-256)" if self.from_passphrase else "32 raw bytes"


def passphrase_to_key(passphrase: str) -> bytes:
    """The 32-byte key of a passphrase: SHA-256 of its UTF-8 text (MAVProxy's ``passphrase_to_key``)."""
    return hashlib.sha256(passphrase.encode("utf-8")).digest()


def load_key(path: str | os.PathLike[str]) -> SigningKey:
    """Read a key file: exactly 32 bytes are the key; anything else is a passphrase (one trailing newline dropped).

    Raises
    ------
    SigningError
        The file is missing or unreadable, group or others may access it (mode shown; ``chmod 600``),
        or the passphrase is empty or not UTF-8.
    """
    p = Path(path)
    try:
        mode = stat.S_IMODE(p.stat().st_mode)
    except OSError as exc:
        raise SigningError(f"{p}: cannot read the signing key file: {exc.strerror or exc}") from exc
    if mode & 0o077:
        raise SigningError(f"{p}: the signing key file has mode {mode:04o}, so group or others may read it; "
                           f"expected no group/other access (chmod 600 {p})")
    try:
        data = p.read_bytes()
    except OSError as exc:
        raise SigningError(f"{p}: cannot read the signing key file: {exc.strerror or exc}") from exc
    if len(data) == KEY_BYTES:
        return SigningKey(path=p, secret=data, from_passphrase=False)
    text_bytes = data[:-2] if data.endswith(b"\r\n") else data[:-1] if data.endswith(b"\n") else data
    try:
        text = text_bytes.decode("utf-8")
    except UnicodeDecodeError:
        raise SigningError(f"{p}: the signing key file holds {len(data)} bytes that are not UTF-8 text; expected "
                           f"exactly {KEY_BYTES} raw key bytes or a passphrase") from None
    if not text:
        raise SigningError(f"{p}: the signing key file is empty; expected {KEY_BYTES} raw key bytes or a passphrase")
    return SigningKey(path=p, secret=passphrase_to_key(text), from_passphrase=True)


def now_timestamp_10us(unix_s: float | None = None) -> int:
    """MAVLink's signing time of ``unix_s`` (default now): 10 µs units since 2015-01-01 UTC."""
    t = time.time() if unix_s is None else unix_s
    return int((max(t, MAVLINK_EPOCH_UNIX_S) - MAVLINK_EPOCH_UNIX_S) * 100_000)


@dataclass(frozen=True, slots=True, kw_only=True)
class TimestampStore:
    """The last signing timestamp used with one key, in ``<key file>.timestamp`` (one integer, mode 0600)."""

    path: Path

    @classmethod
    def beside(cls, key: SigningKey) -> TimestampStore:
        """The store of ``key``'s file."""
        return cls(path=key.path.with_name(key.path.name + ".timestamp"))

    def last(self) -> int:
        """The last timestamp stored, 0 when there is none."""
        try:
            text = self.path.read_text().strip()
        except FileNotFoundError:
            return 0
        except OSError as exc:
            raise SigningError(f"{self.path}: cannot read the signing timestamp: {exc.strerror or exc}") from exc
        try:
            value = int(text)
        except ValueError:
            raise SigningError(f"{self.path}: the signing timestamp is {text[:40]!r}; expected a whole number of "
                               "10 µs units since 2015-01-01 (delete the file only if the clock is right)") from None
        return max(0, value)

    def next_start(self, unix_s: float | None = None) -> int:
        """The first timestamp a new run may use: after the stored one and not before the clock."""
        return max(now_timestamp_10us(unix_s), self.last() + 1)

    def save(self, last_used: int) -> None:
        """Record ``last_used`` (never lowers what is stored)."""
        value = max(last_used, self.last())
        tmp = self.path.with_name(self.path.name + ".tmp")
        try:
            fd = os.open(tmp, os.O_WRONLY | os.O_CREAT | os.O_TRUNC, 0o600)
            with os.fdopen(fd, "w") as fh:
                fh.write(f"{value}\n")
            os.replace(tmp, self.path)
        except OSError as exc:
            raise SigningError(f"{self.path}: cannot store the signing timestamp: {exc.strerror or exc}") from exc


def _crc_extra(msg_id: int) -> int | None:
    from pymavlink.dialects.v20 import ardupilotmega as mav2

    cls: Any = mav2.mavlink_map.get(msg_id)
    return None if cls is None else int(cls.crc_extra)


def _x25(data: bytes, extra: int) -> int:
    from pymavlink.dialects.v20 import ardupilotmega as mav2

    crc = mav2.x25crc(data)
    crc.accumulate(struct.pack("B", extra))
    return int(crc.crc)


def signature_valid(frame: bytes, secret: bytes) -> bool:
    """Whether ``frame`` (a signed MAVLink 2 frame) carries the signature ``secret`` gives (no timestamp check)."""
    if len(frame) < 25 or frame[0] != _V2 or not frame[2] & _IFLAG_SIGNED:
        return False
    return hashlib.sha256(secret + frame[:-6]).digest()[:6] == frame[-6:]


@dataclass(slots=True, kw_only=True)
class FrameSigner:
    """Signs MAVLink frames with one key, keeping their system/component ids, sequence and payload.

    ``timestamp`` is the next one to use; every signed frame takes one and advances it by 1.
    A MAVLink 1 frame is rewritten as MAVLink 2 (same ids, sequence and fields) first.
    """

    secret: bytes = field(repr=False)
    timestamp: int
    link_id: int = 0
    signed: int = 0
    _parser: Any = field(default=None, repr=False)

    def sign(self, frame: bytes) -> bytes | None:
        """The signed frame, or None for a frame of a message this dialect does not know (cannot be signed)."""
        if frame and frame[0] == _V1:
            frame = self._v1_to_v2(frame)
            if not frame:
                return None
        if len(frame) < 12 or frame[0] != _V2:
            return None
        n_payload = frame[1]
        header = bytearray(frame[:10])
        msg_id = header[7] | (header[8] << 8) | (header[9] << 16)
        extra = _crc_extra(msg_id)
        if extra is None:
            return None
        header[2] |= _IFLAG_SIGNED
        body = bytes(header) + frame[10:10 + n_payload]
        out = body + struct.pack("<H", _x25(body[1:], extra))
        out += struct.pack("<BQ", self.link_id, self.timestamp)[:7]
        out += hashlib.sha256(self.secret + out).digest()[:6]
        self.timestamp += 1
        self.signed += 1
        return out

    def _v1_to_v2(self, frame: bytes) -> bytes:
        from pymavlink.dialects.v20 import ardupilotmega as mav2

        if self._parser is None:
            self._parser = mav2.MAVLink(None)
            self._parser.robust_parsing = True
        try:
            msg = self._parser.decode(bytearray(frame))
        except Exception:  # a frame pymavlink cannot decode is not forwarded
            return b""
        packer = mav2.MAVLink(None, srcSystem=msg.get_srcSystem(), srcComponent=msg.get_srcComponent())
        packer.seq = msg.get_seq()
        return bytes(msg.pack(packer))
