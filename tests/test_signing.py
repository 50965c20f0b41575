"""Signed uploads (issue 20, part 1): key files, timestamps, frame signing, and ArduPlane SITL with a key set.

The unit tests need no vehicle. The ``sitl`` tests start ArduPlane SITL instance 10 once for the module,
set a key with ``gcsplan signing setup`` over serial0 (TCP 5860, the channel ArduPilot always trusts)
and then talk to serial1 (TCP 5862), where the key is enforced.
"""

from __future__ import annotations

import hashlib
import os
import time
from collections.abc import Iterator
from pathlib import Path
from typing import Any

import pytest
from pymavlink.dialects.v20 import ardupilotmega as mav2

from gcsplan.cli import main
from gcsplan.errors import UploadError
from gcsplan.mavlink.items import MissionPackage, RawItem
from gcsplan.upload.readback import compare_readback
from gcsplan.upload.signing import (
    FrameSigner,
    SigningError,
    TimestampStore,
    load_key,
    now_timestamp_10us,
    passphrase_to_key,
    signature_valid,
)
from gcsplan.upload.signing_relay import SigningRelay, pymavlink_device
from tests._sim import make_package
from tests._sitl import NEEDS_SITL, sitl

PASSPHRASE = "gcsplan test passphrase"


def _key_file(tmp_path: Path, data: bytes, name: str = "key", mode: int = 0o600) -> Path:
    p = tmp_path / name
    p.write_bytes(data)
    os.chmod(p, mode)
    return p


# --- key files --------------------------------------------------------------------------------


def test_raw_32_byte_key_is_the_key(tmp_path: Path) -> None:
    raw = bytes(range(32))
    key = load_key(_key_file(tmp_path, raw))
    assert key.secret == raw and not key.from_passphrase
    assert raw.hex() not in repr(key) and str(raw) not in repr(key)


def test_passphrase_is_hashed_like_mavproxy(tmp_path: Path) -> None:
    # MAVProxy's passphrase_to_key: hashlib.sha256(passphrase).digest(); the file's trailing newline is not part of it
    key = load_key(_key_file(tmp_path, (PASSPHRASE + "\n").encode()))
    assert key.from_passphrase
    assert key.secret == hashlib.sha256(PASSPHRASE.encode()).digest() == passphrase_to_key(PASSPHRASE)


@pytest.mark.parametrize("mode", [0o640, 0o604, 0o644, 0o660])
def test_key_readable_by_others_is_refused(tmp_path: Path, mode: int) -> None:
    p = _key_file(tmp_path, bytes(32), mode=mode)
    with pytest.raises(SigningError) as info:
        load_key(p)
    text = str(info.value)
    assert str(p) in text and f"{mode:04o}" in text and "\n" not in text


