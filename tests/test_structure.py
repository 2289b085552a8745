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
