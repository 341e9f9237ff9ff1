"""Stage 7, harness: the Pinocchio reference, model verification, simulation and benchmarks."""
from .reference import PinocchioArm, PinocchioSystem
from .verify import VerifyReport, verify_model

__all__ = ["PinocchioArm", "PinocchioSystem", "VerifyReport", "verify_model"]
