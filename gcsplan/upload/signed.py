"""Signed uploads and ``SETUP_SIGNING`` (issue 20, part 1).

:func:`upload_package_signed` keeps the mavsdk upload path (:func:`~gcsplan.upload.session.upload_package_sync`)
and puts a :class:`~gcsplan.upload.signing_relay.SigningRelay` on loopback between mavsdk and the vehicle:
every frame mavsdk sends reaches the vehicle signed with the key, with a timestamp after the last one
this key used. :func:`setup_signing` sends ``SETUP_SIGNING`` (MAVLink 2 message 256) over a trusted
link and confirms that the vehicle signs its own messages with the key afterwards.
"""

from __future__ import annotations

import time
from collections.abc import Callable
from dataclasses import dataclass, replace
from typing import Any

from gcsplan.errors import LinkLostError, UploadError
from gcsplan.mavlink.items import MissionPackage
from gcsplan.upload.report import STATE_UNCHANGED, UploadReport
from gcsplan.upload.signing import SigningError, SigningKey, TimestampStore, signature_valid
from gcsplan.upload.signing_relay import pymavlink_device, signing_relay

__all__ = ["SetupReport", "setup_signing", "upload_package_signed"]


def upload_package_signed(pkg: MissionPackage, url: str, key: SigningKey, **kwargs: Any) -> UploadReport:
    """:func:`~gcsplan.upload.session.upload_package_sync` with every frame to the vehicle signed with ``key``.

    ``kwargs`` are upload_package_sync's (timeout_s, fence, message_timeout_s, retries, progress). The
    report's ``url`` is ``url``; its ``note`` says the link was signed and with which key file.
    Errors are upload_package_sync's, naming ``url`` (a vehicle that has another key, or none of
    ours, answers nothing: the upload times out).
    """
    from gcsplan.upload.session import upload_package_sync

    with signing_relay(url, key) as relay:
        try:
            report = upload_package_sync(pkg, relay.url, **kwargs)
        except UploadError as exc:
            text = str(exc).replace(relay.url, f"{url} (signed link, key {key.path})")
            if isinstance(exc, LinkLostError) and relay.to_gcs:
                text += (f"; the vehicle is on the link ({relay.to_gcs} frames from it) but did not answer the signed "
                         "mission messages: it may hold another signing key, or none set by `gcsplan signing setup`")
            exc.args = (text,)
            raise
        signed = relay.signer.signed
    note = f"signed link: {signed} frames to the vehicle signed with the key of {key.path} ({key.origin})"
    return replace(report, url=url, note=f"{report.note}; {note}" if report.note else note)


@dataclass(frozen=True, slots=True, kw_only=True)
class SetupReport:
    """What :func:`setup_signing` did (never the key)."""

    url: str
    system_id: int
    component_id: int
    initial_timestamp_10us: int
    confirm_time_s: float


def _connect(url: str, timeout_s: float) -> tuple[Any, Any]:
    from pymavlink import mavutil

    device, baud = pymavlink_device(url)
    try:
        conn = mavutil.mavlink_connection(device, baud=baud, source_system=255, source_component=190)
    except Exception as exc:  # pymavlink raises socket, serial and OS errors
        raise UploadError(f"cannot open connection {url!r}: {exc}", STATE_UNCHANGED) from exc
    hb = conn.wait_heartbeat(timeout=timeout_s)
    if hb is None:
        conn.close()
        raise UploadError(f"no heartbeat on {url} within {timeout_s:g} s; nothing was sent", STATE_UNCHANGED)
    return conn, hb


def setup_signing(url: str, key: SigningKey, *, timeout_s: float = 10.0,
                  say: Callable[[str], None] | None = None) -> SetupReport:
    """Send ``SETUP_SIGNING`` with ``key`` to the vehicle on ``url`` and confirm it signs with it.

    The message itself is not signed: send it over a link the vehicle trusts (ArduPilot: its first
    MAVLink channel, serial0 / USB, or any channel while it has no key). The initial timestamp is
    now (10 µs since 2015-01-01), after the last one stored beside the key; it is stored.

    Raises
    ------
    UploadError
        No heartbeat on ``url`` within ``timeout_s``.
    SigningError
        The vehicle's messages are not signed with ``key`` within ``timeout_s`` of sending.
    """
    tell = say or (lambda _text: None)
    store = TimestampStore.beside(key)
    conn, hb = _connect(url, timeout_s)
    try:
        target_system, target_component = hb.get_srcSystem(), hb.get_srcComponent()
        initial = store.next_start()
        conn.mav.setup_signing_send(target_system, target_component, list(key.secret), initial)
        store.save(initial)
        tell(f"SETUP_SIGNING sent to system {target_system} component {target_component}; waiting for signed "
             "messages")
        t0 = time.monotonic()
        while time.monotonic() - t0 < timeout_s:
            msg = conn.recv_match(type="HEARTBEAT", blocking=True, timeout=0.5)
            if msg is None or msg.get_srcSystem() != target_system:
                continue
            if signature_valid(bytes(msg.get_msgbuf()), key.secret):
                return SetupReport(url=url, system_id=target_system, component_id=target_component,
                                   initial_timestamp_10us=initial, confirm_time_s=time.monotonic() - t0)
        raise SigningError(f"{url}: sent SETUP_SIGNING to system {target_system}, but its heartbeats are not signed "
                           f"with the key of {key.path} after {timeout_s:g} s; the vehicle did not take the key "
                           "(send it over its first MAVLink channel, serial0/USB, or while it is disarmed)")
    finally:
        conn.close()
