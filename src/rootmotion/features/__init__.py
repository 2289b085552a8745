"""Features and targets for the models, and the windows they are cut into."""

from .paper import (
    HORIZONTAL,
    bone_lengths,
    features_from_kinematics,
    foot_joints,
    motion_features,
    num_features,
    scale_bones,
    split_features,
    turn_about_vertical,
    warp_time,
    window_targets,
)
from .layout import FeatureLayout
from .windows import cut_windows, window_starts

__all__ = [
    "FeatureLayout",
    "HORIZONTAL",
    "bone_lengths",
    "features_from_kinematics",
    "foot_joints",
    "scale_bones",
    "split_features",
    "turn_about_vertical",
    "warp_time",
    "motion_features",
    "num_features",
    "window_targets",
    "cut_windows",
    "window_starts",
]
