"""The ``rootmotion`` command line: a thin layer over the library.

Every subcommand reports bad input as one line ``path: line N: problem`` on stderr and
exits with code 2; commands over several files report each bad file and go on.
"""

from __future__ import annotations

import argparse
import json
import shlex
import signal
import sys
from typing import Callable, Sequence

from .errors import InputError, RootmotionError

EXIT_BAD_INPUT = 2
UNITS_METAVAR = "cm|m|mm|inch|cgspeed|CM_PER_UNIT"

# optional modules -> the extra that installs them (pyproject.toml)
_EXTRAS = {"matplotlib": "plot", "imageio_ffmpeg": "plot", "PIL": "plot", "tensorboard": "train", "bpy": "blender"}


def threading_is_main() -> bool:
    import threading

    return threading.current_thread() is threading.main_thread()


def _inspect(args: argparse.Namespace) -> int:
    from .formats import load_motion
    from .units import UNITS, cm_per_unit

    failed = 0
    rows = []
    for path in args.files:
        try:
            motion = load_motion(path, args.asf)
            scale = cm_per_unit(motion, args.units)  # the file's unit, told from its skeleton unless given
        except RootmotionError as error:
            print(error.about_file(path) if isinstance(error, InputError) else error, file=sys.stderr)
            failed += 1
            continue
        takes = _takes_of(path)
        rows.append(
            {
                "file": path,
                "frames": motion.num_frames,
                "fps": motion.fps,
                "duration_s": round(motion.duration, 4),
                "joints": motion.num_joints,
                "root": motion.joint_names[motion.root],
                "units": next((name for name, factor in UNITS.items() if factor == scale), f"{scale:g} cm"),
                "skeleton_height_cm": round(motion.skeleton_height() * scale, 2),
                "distance_travelled_cm": round(motion.distance_travelled() * scale, 2),
                **({"action": motion.source.take, "actions": takes} if takes else {}),
            }
        )
    if args.json:
        print(json.dumps(rows, indent=2))
    else:
        for row in rows:
            print(
                f"{row['file']}: {row['frames']} frames at {row['fps']:g} fps ({row['duration_s']:.2f} s), "
                f"{row['joints']} joints, root {row['root']}, skeleton height {row['skeleton_height_cm']:.1f} cm, "
                f"travelled {row['distance_travelled_cm']:.1f} cm" + _unit_note(row["units"])
                + (f" (action {row['action']})" if "action" in row else "")
            )
            for take in row.get("actions", []):
                print(f"  action {take['name']}: frames {take['first_frame']}-{take['last_frame']} at {take['fps']:g} fps "
                      f"({take['duration_s']:.2f} s)" + (" (read above; others with --action NAME)" if take["name"] == row["action"] else ""))
    return EXIT_BAD_INPUT if failed else 0


def _takes_of(path: str) -> list[dict]:
    """Every action (take) of an FBX or glTF file with its frame range and rate; [] for other files."""
    from .formats import BLENDER_SUFFIXES

    if not path.lower().endswith(BLENDER_SUFFIXES):
        return []
    import bpy

    from .formats.blender import _armature, actions

    armature = _armature(path)  # the scene load() left
    fps = bpy.context.scene.render.fps / bpy.context.scene.render.fps_base
    return [{"name": name, "first_frame": first, "last_frame": last, "fps": fps, "duration_s": round((last - first) / fps, 4)}
            for name, first, last in actions(armature, path)]


def _default_action_note(pairs: list[tuple[str, str]], action: str | None) -> None:
    """One line for each FBX or glTF file of several actions read without --action: which one."""
    from .formats import BLENDER_SUFFIXES

    if action is not None:
        return
    for source, _ in pairs:
        if source.lower().endswith(BLENDER_SUFFIXES):
            from .formats.blender import default_take, file_takes

            try:
                takes = file_takes(source)
                if len(takes) > 1:
                    print(f"{source}: action {default_take(source)} of {len(takes)} ({', '.join(takes)}); choose with --action NAME or all")
            except RootmotionError:
                pass  # said when the file is read


def _unit_note(units: str) -> str:
    from .units import UNITS

    return "" if units == "cm" else f" (the file in {units})" if units in UNITS else f" (the file in units of {units})"


def _train_settings():
    """The TrainConfig fields with a flag of their own, and each one's flag."""
    import dataclasses

    from .training.config import TrainConfig

    return [(field, "--" + field.name.replace("_", "-")) for field in dataclasses.fields(TrainConfig) if field.metadata["flag"]]


def _train_config(args: argparse.Namespace):
    import os

    from .training import TrainConfig

    overrides = {field.name: getattr(args, field.name) for field, _ in _train_settings()}
    overrides["data"] = args.data
    if args.model_option:
        overrides["model_options"] = dict(_parse_option(o) for o in args.model_option)
    config_file = args.config
    if args.resume and config_file is None:
        # a resumed run keeps its own settings; flags may only extend its budget
        run = args.out or os.path.join("runs", args.model or "attention")
        if os.path.exists(os.path.join(run, "config.json")):
            config_file = os.path.join(run, "config.json")
            overrides["out"] = run
    if config_file:
        return TrainConfig.from_file(config_file, **overrides)
    return TrainConfig.from_dict({k: v for k, v in overrides.items() if v is not None})


def _parse_option(text: str) -> tuple[str, object]:
    key, _, value = text.partition("=")
    for kind in (int, float):
        try:
            return key, kind(value)
        except ValueError:
            pass
    return key, value


def _train(args: argparse.Namespace) -> int:
    from .features.representations import REPRESENTATIONS
    from .models import available
    from .training import train

    try:
        config = _train_config(args)
    except (ValueError, OSError) as error:
        print(f"{args.config or 'settings'}: {error}", file=sys.stderr)
        return EXIT_BAD_INPUT
    for setting, value, known in (("model", config.model, available()), ("representation", config.representation, list(REPRESENTATIONS))):
        if value not in known:
            print(f"{args.config or 'settings'}: unknown {setting} {value!r}; known: {', '.join(known)}", file=sys.stderr)
            return EXIT_BAD_INPUT
    run = train(config, resume=args.resume, progress=not args.quiet)
    print(run)
    return 0


