"""Evaluation: metrics on arrays, and the loop that runs any estimator over held-out windows."""

from .evaluate import METRICS, check_skeleton, evaluate, format_content_table, format_table, load_any
from .metrics import window_metrics

__all__ = ["METRICS", "check_skeleton", "evaluate", "format_content_table", "format_table", "load_any", "window_metrics"]
