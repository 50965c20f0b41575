"""The product's upload against the real PX4 (SITL, instance 7): mission and fence through
:func:`gcsplan.upload.session.upload_package_sync`, rally points through mavsdk; read back with pymavlink,
what PX4 holds is what :func:`gcsplan.upload.storage.stored_item` predicts. Then the adaptive transfer
(:func:`gcsplan.upload.adaptive.upload_package_adaptive`) replaces them, read back the same way."""

from __future__ import annotations

import time
from dataclasses import replace

from gcsplan.mavlink.items import MISSION_TYPE_FENCE, MISSION_TYPE_RALLY, RawItem
from gcsplan.sitl.flight import download_items
from gcsplan.sitl.px4_flight import connect_px4
from gcsplan.upload.adaptive import upload_package_adaptive
from gcsplan.upload.readback import compare_readback
from gcsplan.upload.session import upload_package_sync
from gcsplan.upload.storage import stored_item
from tests._px4 import PX4, PX4_HOME, px4
from tests._sim import make_package
from tests.test_px4_storage_model import field_differences, upload_rally_mavsdk

pytestmark = PX4

INSTANCE = 7
E7 = 10_000_000


def _rally() -> tuple[RawItem, ...]:
    lat, lon = round(PX4_HOME[0] * E7), round(PX4_HOME[1] * E7)
    return (RawItem(seq=0, frame=3, command=5100, autocontinue=0, x=lat + 12345, y=lon - 6789, z=50.5,
                    mission_type=MISSION_TYPE_RALLY),
            RawItem(seq=1, frame=0, command=5100, autocontinue=0, x=lat - 20000, y=lon + 15000, z=560.25,
                    param1=1.5, mission_type=MISSION_TYPE_RALLY))


def test_px4_upload_and_readback_match_the_storage_model() -> None:
    t0 = time.monotonic()
    pkg = replace(make_package("px4", 8, n_fence=2), name="live")
    # a yaw PX4 wraps and a pass radius it drops: the read-back must tolerate both
    items = list(pkg.items)
    items[2] = replace(items[2], param3=25.0, param4=-90.0)
    pkg = replace(pkg, items=tuple(items))
    rally = _rally()
    with px4(INSTANCE, speedup=1.0) as proc:
        report = upload_package_sync(pkg, proc.url, timeout_s=30.0)
        upload_rally_mavsdk(proc.url, rally)
        mav = connect_px4(proc.gcs_url)
        try:
            got = download_items(mav)
            got_fence = download_items(mav, mission_type=MISSION_TYPE_FENCE)
            got_rally = download_items(mav, mission_type=MISSION_TYPE_RALLY)
            elapsed_s = time.monotonic() - t0
            # the adaptive transfer (gcsplan's own mission protocol client) against the same PX4, on the API link
            pkg_b = make_package("px4", 12, n_fence=3)
            adaptive = upload_package_adaptive(pkg_b, proc.url, timeout_s=30.0)
            got_b, got_b_fence = download_items(mav), download_items(mav, mission_type=MISSION_TYPE_FENCE)
        finally:
            mav.close()
    assert adaptive.readback_ok and "adaptive transfer" in adaptive.link_note
    assert compare_readback(pkg_b.items, got_b, "px4", kind="mission").ok
    assert compare_readback(pkg_b.fence, got_b_fence, "px4", kind="fence").ok
    assert report.readback_ok and report.vehicle_autopilot == "px4" and report.profile == "px4"
    assert report.n_mission_items == len(pkg.items) and report.n_fence_items == len(pkg.fence) == 2
    assert got[2].param4 == 270.0 and got[2].param3 == 0.0 and got[2].frame == 6
    diffs = {}
    for kind, sent, back in (("mission", pkg.items, got), ("fence", pkg.fence, got_fence), ("rally", rally, got_rally)):
        assert len(back) == len(sent), f"{kind}: {len(sent)} sent, PX4 holds {len(back)}"
        diffs.update({(kind, s.seq): field_differences(stored_item("px4", s), b) for s, b in zip(sent, back,
                                                                                                 strict=True)})
    assert {k: v for k, v in diffs.items() if v} == {}
    assert elapsed_s < 60.0