def _evaluate(args: argparse.Namespace) -> int:
    from .datasets import WindowDataset, preprocess, resolve
    from .evaluation import evaluate, format_content_table, format_table, load_any

    from .features.rigs import rig_of

    estimator = load_any(args.model, args.data, args.window, args.fps, args.device, progress=not args.quiet)
    clips = preprocess(resolve(args.data, args.split), estimator.fps, progress=not args.quiet, rig=rig_of(estimator))
    options = _estimate_options(args) if args.whole_clips else None
    result = evaluate(estimator, WindowDataset(clips, estimator.window, args.stride), args.batch_size, args.device, args.whole_clips, options)
    result["split"] = args.split
    result["whole_clips"] = args.whole_clips
    if args.json:
        print(json.dumps(result, indent=2))
    else:
        mode = "windows of whole-clip estimates" if args.whole_clips else "windows, each estimated alone"
        print(f"{result['model']} on {args.split}: {result['windows']} {mode}, {result['frames']} frames at {result['fps']:g} fps")
        print(format_table([result]))
        print()
        print(format_content_table([result]))
    return 0


def _reproduce(args: argparse.Namespace) -> int:
    from .evaluation.reproduce import reproduce

    out = reproduce(args.epochs, args.minutes, args.out, args.data, args.models, args.threads, progress=not args.quiet)
    print(out / "table1.md")
    return 0


def _generalisation(args: argparse.Namespace) -> int:
    from .evaluation.generalisation import write_report

    others = {}
    for item in args.compare or []:
        label, _, path = item.rpartition("=")
        if not label:
            raise InputError("--compare takes LABEL=CHECKPOINT", item)
        others[label] = path
    command = "rootmotion generalisation " + shlex.join([args.model, *(["--compare", *args.compare] if args.compare else []),
                                                          *(["--sets", *args.sets] if args.sets else []), "--out", args.out])
    print(write_report(args.model, args.out, others, command, progress=not args.quiet, sets=args.sets))
    return 0


def _fit_part(args: argparse.Namespace, part: str, what: str, fit) -> int:
    """A trained model's ``part`` set to ``fit(estimator)`` and saved, over it or to ``--out``."""
    import io
    import os

    import torch

    from .formats import atomic_write
    from .models.estimator import load_estimator

    path = os.path.join(args.model, "checkpoint.pt") if os.path.isdir(args.model) else args.model
    estimator = load_estimator(path)
    if not estimator.contact_points:
        raise InputError(f"the model has no contact outputs, so {what} has nothing to work on: train it with --contact-weight", path)
    setattr(estimator, part, fit(estimator))
    saved = torch.load(path, map_location="cpu", weights_only=True)
    buffer = io.BytesIO()
    torch.save({**saved, **estimator.checkpoint()}, buffer)  # a run's epoch, step and validation loss kept
    atomic_write(args.out or path, buffer.getvalue())
    print(f"{path} -> {args.out or path}: {what} fitted on {', '.join(args.data or ['bandai-namco'])}")
    return 0


def _fit_blend(args: argparse.Namespace) -> int:
    from .training.blend import fit_blend

    def fit(estimator):
        if args.unfamiliar and estimator.foot_contacts is None:
            raise InputError("--unfamiliar reads the contacts from the feet alone, which this model has not: fit them first with rootmotion fit-contacts", args.model)
        return fit_blend(estimator, args.data or ["bandai-namco"], clips_per_set=args.clips_per_set, seed=args.seed, kernel=args.kernel,
                         largest_error=args.network_error, unfamiliar=args.unfamiliar)

    return _fit_part(args, "unfamiliar_blend" if args.unfamiliar else "blend",
                     "the learned fusion for unfamiliar content" if args.unfamiliar else "the learned fusion", fit)


def _fit_travel(args: argparse.Namespace) -> int:
    from .training.travel import fit_travel_gain

    def fit(estimator):
        found = fit_travel_gain(estimator, args.data, split=args.split)
        if found is None:
            print("no gain on the grid beats none: the model's travel is left as it is")
        return found

    return _fit_part(args, "travel_gain", "its travel calibration", fit)


def _fit_contacts(args: argparse.Namespace) -> int:
    from .training.contacts import fit_foot_contacts

    return _fit_part(args, "foot_contacts", "the contacts from the feet alone", lambda estimator: fit_foot_contacts(
        estimator, args.data or ["bandai-namco"], clips_per_set=args.clips_per_set, epochs=args.epochs, seed=args.seed))


def _generate(args: argparse.Namespace) -> int:
    from . import procedural

    if args.kind == "set":
        kinds = tuple(args.kinds.split(",")) if args.kinds else procedural.DEFAULT_KINDS
        folder = procedural.write_set(args.out, args.clips, seed=args.seed, fps=args.fps, kinds=kinds, foot_roll=args.foot_roll,
                                      **_length(args))
        print(f"{folder}: {args.clips} procedural clips with a train split and labels.csv")
        return 0
    if not args.out.lower().endswith((".bvh", ".bvh.gz")):
        raise InputError("generate writes BVH (.bvh or .bvh.gz): the procedural body is on the Bandai-Namco rig, "
                         "which AMASS .npz (SMPL's body) and the other formats cannot hold", args.out)
    if args.kind == "demo":
        if args.seconds is not None:
            raise InputError("generate demo has a fixed length (9.5 s); --seconds is for walk, run and set", args.out)
        motion = procedural.demo_clip(fps=args.fps).motion
    else:
        motion = getattr(procedural, args.kind)(fps=args.fps, **_length(args))
    motion.save(args.out)
    print(f"{args.out}: {motion.name}, {motion.num_frames} frames at {motion.fps:g} fps")
    return 0


def _length(args: argparse.Namespace) -> dict:
    return {} if args.seconds is None else {"seconds": args.seconds}


