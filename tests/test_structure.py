import subprocess
import sys


def test_the_core_and_the_formats_import_without_torch():
    """motion, units, errors, every format and the kinematics core are numpy alone: a reader
    or a converter built on them need not install or import torch."""
    script = """
import importlib, pkgutil, sys
sys.modules["torch"] = None  # any import of torch fails
import rootmotion.formats, rootmotion.kinematics
names = ["rootmotion.motion", "rootmotion.units", "rootmotion.errors", "rootmotion.estimation.rootbone",
         "rootmotion.estimation.options"]
for package in (rootmotion.formats, rootmotion.kinematics):
    names += [f"{package.__name__}.{module.name}" for module in pkgutil.iter_modules(package.__path__)]
for name in names:
    importlib.import_module(name)
print(len(names))
"""
    done = subprocess.run([sys.executable, "-c", script], capture_output=True, text=True, timeout=120)
    assert done.returncode == 0, done.stderr[-800:]
    assert int(done.stdout) >= 10


def _package_imports() -> dict[str, set[str]]:
    """Each module of the package (a package by its own name, for its ``__init__``) and the
    modules of the package it imports, read from the source with ``ast``: every import
    statement, function-level ones included, resolved to the module it names (a name taken
    from a package is its submodule where one exists). Importing ``a.b`` also runs ``a``'s
    ``__init__``; that implicit edge is left out, as import linters leave it out, since
    every module would otherwise reach the package's front door."""
    import ast
    import pathlib

    import rootmotion

    root = pathlib.Path(rootmotion.__file__).parent
    modules = {}
    for path in root.rglob("*.py"):
        parts = ("rootmotion", *path.relative_to(root).with_suffix("").parts)
        is_package = parts[-1] == "__init__"
        modules[".".join(parts[:-1] if is_package else parts)] = (path, is_package)
    graph = {}
    for name, (path, is_package) in modules.items():
        here = name.split(".") if is_package else name.split(".")[:-1]
        targets = set()
        for node in ast.walk(ast.parse(path.read_text(encoding="utf-8"))):
            if isinstance(node, ast.Import):
                targets.update(alias.name for alias in node.names)
            elif isinstance(node, ast.ImportFrom):
                base = ".".join(here[: len(here) - node.level + 1] + ([node.module] if node.module else [])) if node.level else node.module
                for alias in node.names:
                    targets.add(f"{base}.{alias.name}" if f"{base}.{alias.name}" in modules else base)
        graph[name] = {target for target in targets if target in modules and target != name}
    return graph


def test_the_package_s_modules_import_one_another_without_a_cycle():
    """Dependencies run one way (files and suffixes -> errors, motion -> formats ->
    features -> models -> estimation -> training and evaluation -> cli): a module can be read,
    tested and replaced knowing only what it imports."""
    import graphlib

    graph = _package_imports()
    assert len(graph) > 60 and graph["rootmotion.formats.bvh"], "the graph lost its modules or their imports"
    try:
        order = list(graphlib.TopologicalSorter(graph).static_order())
    except graphlib.CycleError as error:
        raise AssertionError(f"an import cycle: {' -> '.join(error.args[1])}") from None
    assert set(order) == set(graph)


def test_errors_motion_and_the_shipped_models_import_no_file_format():
    """The leaves everything needs: errors and the core type know no file format (file
    suffixes and atomic writes are their own modules), and the shipped models' index needs
    only errors. ``pretrained.ship`` is a script (``python -m``) that nothing imports."""
    graph = _package_imports()
    assert graph["rootmotion.errors"] <= {"rootmotion.suffixes"}
    assert graph["rootmotion.suffixes"] == set()
    assert graph["rootmotion.files"] <= {"rootmotion.errors", "rootmotion.suffixes"}
    assert not any(name.startswith("rootmotion.formats") for name in graph["rootmotion.motion"])
    assert graph["rootmotion.pretrained"] <= {"rootmotion.errors"}
    assert not [name for name, imported in graph.items() if "rootmotion.pretrained.ship" in imported]


def test_each_training_setting_is_defined_once_and_the_train_command_is_built_from_it():
    """help, type, range, default and whether a resumed run must keep it live on the
    TrainConfig field; the train command's flags and the resume check read them there."""
    import argparse
    import dataclasses

    from rootmotion.cli import build_parser
    from rootmotion.training import TrainConfig, loop
    from rootmotion.training.config import FIXED_ON_RESUME

    commands = next(a for a in build_parser()._actions if isinstance(a, argparse._SubParsersAction))
    flags = {action.dest: action for action in commands.choices["train"]._actions}
    for field in dataclasses.fields(TrainConfig):
        if field.metadata["flag"]:
            action = flags[field.name]
            assert action.option_strings == ["--" + field.name.replace("_", "-")] and action.default is None
            assert action.help.startswith(field.metadata["help"]), field.name
    assert {"data", "model_option"} <= set(flags) and "betas" not in flags and "checkpoint_minutes" not in flags
    assert loop._FIXED_ON_RESUME == FIXED_ON_RESUME and {"model", "window", "seed", "contact_weight"} <= set(FIXED_ON_RESUME)
    assert not {"epochs", "minutes", "device", "out"} & set(FIXED_ON_RESUME)  # the budget and the machine may change
