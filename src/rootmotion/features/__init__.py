"""Features and targets for the models, and the windows they are cut into."""

from .paper import (
    HORIZONTAL,
    bone_lengths,
    features_from_kinematics,
    foot_joints,
    motion_features,
    num_features,
    split_features,
    turn_about_vertical,
    window_targets,
)
from .windows import cut_windows, window_starts

__all__ = [
    "HORIZONTAL",
    "bone_lengths",
    "features_from_kinematics",
    "foot_joints",
    "split_features",
    "turn_about_vertical",
    "motion_features",
    "num_features",
    "window_targets",
    "cut_windows",
    "window_starts",
]