def _inputs_and_targets(args: argparse.Namespace, suffix: str) -> list[tuple[str, str]]:
    """(input, output) pairs of a command that writes one file per motion file it is given:
    OUT itself for one file, else OUT/NAME (OUT/SUBFOLDER/NAME for a file in a subfolder of
    a folder given, so that takes of one name in several folders stay apart); without OUT,
    NAME``suffix``.EXT beside the input (files already so named are skipped when a folder is
    given)."""
    import os

    from .datasets import collect_files
    from .datasets.sources import is_motion_file
    from .formats import strip_motion_suffix

    found = [(path, os.path.relpath(path, given) if os.path.isdir(given) else path.name)  # (input, its place under OUT)
             for given in args.inputs for path in collect_files([given])]
    found = [(p, under) for p, under in found if not strip_motion_suffix(str(p)).endswith(suffix) or p.name in args.inputs]
    if not found:
        raise InputError("no motion files here", " ".join(args.inputs))
    inputs = [path for path, _ in found]
    single_file = len(inputs) == 1 and not os.path.isdir(args.inputs[0])
    if args.out and not single_file and is_motion_file(args.out):
        raise InputError("several inputs need an output folder, not a file name", args.out)
    targets = [_target(path, args.out, single_file, suffix, under) for path, under in found]
    clashes = sorted({t for t in targets if targets.count(t) > 1})
    if clashes:
        raise InputError("two inputs would be written to the same output (the same name in two folders given)", clashes[0])
    replaced = [str(p) for p, t in zip(inputs, targets) if os.path.exists(t) and os.path.samefile(p, t)]
    if replaced and not args.overwrite:
        raise InputError("the output would replace this input, and its original root with it: "
                         "name another output with -o, or give --overwrite", replaced[0])
    return [(str(path), str(target)) for path, target in zip(inputs, targets)]


def _estimate(args: argparse.Namespace) -> int:
    import numpy as np

    from .estimation import resolve_estimator
    from .estimation.batch import default_jobs, estimate_files
    from .features.skeletons import load_joint_map
    from .formats import atomic_write, strip_motion_suffix

    pairs = _inputs_and_targets(args, "-root")
    options = _estimate_options(args).replace(keep_start=not args.origin, keep_height=args.keep_height, fps=args.fps, units=args.units,
                                              root_bone=args.root_bone, joint_map=load_joint_map(args.joint_map) if args.joint_map else None,
                                              asf=args.asf, strict=args.strict,
                                              action=args.action, keep_sway=args.keep_sway)
    estimator = resolve_estimator(args.model)
    from .pretrained import terms

    print(f"model: {args.model} ({terms(args.model, estimator.licence)})")
    jobs = default_jobs() if args.jobs is None else args.jobs
    _default_action_note(pairs, args.action)
    failed = 0
    results, say = _with_progress(estimate_files(pairs, estimator, options, jobs), len(pairs), args.quiet)
    for done in results:
        for warning in done.warnings:
            say(f"warning: {warning}", file=sys.stderr)
        if done.error is not None:
            say(done.error, file=sys.stderr)
            failed += 1
            continue
        roots, stem = done.estimated.root_positions, strip_motion_suffix(done.target)
        try:
            if args.npz:
                import io

                buffer = io.BytesIO()
                np.savez(buffer, root_positions=roots, fps=done.estimated.fps, root=done.estimated.root)
                atomic_write(stem + ".root.npz", buffer.getvalue())
            if args.csv:
                times = np.arange(len(roots)) / done.estimated.fps
                rows = [f"{i},{t:.6f},{x:.4f},{y:.4f},{z:.4f}" for i, (t, (x, y, z)) in enumerate(zip(times, roots))]
                atomic_write(stem + ".root.csv", ("frame,time_s,x_cm,y_cm,z_cm\n" + "\n".join(rows) + "\n").encode())
        except RootmotionError as error:  # a full disk: this file fails, the rest go on
            say(error, file=sys.stderr)
            failed += 1
            continue
        read_as = UNFAMILIAR_NOTE if done.estimated.unfamiliar and options.unfamiliar is None else ""
        say(f"{done.source} -> {done.target}{read_as}")
    return EXIT_BAD_INPUT if failed else 0


# what the one-line result adds where the clip's own feet decided it is unlike the model's training
UNFAMILIAR_NOTE = " (read as unfamiliar content: contacts from the feet alone; --no-unfamiliar to not)"


def _in_place(args: argparse.Namespace) -> int:
    import os


    failed = 0
    pairs = _inputs_and_targets(args, "-inplace")
    _default_action_note(pairs, args.action)
    results, say = _with_progress(pairs, len(pairs), args.quiet)
    for source, target in results:
        try:
            os.makedirs(os.path.dirname(os.path.abspath(target)), exist_ok=True)
            _write_in_place(source, target, args.root_bone, args.action, args.asf)
        except (RootmotionError, OSError) as error:
            say(_one_line(error, source, target), file=sys.stderr)
            failed += 1
            continue
        say(f"{source} -> {target}")
    return EXIT_BAD_INPUT if failed else 0


def _with_progress(items, total: int, quiet: bool):
    """``items`` with a progress bar (files done, time left) on the terminal for several files,
    and the print that keeps lines above it; as they are when quiet, alone, or not on a terminal."""
    if quiet or total < 2 or not (sys.stdout.isatty() and sys.stderr.isatty()):
        return items, print
    from tqdm import tqdm

    bar = tqdm(items, total=total, unit="file", file=sys.stderr, dynamic_ncols=True)
    return bar, lambda text, file=sys.stdout: bar.write(str(text), file=file)


def _write_in_place(source: str, target: str, root_bone: str | None, action: str | None, asf: str | None = None) -> None:
    from .estimation.rootbone import to_in_place
    from .formats import BLENDER_SUFFIXES, load, load_motion

    if action is None or not source.lower().endswith(BLENDER_SUFFIXES):
        if action is not None:
            raise InputError("--action is for FBX and glTF files", source)
        to_in_place(load_motion(source, asf), root_bone).save(target)
        return
    from .formats.blender import file_takes, write_blender

    takes = file_takes(source) if action == "all" else [action]
    motions = [load(source, action=take) for take in takes]
    write_blender([to_in_place(m, root_bone) for m in motions if m.source.take is not None], target)


