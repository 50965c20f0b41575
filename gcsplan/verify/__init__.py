"""The independent verifier: exact continuous clearance, curvature and end poses, with its own geometry."""

from gcsplan.verify.check import VerificationReport, verify_trajectory

__all__ = ["VerificationReport", "verify_trajectory"]
