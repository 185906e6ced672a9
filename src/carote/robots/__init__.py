"""Robot descriptions and the :class:`MobileManipulator` model."""

from carote.robots.bases import FixedBase, HolonomicBase, MobileBase, UnicycleBase
from carote.robots.mobile_manipulator import BASE_FRAME, MobileManipulator
from carote.robots.youbot import youbot, youbot_mjcf_path, youbot_urdf_path

__all__ = [
    "BASE_FRAME",
    "FixedBase",
    "HolonomicBase",
    "MobileBase",
    "MobileManipulator",
    "UnicycleBase",
    "youbot",
    "youbot_mjcf_path",
    "youbot_urdf_path",
]