def _one_line(error: Exception, source: str, target: str) -> str:
    """A failure of one file of a batch as its line: an input error naming the input, an OS
    error the file it names (else the output)."""
    from .errors import os_problem

    if isinstance(error, InputError):
        return str(error.about_file(source))
    return os_problem(error, target) if isinstance(error, OSError) else str(error)


def _target(path, out: str | None, single_file: bool, suffix: str, under: str) -> str:
    """Where the output for ``path`` goes, ``under`` being its place in OUT (see :func:`_inputs_and_targets`)."""
    import os

    from .datasets.sources import is_motion_file
    from .formats import strip_motion_suffix

    path = str(path)
    if out is None:
        stem = strip_motion_suffix(path)
        return stem + suffix + path[len(stem):]
    if single_file and is_motion_file(out):
        return out
    return os.path.join(out, under)


class _Ranged:
    """An argparse type: a number from ``low`` to ``high`` (both included unless ``above``
    says ``low`` is not), refused in one line naming the range; ``words`` are accepted as
    they are (``auto``). The range is also shown in ``--help`` (:func:`_show_ranges`)."""

    def __init__(self, kind: type, low: float, high: float, unit: str = "", above: bool = False, odd: bool = False,
                 words: tuple[str, ...] = ()):
        self.kind, self.low, self.high, self.unit, self.above, self.odd, self.words = kind, low, high, unit, above, odd, words
        self.__name__ = kind.__name__

    @property
    def range_text(self) -> str:
        low = f"above {self.low:g}" if self.above else f"{self.low:g}"
        text = f"{low} to {self.high:g}" + (f" {self.unit}" if self.unit else "") + (", odd" if self.odd else "")
        return ", or ".join([*self.words, text])

    def __call__(self, text: str):
        if text in self.words:
            return text
        try:
            value = self.kind(text)
        except ValueError:
            value = None
        if value is None or not (self.low < value if self.above else self.low <= value) or not value <= self.high or (self.odd and value % 2 == 0):
            number = "a whole number" if self.kind is int else "a number"
            raise argparse.ArgumentTypeError(f"must be {''.join(w + ' or ' for w in self.words)}{number} from "
                                             f"{self.range_text.split(', or ')[-1]}, got {text}")
        return value


def _units(text: str) -> str:
    """--units: a unit's name, or centimetres per unit in the range :data:`UNITS_RANGE`."""
    from .units import UNITS

    if text not in UNITS:
        try:
            value = float(text)
        except ValueError:
            value = float("nan")
        low, high = UNITS_RANGE
        if not low <= value <= high:
            raise argparse.ArgumentTypeError(f"units must be one of {', '.join(UNITS)} or {low:g} to {high:g} centimetres per unit, got {text}")
    return text


def _bone_name(text: str) -> str:
    """A joint name every BVH reader reads back: not empty, no whitespace, no braces."""
    if not text or any(c.isspace() or c in "{}" for c in text):
        raise argparse.ArgumentTypeError(f"must be a joint name without spaces or braces (BVH readers cut names there), got {text!r}")
    return text


UNITS_RANGE = (0.01, 1000.0)  # centimetres per unit: a tenth of a millimetre to ten metres
_FPS = _Ranged(float, 1, 1000, "frames per second")
_SEED = _Ranged(int, 0, 2**32 - 1)
_THREADS = _Ranged(int, 1, 1024)
_positive_int = _Ranged(int, 1, 1_000_000)  # generic ranges, for a count or a quantity with no tighter bound
_positive = _Ranged(float, 0, 1e9, above=True)
_smoothing = _Ranged(float, 0, 1000, "frames", words=("auto",))


def _kinds(text: str) -> str:
    from . import procedural

    unknown = sorted(set(text.split(",")) - set(procedural.KINDS))
    if unknown:
        raise argparse.ArgumentTypeError(f"unknown kind {', '.join(map(repr, unknown))}: choose from {', '.join(procedural.KINDS)}")
    return text


def _add_train_settings(train: argparse.ArgumentParser) -> None:
    """A flag for each training setting that has one, as the setting describes itself
    (:func:`rootmotion.training.config._setting`): its help, type, range and choices."""
    for field, flag in _train_settings():
        meta = field.metadata
        kind = meta["kind"]
        if meta["low"] is not None:
            kind = _Ranged(kind, meta["low"], meta["high"], meta["unit"], above=meta["above"])
        if meta["flag"] == "switch":
            train.add_argument(flag, dest=field.name, action="store_true", default=None, help=meta["help"])
        elif meta["flag"] == "values":
            train.add_argument(flag, dest=field.name, nargs="+", type=kind, metavar=field.name.split("_")[-1].rstrip("s").upper(),
                               help=meta["help"])
        else:
            train.add_argument(flag, dest=field.name, type=kind, help=meta["help"], choices=meta["choices"])


def _show_ranges(parser: argparse.ArgumentParser) -> None:
    """Put each ranged option's range into its ``--help`` text, for every subcommand."""
    for action in parser._actions:
        if isinstance(action, argparse._SubParsersAction):
            for sub in action.choices.values():
                _show_ranges(sub)
        elif isinstance(action.type, _Ranged):
            action.help = f"{action.help or ''} [{action.type.range_text}]".strip()
        elif action.type is _units:
            action.help = f"{action.help or ''} [a name, or {UNITS_RANGE[0]:g} to {UNITS_RANGE[1]:g} cm per unit]".strip()


class _Parser(argparse.ArgumentParser):
    """argparse's parser, its errors one line (no usage block) with exit code 2."""

    def error(self, message: str):
        self.exit(EXIT_BAD_INPUT, f"{self.prog}: {message} (--help lists the options)\n")


