"""The kinematics core: quaternions, forward kinematics, resampling. Pure functions on arrays."""

from . import quaternions
from .forward import forward_kinematics
from .resample import resample, path_at, resample_arrays, resample_path

__all__ = ["quaternions", "forward_kinematics", "resample", "resample_arrays", "resample_path", "path_at"]
