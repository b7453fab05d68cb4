"""The README's scripting example runs as written (public names only) and does what it says."""

import re
import subprocess
import sys

import pytest
from conftest import ROOT


@pytest.mark.slow
def test_readme_scripting_example_runs(tmp_path):
    text = (ROOT / "README.md").read_text()
    section = text.split("## Scripting", 1)[1]
    code = re.search(r"```python\n(.*?)```", section, re.S).group(1)
    for line in code.splitlines():
        m = re.match(r"from (\w+)(\.\w+)? import", line)
        if m:
            assert m.group(2) is None, f"not a package's public API: {line}"
    code = code.replace('"examples/', f'"{ROOT}/examples/').replace(
        '"out/scripted"', repr(str(tmp_path / "scripted")))
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True,
                         cwd=tmp_path, timeout=300)
    assert out.returncode == 0, out.stderr
    lines = out.stdout.split("\n")
    cycle_s, shape = lines[0].split(" ", 1)
    assert 0.5 < float(cycle_s) < 1.5 and shape.endswith(", 18)")
    assert lines[1] == "True"
    assert (tmp_path / "scripted" / "frames.bin").is_file()
    assert (tmp_path / "scripted" / "tripod.ssc32.txt").is_file()
