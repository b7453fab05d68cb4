"""Every package lists its public API, and every listed name resolves."""

import importlib
import subprocess
import sys
from pathlib import Path

import pytest


@pytest.mark.parametrize("package", ["gaits", "planner", "firmware_export"])
def test_every_public_name_resolves(package):
    module = importlib.import_module(package)
    assert module.__all__ and len(set(module.__all__)) == len(module.__all__)
    for name in module.__all__:
        assert getattr(module, name) is not None, name
    assert sorted(dir(module)) == sorted(module.__all__)
    with pytest.raises(AttributeError):
        module.no_such_name  # noqa: B018
    # A public name must not be a submodule's name: importing the submodule would
    # replace it on the package.
    submodules = {p.stem for p in Path(module.__file__).parent.glob("*.py")}
    assert not set(module.__all__) & submodules


def test_importing_the_packages_loads_no_backend():
    code = ("import sys, gaits, planner, firmware_export; "
            "print(sorted(m for m in ('toppra', 'casadi', 'mujoco', 'matplotlib') "
            "if m in sys.modules))")
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True,
                         check=True)
    assert out.stdout.strip() == "[]"
