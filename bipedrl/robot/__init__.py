"""The biped of Table 1: parameters, joint numbering (Fig. 1) and URDF generation."""

from bipedrl.robot.joints import N_JOINTS, URDF_JOINTS, paper_names, paper_to_urdf
from bipedrl.robot.params import Geometry, RobotParams, table1
from bipedrl.robot.urdf import urdf_string, write_urdf

__all__ = ["N_JOINTS", "URDF_JOINTS", "Geometry", "RobotParams", "paper_names",
           "paper_to_urdf", "table1", "urdf_string", "write_urdf"]
