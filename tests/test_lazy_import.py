"""What planning imports: toppra's and scipy's import-time-only modules stay unloaded."""

import subprocess
import sys

import pytest

CHECK = """
import sys, types
import planner.timing.path_profile, planner.plan
import toppra.parametrizer as tp
from gaits.infra.lazy_import import _StandIn
loaded = [m for m in ("matplotlib", "matplotlib.pyplot", "numpy.f2py", "numpy.ma")
          if m in sys.modules]
left = [n for n, m in sys.modules.items() if isinstance(m, _StandIn)]
print(loaded, left, type(tp.plt).__name__)
import numpy.ma as ma
print(type(ma).__name__, int(ma.masked_array([1, 2], mask=[0, 1]).sum()))
fig = tp.plt.figure()          # toppra's stand-in imports the real pyplot on first use
import matplotlib.pyplot as plt
print(type(plt).__name__, plt.figure is tp.plt.figure, type(fig).__name__)
"""


@pytest.mark.slow
def test_planning_does_not_import_plotting_or_f2py_and_they_work_after():
    out = subprocess.run([sys.executable, "-c", CHECK], capture_output=True, text=True,
                         check=True, env={"MPLBACKEND": "Agg", "PATH": ""}).stdout.split("\n")
    assert out[0] == "[] [] _StandIn"       # nothing loaded, no stand-in left in sys.modules
    assert out[1] == "module 1"
    assert out[2] == "module True Figure"


def test_deferred_module_used_inside_the_block_is_the_real_one():
    from gaits.infra.lazy_import import deferred, is_deferred

    name = "json.tool"
    if name in sys.modules:
        pytest.skip("json.tool already imported in this process")
    with deferred(name):
        import json.tool as jt
        assert is_deferred(name)
        assert callable(jt.main)              # first use imports it for real
        assert not is_deferred(name) and type(sys.modules[name]).__name__ == "module"