def _add_data_argument(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("--data", nargs="+", metavar="SPEC", help="bandai-namco (default; its standard split), a folder with splits/, or files, folders and .txt lists")


def _load_compared(clip: str, compare: Sequence[str] | None, units: str | None = None, asf: str | None = None):
    """The reference motion with its label, and {label: (path, motion)} of the compared ones
    (labels are file names, or the paths as given where two files share a name), each in
    centimetres (its unit told from its skeleton unless ``units`` says it), as drawn; AMC
    files with the skeleton file ``asf`` where given."""
    import os

    from .formats import load_motion
    from .units import cm_per_unit, scaled

    def in_cm(path: str):
        motion = load_motion(path, asf)
        try:
            return scaled(motion, cm_per_unit(motion, units))
        except InputError as error:
            raise error.about_file(path) from None

    paths = [clip, *(compare or [])]
    names = [os.path.basename(p) for p in paths]
    labels: list[str] = []
    for path, name in zip(paths, names):
        label = name if names.count(name) == 1 else path
        while label in labels:
            label += "'"
        labels.append(label)
    motions = [in_cm(path) for path in paths]
    others = {label: (path, motion) for label, path, motion in zip(labels[1:], paths[1:], motions[1:])}
    return motions[0], labels[0], others


def _plot(args: argparse.Namespace) -> int:
    from .visualisation.plot import plot_clips

    reference, label, others = _load_compared(args.clip, args.compare, args.units, args.asf)
    out = plot_clips(reference, {name: motion for name, (_, motion) in others.items()}, args.out, args.title, label)
    print(out)
    return 0


def _render(args: argparse.Namespace) -> int:
    from .visualisation.render import joint_differences, render_clips

    reference, label, others = _load_compared(args.clip, args.compare, args.units, args.asf)
    for path, motion in others.values():
        difference = joint_differences(reference, motion)
        if difference:
            raise InputError(f"joints differ from {args.clip}: {difference}", path)
    motions = {label: reference, **{name: motion for name, (_, motion) in others.items()}}
    out = render_clips(motions, args.out, fps=args.fps, layout=args.layout, progress=not args.quiet)
    print(out)
    return 0


def _demo(args: argparse.Namespace) -> int:
    from .demo import format_report, run_demo

    print(format_report(run_demo(args.out, args.model, video=not args.no_video, progress=not args.quiet, procedural_clip=args.procedural)))
    return 0


def build_parser() -> argparse.ArgumentParser:
    from . import __version__

    parser = _Parser(prog="rootmotion", description=__doc__.splitlines()[0])
    parser.add_argument("--version", action="version", version=f"rootmotion {__version__}")
    commands = parser.add_subparsers(dest="command", required=True, metavar="COMMAND")

    demo = commands.add_parser("demo", help="the main job end to end on a bundled real capture (a CMU walk)")
    demo.add_argument("--out", default="rootmotion-demo", help="folder for the BVH files, plot, video and metrics")
    demo.add_argument("--model", default="default", help="a shipped model (default, open), or a checkpoint / run folder")
    demo.add_argument("--no-video", action="store_true", help="skip the video")
    demo.add_argument("--procedural", action="store_true", help="a procedural walk that turns into a run instead of the capture")
    demo.add_argument("--quiet", action="store_true", help="no progress bar")
    demo.set_defaults(run=_demo)

    inspect = commands.add_parser("inspect", help="summarise motion files (frames, fps, root, height, distance)")
    inspect.add_argument("files", nargs="+", metavar="FILE", help=".bvh, .bvh.gz, .amc, .amc.gz (its .asf found beside it), AMASS .npz, or .fbx, .glb, .gltf (through Blender)")
    inspect.add_argument("--json", action="store_true", help="print JSON for machines")
    inspect.add_argument("--units", type=_units, metavar=UNITS_METAVAR,
                         help="the files' length unit (default: told from the skeleton's leg length); lengths are shown in cm")
    inspect.add_argument("--asf", metavar="FILE", help="the ASF skeleton of AMC files (default: found beside each)")
    _add_verbose_argument(inspect)
    inspect.set_defaults(run=_inspect)

    generate = commands.add_parser("generate", help="write a procedural walk or run with a known root")
    generate.add_argument("kind", choices=["walk", "run", "demo", "set"],
                          help="demo: a walk that turns into a run; set: a folder of varied walks and runs to train on")
    generate.add_argument("-o", "--out", required=True, help=".bvh or .bvh.gz (set: a folder)")
    generate.add_argument("--seconds", type=_Ranged(float, 0, 3600, "s", above=True), help="length (walk 4 s, run 3 s, set 8 s each by default; not for demo)")
    generate.add_argument("--clips", type=_Ranged(int, 1, 100_000), default=200, help="set: how many clips (default 200)")
    generate.add_argument("--seed", type=_SEED, default=0, help="set: random seed (default 0)")
    generate.add_argument("--fps", type=_FPS, default=60.0, help="frame rate (default 60)")
    generate.add_argument("--kinds", type=_kinds, metavar="K[,K...]",
                          help="set: the kinds of clip drawn, repeats weighting them (walk, run, walk-run, walk-back; "
                               "default walk,walk,walk,run,run,walk-run)")
    generate.add_argument("--foot-roll", action="store_true",
                          help="set: planted feet roll about the heel after touchdown and about the toes before toe-off (default: flat)")
    generate.set_defaults(run=_generate)

    estimate = commands.add_parser("estimate", help="put an estimated root trajectory under motion files")
    estimate.add_argument("inputs", nargs="+", metavar="INPUT", help=".bvh, .bvh.gz, .amc, .amc.gz, AMASS .npz, .fbx, .glb, .gltf (through Blender), or folders of them")
    estimate.add_argument("-o", "--out", help="output file (one input) or folder; default NAME-root.EXT beside each input")
    estimate.add_argument("--model", default="default",
                          help="default (non-commercial use only), open (commercial use allowed: see its card), "
                               "or a checkpoint or run folder from rootmotion train")
    _add_estimate_options(estimate)
    estimate.add_argument("--keep-height", action="store_true", help="keep the clip's own root height; estimate the path only")
    estimate.add_argument("--origin", action="store_true", help="start the path above the origin instead of where the clip starts")
    estimate.add_argument("--fps", type=_FPS, help="the clips' true frame rate, where a header lies (the files keep their own)")
    estimate.add_argument("--units", type=_units, metavar=UNITS_METAVAR,
                          help="the files' length unit (default: told from the skeleton's leg length; results are written in it)")
    estimate.add_argument("--jobs", type=_Ranged(int, 1, 1024), metavar="N",
                          help="files estimated at once, in worker processes (default: the cores; 1: in this process); "
                          "never more than the cores or the files")
    estimate.add_argument("--root-bone", type=_bone_name, metavar="NAME", help="put the travel on a root bone on the ground for game engines (the hips' "
                          "parent if it is so named, else a new top joint), the hips relative to it")
    estimate.add_argument("--keep-sway", action="store_true", help="with --root-bone: the hips' whole ground position on the bone, "
                          "the gait's side-to-side sway included (default: their path smoothed, as engines extract root motion)")
    estimate.add_argument("--overwrite", action="store_true", help="allow an output to replace its input (the original root is lost)")
    estimate.add_argument("--npz", action="store_true", help="also write the root positions (.root.npz beside each output)")
    estimate.add_argument("--csv", action="store_true", help="also write the root positions (.root.csv beside each output)")
    estimate.add_argument("--joint-map", metavar="FILE", help="JSON or TOML map of body parts to the clip's joint names, for a rig "
                          "not matched by itself (keys: hips, neck, head, left_thigh, left_shin, left_foot, left_toe, left_clavicle, ...)")
    estimate.add_argument("--asf", metavar="FILE", help="the ASF skeleton of AMC files (default: found beside each)")
    estimate.add_argument("--strict", action="store_true", help="refuse an estimate whose body cannot be (under the floor, floating, "
                          "sliding as on a treadmill, left and right crossed: warnings otherwise), nothing written, exit 2")
    _add_action_argument(estimate)
    estimate.add_argument("--quiet", action="store_true", help="no progress bar (shown on a terminal for several files)")
    _add_verbose_argument(estimate)
    estimate.set_defaults(run=_estimate)

    train = commands.add_parser("train", help="train a model (paper defaults; resumable; torchrun for DDP)")
    train.add_argument("--config", metavar="FILE", help="settings from a .json or .toml file; flags override it")
    _add_data_argument(train)
    _add_train_settings(train)
    train.add_argument("--model-option", action="append", metavar="KEY=VALUE", help="a model constructor option, e.g. heads=4")
    train.add_argument("--resume", action="store_true", help="continue the run in --out from its checkpoint")
    train.add_argument("--quiet", action="store_true", help="no progress bar")
    train.set_defaults(run=_train)

    evaluate = commands.add_parser("evaluate", help="metrics of a trained model or a baseline on held-out data")
    evaluate.add_argument("model", metavar="RUN_OR_CHECKPOINT", help="a run folder, a checkpoint.pt, a shipped model (default, open), or a baseline: static, kinematic")
    _add_data_argument(evaluate)
    evaluate.add_argument("--split", default="test", choices=["train", "val", "test"], help="split to evaluate on (default test)")
    evaluate.add_argument("--stride", type=_Ranged(int, 1, 100_000), default=16, help="frames between windows (default 16)")
    evaluate.add_argument("--window", type=_Ranged(int, 2, 100_000), default=256, help="window length for the baselines (default 256)")
    evaluate.add_argument("--fps", type=_FPS, default=60.0, help="frame rate for the baselines (default 60)")
    evaluate.add_argument("--batch-size", type=_Ranged(int, 1, 65536), default=64, help="windows per network call (default 64)")
    evaluate.add_argument("--device", default="cpu")
    evaluate.add_argument("--whole-clips", action="store_true",
                          help="estimate each clip whole as `estimate` does (stitched, feet planted, smoothed), then score its windows")
    _add_estimate_options(evaluate, "with --whole-clips: ")
    evaluate.add_argument("--json", action="store_true", help="print JSON for machines")
    evaluate.add_argument("--quiet", action="store_true", help="no progress bar")
    evaluate.set_defaults(run=_evaluate)

    reproduce = commands.add_parser("reproduce", help="train the paper's three models, evaluate with baselines, write Table 1")
    budget = reproduce.add_mutually_exclusive_group()
    budget.add_argument("--epochs", type=_Ranged(float, 0, 1e6, above=True), help="epochs per model (default 300, the paper's)")
    budget.add_argument("--minutes", type=_Ranged(float, 0, 1e7, above=True), help="training minutes per model")
    reproduce.add_argument("--out", default="reports", help="report folder (default reports/)")
    _add_data_argument(reproduce)
    reproduce.add_argument("--models", nargs="+", default=["attention", "gru", "cnn"], help="models to train")
    reproduce.add_argument("--threads", type=_THREADS, help="CPU threads for torch")
    reproduce.add_argument("--quiet", action="store_true", help="no progress bars")
    reproduce.set_defaults(run=_reproduce)

    blend = commands.add_parser("fit-blend", help="fit a trained model's learned fusion of the stance foot's steps with its network's (ours)")
    _add_fit_arguments(blend, "its fusion", clips=500, seed=1, data_note="; each set counts alike")
    blend.add_argument("--kernel", type=_Ranged(int, 1, 1001, odd=True), default=15, metavar="STEPS",
                       help="steps each step's share is read from, odd (default 15, a quarter second at 60 fps; 1: each step alone)")
    blend.add_argument("--network-error", type=_Ranged(float, 0.0, 100.0), default=0.0, metavar="LEGS_PER_S",
                       help="fit on the network's paths given a made-up drift up to this large, as on capture it never saw (default 0: none)")
    blend.add_argument("--unfamiliar", action="store_true",
                       help="fit the fusion that estimate --unfamiliar uses, on the contacts from the feet alone (rootmotion fit-contacts first)")
    blend.set_defaults(run=_fit_blend)
    feet = commands.add_parser("fit-contacts", help="fit a trained model's contacts read from the feet alone, for estimate --unfamiliar (ours); then fit-blend --unfamiliar")
    _add_fit_arguments(feet, "them", clips=300, seed=0)
    feet.add_argument("--epochs", type=_Ranged(int, 1, 10_000), default=10, metavar="N", help="passes over the clips (default 10)")
    feet.set_defaults(run=_fit_contacts)
    travel = commands.add_parser("fit-travel", help="fit a trained model's travel calibration on validation capture (ours): "
                                 "its network's steps scaled by its own speed where they meet the stance foot's")
    travel.add_argument("model", metavar="RUN_OR_CHECKPOINT", help="a model with contact outputs and its fusion (fit-blend first)")
    travel.add_argument("--data", nargs="+", required=True, metavar="SPEC",
                        help="sets to fit on, each counting alike: capture unlike the network's training, and some like it")
    travel.add_argument("--split", default="val", help="their split (default val)")
    travel.add_argument("--out", metavar="CHECKPOINT", help="where to write the model with it (default: over the input)")
    travel.set_defaults(run=_fit_travel)
    report = commands.add_parser("generalisation", help="a model on every validation set (Bandai-Namco, HDM05, CMU) against the stance-foot solver")
    report.add_argument("model", nargs="?", default="default", metavar="RUN_OR_CHECKPOINT", help="a run, checkpoint or shipped model (default, open)")
    report.add_argument("--compare", nargs="+", metavar="LABEL=CHECKPOINT", help="other models in the same tables")
    report.add_argument("--out", default="reports/generalisation.md", help="the report (default reports/generalisation.md)")
    report.add_argument("--sets", nargs="+", metavar="DATA", choices=("bandai-namco", "hdm05", "cmu", "cmu-dance-fight"),
                        help="only the sets of these data (default: every set; bandai-namco is its val and test splits)")
    report.add_argument("--quiet", action="store_true", help="no progress bars")
    report.set_defaults(run=_generalisation)

    in_place = commands.add_parser("in-place", help="remove the travel on the ground (a root bone's, else the root's): the hips stay "
                                   "above where they start, facing and heights kept; the inverse of estimate --root-bone")
    in_place.add_argument("inputs", nargs="+", metavar="INPUT", help="motion files or folders of them")
    in_place.add_argument("-o", "--out", help="output file (one input) or folder; default NAME-inplace.EXT beside each input")
    in_place.add_argument("--root-bone", metavar="NAME", help="the root bone that carries the travel (default: the root's own)")
    in_place.add_argument("--overwrite", action="store_true", help="allow an output to replace its input")
    in_place.add_argument("--asf", metavar="FILE", help="the ASF skeleton of AMC files (default: found beside each)")
    _add_action_argument(in_place)
    in_place.add_argument("--quiet", action="store_true", help="no progress bar (shown on a terminal for several files)")
    _add_verbose_argument(in_place)
    in_place.set_defaults(run=_in_place)
    plot = commands.add_parser("plot", help="picture of the root path and height of a clip against others (where they drift, where feet slide)")
    plot.add_argument("clip", metavar="CLIP", help="the reference (ground truth or the input): .bvh, .bvh.gz, .amc, .amc.gz or .npz")
    plot.add_argument("--compare", nargs="+", metavar="OTHER", help="clips to draw against it, e.g. estimates")
    plot.add_argument("-o", "--out", required=True, help="image file: .png, .pdf, .svg, ...")
    plot.add_argument("--title", help="title above the panels")
    plot.add_argument("--units", type=_units, metavar=UNITS_METAVAR, help="the files' length unit (default: told from each skeleton); drawn in cm")
    plot.add_argument("--asf", metavar="FILE", help="the ASF skeleton of AMC files (default: found beside each)")
    plot.set_defaults(run=_plot)

    render = commands.add_parser("render", help="skeleton video of a clip and others on a floor, in a following camera")
    render.add_argument("clip", metavar="CLIP", help="the reference (ground truth or the input): .bvh, .bvh.gz, .amc, .amc.gz or .npz")
    render.add_argument("--compare", nargs="+", metavar="OTHER", help="clips on the same skeleton to draw with it, e.g. estimates")
    render.add_argument("-o", "--out", required=True, help="video file: .mp4 or .gif")
    render.add_argument("--layout", choices=["overlay", "side"], default="overlay", help="one scene (default) or side by side")
    render.add_argument("--fps", type=_Ranged(float, 1, 120, "frames per second"), help="video frame rate (default: the clip's, at most 30)")
    render.add_argument("--quiet", action="store_true", help="no progress bar")
    render.add_argument("--units", type=_units, metavar=UNITS_METAVAR, help="the files' length unit (default: told from each skeleton); drawn in cm")
    render.add_argument("--asf", metavar="FILE", help="the ASF skeleton of AMC files (default: found beside each)")
    render.set_defaults(run=_render)
    _show_ranges(parser)
    return parser


def _add_verbose_argument(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("--verbose", action="store_true", help="FBX and glTF: show Blender's own output (its importers' messages)")


def _add_action_argument(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("--action", metavar="NAME|all", help="FBX and glTF: the action (take) to process, by the name inspect "
                        "lists, or all of them, each in the same output file (default: the file's first; said when there are several)")


def _add_fit_arguments(parser: argparse.ArgumentParser, part: str, clips: int, seed: int, data_note: str = "") -> None:
    """What the commands that fit a part of a trained model after its network take alike."""
    parser.add_argument("model", metavar="RUN_OR_CHECKPOINT", help="a model with contact outputs (train --contact-weight)")
    parser.add_argument("--data", nargs="+", metavar="SPEC", help="its training data (default bandai-namco)" + data_note)
    parser.add_argument("--clips-per-set", type=_Ranged(int, 1, 1_000_000), default=clips, metavar="N",
                        help=f"clips of each set's train split, evenly spread (default {clips})")
    parser.add_argument("--seed", type=_SEED, default=seed, help=f"random seed (default {seed})")
    parser.add_argument("--out", metavar="CHECKPOINT", help=f"where to write the model with {part} (default: over the input)")


def _add_estimate_options(parser: argparse.ArgumentParser, prefix: str = "") -> None:
    from .estimation.options import GROUNDS  # numpy alone: no torch to load

    parser.add_argument("--hop", type=_Ranged(int, 1, 100_000), help=prefix + "frames between window starts (default: half the window; larger is faster, and less accurate on dance and fights)")
    parser.add_argument("--smoothing", type=_smoothing, metavar="FRAMES|auto",
                        help=prefix + "sigma of the Gaussian over the trajectory, frames at the model's rate (default auto for a trained model: "
                        "the steps smoothed as much as the body's own jitter asks; 0: none)")
    parser.add_argument("--plant-feet", action=argparse.BooleanOptionalAction,
                        help=prefix + "hold the feet the estimate puts on the ground (default: on for a trained model)")
    parser.add_argument("--contact-planting", dest="contacts", action=argparse.BooleanOptionalAction,
                        help=prefix + "fuse with the stance foot where the network's contact outputs say it is down (default on for a model with "
                        "contact outputs; --no-contact-planting plants the feet the estimate shows low and slow)")
    parser.add_argument("--ground", choices=GROUNDS, default="flat",
                        help=prefix + "where the planted feet stand: flat (default: on the floor the model's training data stood on), "
                        "network (at the level the network puts them: stairs and slopes, but also its errors of level) "
                        "or stance (the stance foot held in 3D: a foot on a step keeps its height)")
    parser.add_argument("--fallback", action="store_true",
                        help=prefix + "take the stance foot's step where the learned fusion is unsure (its members disagree, or the stance "
                        "point pivots still under the root): off by default, it costs MSE on every validation set")
    parser.add_argument("--unfamiliar", action=argparse.BooleanOptionalAction, default=None,
                        help=prefix + "for dance, fights and stunts unlike the model's training, from another studio: contacts read "
                        "from the feet alone and a fusion that leans on the stance foot (default: for each clip whose feet show "
                        "contacts the network misses; --no-unfamiliar: never; reports/generalisation.md)")
    parser.add_argument("--flight", action=argparse.BooleanOptionalAction, default=True,
                        help=prefix + "where no foot is down and the network's heights fall, the root on the parabola under g at constant "
                        "horizontal speed (default on; --no-flight: the fused path as it is)")
    parser.add_argument("--precision", default="auto", metavar="auto|float32|bfloat16",
                        help=prefix + "the network's arithmetic (default auto: bfloat16 where the CPU has it natively, else float32)")
    parser.add_argument("--floor", type=_Ranged(float, -100, 100, "cm"), metavar="CM",
                        help=prefix + "the height at which the rig's lowest foot joint stands, e.g. 0 if its toes touch the ground "
                        "(default: the model's own rig's, ankles about 12 cm and toes 4 cm up)")


def _estimate_options(args: argparse.Namespace):
    from .estimation.options import EstimateOptions

    return EstimateOptions(hop=args.hop, smoothing=args.smoothing, precision=args.precision, plant=args.plant_feet, contacts=args.contacts,
                           ground=args.ground, floor=args.floor, fallback=args.fallback, flight=args.flight,
                           unfamiliar=args.unfamiliar)


def _terminate(signum, frame) -> None:
    raise KeyboardInterrupt  # so that a kill unwinds like Ctrl-C and no partial file is left


def _show_warning(message, category, filename, lineno, file=None, line=None, _default=None) -> None:
    from .errors import InputWarning

    if issubclass(category, InputWarning):
        print(f"warning: {message}", file=sys.stderr)  # one line, like an error
    else:
        _default(message, category, filename, lineno, file, line)


def _silence_stdout() -> None:
    import os

    try:
        os.dup2(os.open(os.devnull, os.O_WRONLY), sys.stdout.fileno())
    except (OSError, ValueError):
        pass


def main(argv: Sequence[str] | None = None) -> int:
    import functools
    import warnings

    try:
        args = build_parser().parse_args(argv)
    except SystemExit as stop:  # --help, or an option refused in one line (exit code 2): returned like every other outcome
        return stop.code if isinstance(stop.code, int) else EXIT_BAD_INPUT
    # the handlers this call changes, given back when it returns (main may run in a caller's process)
    handlers = {number: signal.getsignal(number) for number in (signal.SIGINT, signal.SIGTERM)} if threading_is_main() else {}
    if handlers:
        signal.signal(signal.SIGTERM, _terminate)
    if not isinstance(warnings.showwarning, functools.partial):
        warnings.showwarning = functools.partial(_show_warning, _default=warnings.showwarning)
    if getattr(args, "verbose", False):
        from .formats import blender

        blender.VERBOSE = True
    run: Callable[[argparse.Namespace], int] = args.run
    try:
        return run(args)
    except RootmotionError as error:
        print(error, file=sys.stderr)
        return EXIT_BAD_INPUT
    except KeyboardInterrupt:
        if handlers:  # a second Ctrl-C while saying so would be a traceback
            signal.signal(signal.SIGINT, signal.SIG_IGN)
            signal.signal(signal.SIGTERM, signal.SIG_IGN)
        print("interrupted", file=sys.stderr)
        return 130
    except BrokenPipeError:  # the reader of stdout went away (| head): say so, and nothing more at exit
        _silence_stdout()
        print("<stdout>: broken pipe (the program reading the output stopped)", file=sys.stderr)
        return EXIT_BAD_INPUT
    except OSError as error:  # a folder that cannot be made, a file that cannot be listed: one line too
        from .errors import os_problem

        print(os_problem(error), file=sys.stderr)
        return EXIT_BAD_INPUT
    except ModuleNotFoundError as error:
        extra = _EXTRAS.get((error.name or "").split(".")[0])
        if extra is None:
            raise
        print(f"rootmotion {args.command} needs {error.name}, which comes with the {extra} extra: "
              f"pip install 'rootmotion[{extra}]'", file=sys.stderr)
        return EXIT_BAD_INPUT
    finally:
        for number, handler in handlers.items():
            signal.signal(number, handler)


if __name__ == "__main__":
    sys.exit(main())
