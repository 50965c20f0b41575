"""``--signing-key FILE`` and ``gcsplan signing setup`` (issue 20, part 1): the command line's side of signing.

The key handling is :mod:`gcsplan.upload.signing`, the signed upload and SETUP_SIGNING
:mod:`gcsplan.upload.signed`; this module picks the upload function for a ``--signing-key`` and words
the setup's summary. Neither ever shows the key.
"""

from __future__ import annotations

import functools
from collections.abc import Callable
from typing import Any

from gcsplan.upload.report import UploadReport

__all__ = ["signing_setup_command", "signing_setup_rows", "uploader"]


def uploader(key_file: str | None, transfer: str = "mavsdk", url: str | None = None) -> Callable[..., UploadReport]:
    """The upload function for ``--signing-key`` and ``--transfer`` on ``url`` (None: the built-in vehicle).

    The adaptive transfer (:mod:`gcsplan.upload.adaptive`) signs with pymavlink itself; mavsdk's upload is
    signed through a loopback relay (:mod:`gcsplan.upload.signed`). The key file is read (and an unsafe
    one refused) here, before anything is planned or sent.
    """
    from gcsplan.upload.adaptive import uses_adaptive_transfer

    key = None
    if key_file is not None:
        from gcsplan.upload.signing import load_key

        key = load_key(key_file)
    upload: Callable[..., Any]
    if uses_adaptive_transfer(url or "", transfer):
        from gcsplan.upload.adaptive import upload_package_adaptive

        upload = functools.partial(upload_package_adaptive, key=key)
    elif key is None:
        from gcsplan.upload.session import upload_package_sync

        upload = upload_package_sync
    else:
        from gcsplan.upload.signed import upload_package_signed

        upload = functools.partial(upload_package_signed, key=key)
    return upload


def signing_setup_rows(url: str, key_file: str, *, timeout_s: float) -> list[tuple[str, str]]:
    """Send SETUP_SIGNING with the key of ``key_file`` to the vehicle on ``url``; the summary rows."""
    from gcsplan.upload.signed import setup_signing
    from gcsplan.upload.signing import load_key

    key = load_key(key_file)
    r = setup_signing(url, key, timeout_s=timeout_s)
    return [
        ("vehicle", f"system {r.system_id} component {r.component_id} on {url}"),
        ("key", f"{key.path} ({key.origin}); the vehicle signs its messages with it "
                f"({r.confirm_time_s:.2f} s after SETUP_SIGNING)"),
        ("timestamp", f"initial {r.initial_timestamp_10us} (10 µs since 2015-01-01), stored in "
                      f"{key.path.name}.timestamp"),
        ("note", "unsigned messages are now refused on every channel but the vehicle's first (serial0/USB)"),
    ]


def signing_setup_command(url: str, key_file: str, *, timeout_s: float, quiet: bool) -> int:
    """``gcsplan signing setup --connect URL --key FILE``: send the key, print the summary; exit code 0."""
    from gcsplan.report.summary import print_rows

    rows = signing_setup_rows(url, key_file, timeout_s=timeout_s)
    if not quiet:
        print_rows(f"gcsplan signing setup: {url}", rows)
    return 0