def test_cli_refuses_an_unsafe_key_in_one_line(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    p = _key_file(tmp_path, (PASSPHRASE + "\n").encode(), mode=0o644)
    rc = main(["signing", "setup", "--connect", "tcpout://127.0.0.1:9", "--key", str(p)])
    err = capsys.readouterr().err
    assert rc == 1 and err.count("\n") == 1 and str(p) in err and "0644" in err and PASSPHRASE not in err


def test_empty_key_file_is_refused(tmp_path: Path) -> None:
    with pytest.raises(SigningError, match="empty"):
        load_key(_key_file(tmp_path, b"\n"))


# --- timestamps -------------------------------------------------------------------------------


def test_timestamps_keep_rising_across_runs_even_when_the_clock_goes_back(tmp_path: Path) -> None:
    key = load_key(_key_file(tmp_path, bytes(range(32))))
    frame = _unsigned_mission_count()
    relay = SigningRelay("tcpout://127.0.0.1:9", key)  # never started: only its signer and its store
    first = [_timestamp_of(relay.signer.sign(frame)) for _ in range(5)]
    relay.stop()
    assert first == sorted(set(first)) and abs(first[0] - now_timestamp_10us()) < 100_000  # within 1 s of now
    relay2 = SigningRelay("tcpout://127.0.0.1:9", key)
    second = _timestamp_of(relay2.signer.sign(frame))
    relay2.stop()
    assert second > first[-1]
    # a clock set back a day: the stored timestamp still wins
    store = TimestampStore.beside(key)
    future = now_timestamp_10us() + 86_400 * 100_000
    store.save(future)
    assert store.next_start() == future + 1
    store.save(5)  # never lowered
    assert store.last() == future
    assert oct(os.stat(store.path).st_mode & 0o777) == oct(0o600)


# --- frames -----------------------------------------------------------------------------------


def _unsigned_mission_count(*, v1: bool = False, count: int = 5) -> bytes:
    tx = mav2.MAVLink(None, srcSystem=200, srcComponent=42)
    tx.seq = 77
    return bytes(tx.mission_count_encode(1, 1, count, 0).pack(tx, force_mavlink1=v1))


def _timestamp_of(frame: bytes | None) -> int:
    assert frame is not None
    return int.from_bytes(frame[-12:-6], "little")


def _verify(frame: bytes, secret: bytes) -> Any:
    """pymavlink's own verifier: a receiver with the key parses the frame (MAVError on a bad signature)."""
    rx = mav2.MAVLink(None)
    rx.signing.secret_key = secret
    return rx.parse_char(bytearray(frame)), rx.signing


@pytest.mark.parametrize("v1", [False, True])
def test_signed_frame_verifies_with_pymavlink_and_keeps_ids(v1: bool) -> None:
    secret = passphrase_to_key(PASSPHRASE)
    signed = FrameSigner(secret=secret, timestamp=now_timestamp_10us(), link_id=3).sign(_unsigned_mission_count(v1=v1))
    assert signed is not None and signed[0] == 0xFD and signed[2] & 1
    msg, signing = _verify(signed, secret)
    assert signing.goodsig_count == 1 and msg.get_type() == "MISSION_COUNT" and msg.count == 5
    assert (msg.get_srcSystem(), msg.get_srcComponent(), msg.get_seq()) == (200, 42, 77)
    assert signature_valid(signed, secret) and not signature_valid(signed, passphrase_to_key("other"))


def test_wrong_key_fails_pymavlink_verification() -> None:
    signed = FrameSigner(secret=passphrase_to_key("other"), timestamp=now_timestamp_10us()).sign(
        _unsigned_mission_count())
    assert signed is not None
    with pytest.raises(mav2.MAVError, match="signature"):
        _verify(signed, passphrase_to_key(PASSPHRASE))


def test_urls_map_to_pymavlink_devices() -> None:
    assert pymavlink_device("tcpout://127.0.0.1:5862") == ("tcp:127.0.0.1:5862", 115200)
    assert pymavlink_device("udpin://0.0.0.0:14550") == ("udpin:0.0.0.0:14550", 115200)
    assert pymavlink_device("serial:///dev/ttyUSB0:57600") == ("/dev/ttyUSB0", 57600)
    with pytest.raises(UploadError, match="tcpin"):
        pymavlink_device("tcpin://0.0.0.0:5760")


# --- ArduPlane SITL with a key set ------------------------------------------------------------

INSTANCE = 10
SERIAL0 = "tcpout://127.0.0.1:5860"
SERIAL1 = "tcpout://127.0.0.1:5862"


@pytest.fixture(scope="module")
def signed_vehicle(tmp_path_factory: pytest.TempPathFactory) -> Iterator[dict[str, Any]]:
    """SITL 10 with the key set over serial0 by ``gcsplan signing setup`` and mission A uploaded signed on serial1."""
    from gcsplan.sitl.run import upload_when_ready

    tmp = tmp_path_factory.mktemp("signing")
    key_path = _key_file(tmp, (PASSPHRASE + "\n").encode())
    wrong_path = _key_file(tmp, b"not the vehicle's passphrase\n", name="wrong")
    with sitl(INSTANCE, tmp=tmp) as proc:
        assert proc.port == 5860
        t0 = time.monotonic()
        rc = main(["signing", "setup", "--connect", SERIAL0, "--key", str(key_path)])
        setup_s = time.monotonic() - t0
        assert rc == 0
        mission_a = make_package("ardupilot", 6)
        t0 = time.monotonic()
        report = upload_when_ready(mission_a, SERIAL1, signing_key=str(key_path))
        print(f"signing setup {setup_s:.2f} s; signed upload+read-back {time.monotonic() - t0:.2f} s")
        yield {"proc": proc, "key": load_key(key_path), "key_path": key_path, "wrong": load_key(wrong_path),
               "a": mission_a, "report": report}


def _signed_mav(url_port: int, secret: bytes | None) -> Any:
    from gcsplan.sitl.flight import connect

    mav = connect(url_port)
    if secret is not None:
        mav.setup_signing(secret, sign_outgoing=True)
        # a signed heartbeat of the vehicle's moves pymavlink's timestamp up to the vehicle's clock (GPS time, which
        # in SITL at speed-up 10 runs ahead of ours; a new stream more than a minute behind it is refused)
        assert mav.recv_match(type="HEARTBEAT", blocking=True, timeout=5.0) is not None
    return mav


def _stored_with_key(secret: bytes) -> tuple[RawItem, ...]:
    from gcsplan.sitl.flight import download_items

    mav = _signed_mav(5862, secret)
    try:
        return download_items(mav, timeout_s=15.0)
    finally:
        mav.close()


def _holds(items: tuple[RawItem, ...], pkg: MissionPackage) -> bool:
    return compare_readback(pkg.items, items, "ardupilot", kind="mission").ok


@pytest.mark.sitl
@NEEDS_SITL
def test_signed_upload_succeeds_and_reads_back(signed_vehicle: dict[str, Any],
                                               capsys: pytest.CaptureFixture[str]) -> None:
    out = capsys.readouterr()
    assert PASSPHRASE not in out.out + out.err and signed_vehicle["key"].secret.hex() not in out.out + out.err
    report = signed_vehicle["report"]
    assert report.url == SERIAL1 and "signed link" in report.note and report.mission_readback.ok
    assert _holds(_stored_with_key(signed_vehicle["key"].secret), signed_vehicle["a"])


@pytest.mark.sitl
@NEEDS_SITL
def test_cli_upload_with_signing_key(signed_vehicle: dict[str, Any], tmp_path: Path,
                                     capsys: pytest.CaptureFixture[str]) -> None:
    from gcsplan.export.wpl import dumps_wpl

    path = tmp_path / "a.waypoints"
    path.write_text(dumps_wpl(signed_vehicle["a"]))
    capsys.readouterr()
    rc = main(["upload", str(path), "--connect", SERIAL1, "--signing-key", str(signed_vehicle["key_path"])])
    out = capsys.readouterr()
    assert rc == 0, out.err
    print(out.out)
    assert "signed link" in out.out and PASSPHRASE not in out.out + out.err
    assert _holds(_stored_with_key(signed_vehicle["key"].secret), signed_vehicle["a"])


@pytest.mark.sitl
@NEEDS_SITL
def test_unsigned_and_wrong_key_uploads_are_rejected(signed_vehicle: dict[str, Any]) -> None:
    from gcsplan.upload.session import upload_package_sync
    from gcsplan.upload.signed import upload_package_signed

    mission_b = make_package("ardupilot", 3)
    fast = {"timeout_s": 10.0, "message_timeout_s": 0.5, "retries": 0, "fence": False}
    t0 = time.monotonic()
    with pytest.raises(UploadError, match="stopped answering"):
        upload_package_sync(mission_b, SERIAL1, **fast)  # type: ignore[arg-type]
    with pytest.raises(UploadError, match="signed link") as info:
        upload_package_signed(mission_b, SERIAL1, signed_vehicle["wrong"], **fast)
    assert "127.0.0.1:5862" in str(info.value) and "udpout://127.0.0.1" not in str(info.value)
    assert "another signing key" in str(info.value)
    print(info.value)
    print(f"two rejected uploads: {time.monotonic() - t0:.2f} s")
    stored = _stored_with_key(signed_vehicle["key"].secret)
    assert _holds(stored, signed_vehicle["a"]) and not _holds(stored, mission_b)


def _wait(mav: Any, kinds: list[str], timeout_s: float) -> Any:
    return mav.recv_match(type=kinds, blocking=True, timeout=timeout_s)


@pytest.mark.sitl
@NEEDS_SITL
def test_replayed_signed_mission_count_is_rejected(signed_vehicle: dict[str, Any]) -> None:
    """A captured signed MISSION_COUNT truncates the mission when first sent (ArduPlane truncates on
    MISSION_COUNT); sent again after mission A was uploaded anew, it has no effect."""
    from gcsplan.sitl.flight import download_items
    from gcsplan.upload.signed import upload_package_signed

    secret = signed_vehicle["key"].secret
    answers = ["MISSION_REQUEST", "MISSION_REQUEST_INT", "MISSION_ACK"]
    mav = _signed_mav(5862, secret)  # SITL's TCP serial port takes one client at a time
    try:
        msg = mav.mav.mission_count_encode(mav.target_system, mav.target_component, 2, 0)
        frame = bytes(msg.pack(mav.mav))  # signed with the key and a fresh timestamp: captured
        mav.write(frame)
        mav.mav.seq = (mav.mav.seq + 1) % 256
        first = _wait(mav, answers, 5.0)
        assert first is not None and first.get_type() != "MISSION_ACK", first
        assert first.seq == 0  # the original is accepted: the vehicle asks for item 0
        assert _wait(mav, ["MISSION_ACK"], 20.0) is not None  # no items follow: ArduPlane gives the transfer up
        assert len(download_items(mav)) == 2  # ... and the original has truncated the mission to 2 items
    finally:
        mav.close()
    upload_package_signed(signed_vehicle["a"], SERIAL1, signed_vehicle["key"], fence=False)
    replayer = _signed_mav(5862, None)  # whoever recorded the link: no key, only the captured bytes
    try:
        t0 = time.monotonic()
        replayer.write(frame)  # the replay: the same bytes, the same timestamp
        assert _wait(replayer, answers, 3.0) is None
        print(f"replay: no answer in {time.monotonic() - t0:.1f} s")
    finally:
        replayer.close()
    assert _holds(_stored_with_key(secret), signed_vehicle["a"])


@pytest.mark.sitl
@NEEDS_SITL
def test_serial0_accepts_unsigned_serial1_does_not(signed_vehicle: dict[str, Any]) -> None:
    for port, answered in ((5860, True), (5862, False)):
        mav = _signed_mav(port, None)
        try:
            mav.mav.mission_request_list_send(mav.target_system, mav.target_component, 0)
            got = _wait(mav, ["MISSION_COUNT"], 3.0)
        finally:
            mav.close()
        assert (got is not None) == answered, port
        if got is not None:
            assert got.count == len(signed_vehicle["a"].items)


@pytest.mark.sitl
@NEEDS_SITL
def test_the_adaptive_transfer_signs_itself(signed_vehicle: dict[str, Any]) -> None:
    """The adaptive transfer (pymavlink signing, no relay): with the key it uploads and reads back on serial1; with
    another key nothing it sends is taken, the error says why, and the vehicle still holds mission A."""
    from gcsplan.upload.adaptive import upload_package_adaptive

    report = upload_package_adaptive(signed_vehicle["a"], SERIAL1, key=signed_vehicle["key"], fence=False)
    assert report.readback_ok and "adaptive transfer (signed" in report.link_note
    mission_b = make_package("ardupilot", 3)
    with pytest.raises(UploadError, match="not signed with the key of") as info:
        upload_package_adaptive(mission_b, SERIAL1, key=signed_vehicle["wrong"], fence=False, message_timeout_s=0.5)
    assert info.value.vehicle_state.startswith("unchanged")
    assert _holds(_stored_with_key(signed_vehicle["key"].secret), signed_vehicle["a"])
