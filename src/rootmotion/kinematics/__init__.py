"""The kinematics core: quaternions, forward kinematics, resampling. Pure functions on arrays."""

from . import quaternions
from .forward import forward_kinematics
from .resample import resample, resample_arrays

__all__ = ["quaternions", "forward_kinematics", "resample", "resample_arrays"]
