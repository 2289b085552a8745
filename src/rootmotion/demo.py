"""The main job end to end, with nothing but the package: a real capture (the bundled CMU
walk, another studio and rig than the default model learnt from; see ``data/README.md``)
loses its root translation, gets it back from the default model and from the kinematic
baseline, and everything is written out to look at: the BVH files, a plot, a video, and the
metrics against the capture's own root. ``procedural=True`` runs the same on a procedural
walk that turns into a run (known root, real flight phases), which the tests use.
"""

from __future__ import annotations

import json
import os
import pathlib
from typing import Any

import numpy as np

from . import procedural
from .estimation import estimate, resolve_estimator
from .evaluation.metrics import jitter_step, native_jitter, window_metrics
from .features import FeatureLayout, foot_joints, motion_features, window_targets
from .formats import atomic_write_text, load
from .models.baselines import KinematicBaseline
from .motion import Motion

DEMO_CLIP = pathlib.Path(__file__).parent / "data" / "cmu-35_01.bvh.gz"
DEMO_CM_PER_UNIT = 1.2791  # the cgspeed DAZ rig's unit (data/README.md)


def demo_clip() -> Motion:
    """The bundled CMU walk in centimetres, without its first frame (a synthetic rest pose)."""
    motion = load(DEMO_CLIP)
    motion = motion.frames(1, motion.num_frames)
    return motion.replace(offsets=motion.offsets * DEMO_CM_PER_UNIT, root_positions=motion.root_positions * DEMO_CM_PER_UNIT,
                          source=None, name="CMU 35_01 (walk)")


def kinematic_for(motion: Motion) -> KinematicBaseline:
    """The kinematic baseline on the clip's own skeleton, told the height at which its lowest
    foot point stands (the median over the clip; the estimates are not)."""
    below, joint_names, parents = motion.skeleton_below_root()
    feet = below[foot_joints(joint_names)]
    floor = float(np.median(motion.global_positions()[:, feet, 1].min(axis=1)))
    return KinematicBaseline(joint_names, motion.fps, 256, contact_height=floor, parents=list(parents))


def clip_metrics(truth, estimated, model_fps: float | None = None) -> dict[str, float]:
    """The evaluation metrics of a whole clip taken as one window; jitter (the estimate's and
    the truth's) on the clip's frames that a model at ``model_fps`` also has, as the reports
    take it (:func:`~rootmotion.evaluation.metrics.jitter_step`; None: on every frame)."""
    features, true_roots = motion_features(truth)
    _, estimated_roots = motion_features(estimated)
    _, names, parents = truth.skeleton_below_root()
    layout = FeatureLayout.of(names, parents)
    mask = np.ones((1, len(features)), dtype=bool)
    metrics = window_metrics(window_targets(estimated_roots[None]), window_targets(true_roots[None]), mask,
                             layout.foot_positions(features[None]), truth.fps, layout.leg_length(features[None], mask))
    found = {name: float(values[0]) for name, values in metrics.items()}
    if model_fps:
        step = jitter_step(truth.fps, model_fps)
        found["jitter_m_s3"], found["jitter_true_m_s3"] = (native_jitter(roots, truth.fps, step) for roots in (estimated_roots, true_roots))
    return found


def demo_metrics(truth, estimator, model_fps: float | None = None) -> dict[str, float]:
    """The metrics of ``estimator`` on a clip whose root is known, estimated from its joints
    alone; jitter on the frames a model at ``model_fps`` has (None: the estimator's own rate)."""
    stripped = truth.replace(root_positions=np.zeros_like(truth.root_positions))
    estimator = resolve_estimator(estimator)
    return clip_metrics(truth, estimate(stripped, estimator, keep_start=False), model_fps or estimator.fps)


def run_demo(out: str | os.PathLike = "rootmotion-demo", model: Any = None, video: bool = True, progress: bool = True,
             procedural_clip: bool = False) -> dict[str, Any]:
    from .visualisation.plot import plot_clips
    from .visualisation.render import render_clips

    out = pathlib.Path(out)
    out.mkdir(parents=True, exist_ok=True)
    truth = procedural.demo_clip(fps=60.0).motion if procedural_clip else demo_clip()
    clip = "procedural walk then run" if procedural_clip else "CMU 35_01, a walk captured at 120 fps on a DAZ-named rig"
    truth.name = "ground truth"
    stripped = truth.replace(root_positions=np.zeros_like(truth.root_positions))  # the root is lost
    estimator = resolve_estimator(model)
    estimates = {
        "default model" if model in (None, "default") else "model": estimate(stripped, estimator, keep_start=False),
        "kinematic baseline": estimate(stripped, kinematic_for(truth), keep_start=False),
    }
    start = truth.global_positions()[0, truth.root] * [1, 0, 1]
    estimates = {name: m.replace(root_positions=m.root_positions + start) for name, m in estimates.items()}
    files = {"input (no root)": out / "demo-input.bvh", "ground truth": out / "demo-truth.bvh"}
    stripped.save(files["input (no root)"])
    truth.save(files["ground truth"])
    for name, motion in estimates.items():
        files[name] = out / f"demo-{name.split()[0]}.bvh"
        motion.save(files[name])
    before = stripped.replace(root_positions=stripped.root_positions + truth.global_positions()[:1, truth.root])
    before.name = "input (root removed)"
    compared = {"input (root removed)": before, **estimates}  # one list, one order: one colour each in the picture and the video
    files["plot"] = plot_clips(truth, compared, out / "demo.png", title=f"rootmotion demo: {clip}")
    if video:
        files["video"] = render_clips({"ground truth": truth, **compared}, out / "demo.mp4", progress=progress)
    report = {
        "clip": f"{clip}, {truth.num_frames} frames at {truth.fps:g} fps",
        "metrics": {name: clip_metrics(truth, motion, estimator.fps) for name, motion in estimates.items()},
        "files": {name: str(path) for name, path in files.items()},
    }
    atomic_write_text(out / "metrics.json", json.dumps(report, indent=2) + "\n")
    return report


def format_report(report: dict[str, Any]) -> str:
    lines = [report["clip"], "", f"{'estimate':<20} {'MSE cm²':>10} {'horiz cm':>9} {'vert cm':>8} {'jitter m/s³':>12} {'sliding cm/frame':>17}"]
    for name, m in report["metrics"].items():
        lines.append(f"{name:<20} {m['mse_cm2']:>10.1f} {m['horizontal_error_cm']:>9.1f} {m['vertical_error_cm']:>8.2f} "
                     f"{m['jitter_m_s3']:>12.1f} {m['foot_sliding_cm']:>17.3f}")
    truth = next(iter(report["metrics"].values()))
    lines.append(f"{'ground truth':<20} {0:>10.1f} {0:>9.1f} {0:>8.2f} {truth['jitter_true_m_s3']:>12.1f} {truth['foot_sliding_true_cm']:>17.3f}")
    lines += ["", *(f"{name}: {path}" for name, path in report["files"].items())]
    return "\n".join(lines)
