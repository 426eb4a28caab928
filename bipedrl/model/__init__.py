"""The controller's model (Pinocchio): Ĥ, ĥ, Ĵ of eq. 1–3 from the estimated parameters."""

from bipedrl.model.dynamics import NQ, NV, ModelError, RobotModel

__all__ = ["NQ", "NV", "ModelError", "RobotModel"]
