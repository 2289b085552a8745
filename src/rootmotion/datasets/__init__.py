"""Datasets: which files (sources), their preprocessed features (clips), and windows over them."""

from .clips import Clips, WindowDataset, cache_folder, preprocess
from .sources import (
    BANDAI,
    SPLITS,
    collect_files,
    contents_of,
    find_bandai,
    has_splits,
    resolve,
)

__all__ = [
    "Clips",
    "WindowDataset",
    "cache_folder",
    "preprocess",
    "BANDAI",
    "SPLITS",
    "collect_files",
    "contents_of",
    "find_bandai",
    "has_splits",
    "resolve",
]
