"""The gcsplan error tree.

::

    GcsplanError
    ├── MissionFileError (ValueError)      bad or unreadable mission file / field
    ├── PlanningError
    │   └── NoPathFoundError               the planner reported a failure status
    ├── VerificationError                  an independent check rejected a result
    ├── ExportError                        a file could not be written or read back
    └── UploadError (RuntimeError)         talking to a vehicle failed
        ├── VehicleNotFoundError           no autopilot answered within the timeout
        ├── ReadbackMismatchError          what the vehicle holds differs from what was sent
        ├── ProfileMismatchError           the file was encoded for another autopilot
        ├── VehicleRejectedError           the vehicle refused the upload (MISSION_ACK error)
        └── LinkLostError                  the link failed or timed out during a transfer

Every message says where the problem is, what was found and what was expected.
"""

from __future__ import annotations

from collections.abc import Mapping
from typing import Any


def show_value(value: object) -> str:
    """How a field value read from a file is quoted in an error message.

    >>> show_value("big"), show_value(None), show_value([1]), show_value(-3)
    ("'big'", 'nothing (null)', 'a list', '-3')
    """
    if isinstance(value, str):
        return repr(value)
    if value is None:
        return "nothing (null)"
    if isinstance(value, Mapping):
        return "a mapping"
    if isinstance(value, list):
        return "a list"
    return str(value)


def show_field_value(value: object) -> str:
    """:func:`show_value`, but a short list of scalars (a position) is shown whole.

    >>> show_field_value([47.1, 8.5]), show_field_value([[1, 2]])
    ('[47.1, 8.5]', 'a list')
    """
    if isinstance(value, list | tuple) and len(value) <= 4 and all(
            isinstance(v, str | int | float | bool) or v is None for v in value):
        return "[" + ", ".join(show_value(v) for v in value) + "]"
    return show_value(value)


class GcsplanError(Exception):
    """Root of every error gcsplan raises on purpose."""


class MissionFileError(GcsplanError, ValueError):
    """A mission file is unreadable or one of its fields is invalid."""


class PlanningError(GcsplanError):
    """Planning could not produce a trajectory."""


class NoPathFoundError(PlanningError):
    """The planner ended with a failure status; ``result`` holds the details."""

    def __init__(self, message: str, result: Any = None) -> None:
        super().__init__(message)
        self.result = result


class VerificationError(GcsplanError):
    """An independent verifier rejected a trajectory or mission."""


class ExportError(GcsplanError):
    """An output file could not be produced."""


class UploadError(GcsplanError, RuntimeError):
    """Uploading to, or reading back from, a vehicle failed.

    ``vehicle_state`` says what the vehicle's mission is now (for example
    ``"unchanged"``, ``"undefined: upload again"``).
    """

    def __init__(self, message: str, vehicle_state: str = "unknown") -> None:
        super().__init__(message)
        self.vehicle_state = vehicle_state


class VehicleNotFoundError(UploadError):
    """No autopilot was seen on the link within the timeout."""


class ReadbackMismatchError(UploadError):
    """The mission read back from the vehicle differs from the one sent."""


class ProfileMismatchError(UploadError):
    """The mission was encoded for another autopilot than the one on the link."""


class VehicleRejectedError(UploadError):
    """The vehicle answered the upload with an error (too many items, bad frame, ...).

    ``result`` is the name of mavsdk's ``MissionRawResult`` (for example
    ``"TOO_MANY_MISSION_ITEMS"``).
    """

    def __init__(self, message: str, vehicle_state: str = "unknown", result: str = "") -> None:
        super().__init__(message, vehicle_state)
        self.result = result


class LinkLostError(UploadError):
    """The link dropped, or every retry timed out, during an upload or download."""
