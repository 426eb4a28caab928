"""Nominal walking pattern and nominal reactions (Sect. 5, Fig. 6, 7).

``plan(params, GaitConfig(...)) -> NominalGait``: ZMP preview control on a cart-table
model, refined on the multibody model (Pinocchio), legs by analytic IK, nominal ground
wrenches, ZMP, sole-sensor forces F_i⁰ and the landing-foot wrench F0.
"""

from bipedrl.gait.config import GaitConfig
from bipedrl.gait.nominal import NominalGait, link_positions, plan

__all__ = ["GaitConfig", "NominalGait", "link_positions", "plan"]
