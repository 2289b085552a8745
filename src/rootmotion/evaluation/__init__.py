"""Evaluation: metrics on arrays, and the loop that runs any estimator over held-out windows."""

from .evaluate import METRICS, evaluate, format_content_table, format_table, load_any
from .metrics import window_metrics

__all__ = ["METRICS", "evaluate", "format_content_table", "format_table", "load_any", "window_metrics"]
