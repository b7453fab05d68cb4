"""Generated C and assembler compile for any accepted names and paths; names that would
collide in C are refused where they are written."""

from __future__ import annotations

import os
import re
import subprocess

import pytest
from conftest import EXAMPLES, need

from firmware_export.cli.main import main

ROBOTS = EXAMPLES / "robots"
#: Folder names a user may have; each is a legal path on Linux.
HOSTILE_FOLDERS = ["we*", "a*/b", "end */ here", "line\nbreak", "tri??/graph", "back\\slash",
                   "Šapurov ünïcode", "semi;colon", "/* open"]


def _tripod_in(folder):
    folder.mkdir(parents=True)
    spec = folder / "tripod.yaml"
    spec.write_text((EXAMPLES / "gaits" / "tripod.yaml").read_text()
                    .replace("../robots/", str(ROBOTS) + "/"))
    return spec


@pytest.mark.parametrize("name", HOSTILE_FOLDERS)
def test_a_hostile_spec_path_still_compiles(tmp_path, name):
    gcc = need("gcc")
    gpasm = need("gpasm")
    parts = [p for p in name.split("/") if p]
    spec = _tripod_in(tmp_path.joinpath(*parts))
    out = tmp_path / "out"
    assert main(["export", str(spec), "-o", str(out), "--target", "pic18", "--target",
                 "arduino", "--target", "pic18-player"]) == 0
    for header in ("tripod.h", "tripod_arduino.h"):
        text = (out / header).read_text()
        first = text.splitlines()[0]
        assert first.startswith("/*") and "*/" not in first[2:] and "\n" not in first
        c = tmp_path / f"use_{header}.c"
        c.write_text(f'#include "{out / header}"\nint main(void) {{ return 0; }}\n')
        r = subprocess.run([gcc, "-std=c99", "-Wall", "-Wextra", "-Werror", "-Wno-unused",
                            "-c", str(c), "-o", str(tmp_path / "o.o")], capture_output=True,
                           text=True)
        assert r.returncode == 0, r.stderr
    asm = tmp_path / "inc.asm"
    asm.write_text(f'    list p=18f46k22\n    org 0\n    include "{out / "tripod.inc"}"\n'
                   "    end\n")
    r = subprocess.run([gpasm, "-q", str(asm), "-o", str(tmp_path / "inc.hex")],
                       capture_output=True, text=True, cwd=tmp_path)
    assert r.returncode == 0, (r.stdout + r.stderr)[:2000]
    assert (out / "player.hex").is_file()   # the player assembled with the same comment


def _library(tmp_path, moves, pairs="all"):
    """A small library of tripod moves called ``moves``."""
    body = "".join(f"  {m}: {{body: {{stride: {{x_mm: {20.0 + 5 * k}}}}}}}\n"
                   for k, m in enumerate(moves))
    pairs_text = pairs if isinstance(pairs, str) else "[" + ", ".join(
        f"[{a}, {b}]" for a, b in pairs) + "]"
    lib = tmp_path / "lib.yaml"
    lib.write_text(f"name: clash\nrobot: {ROBOTS / 'paper-hexapod.yaml'}\n"
                   "defaults: {pattern: {type: tripod}, body: {height_mm: 90.0}, cycle: "
                   "{time_s: fastest}, swing: {step_height_mm: 30.0}}\n"
                   f"stand: {{}}\nmoves:\n{body}transitions: {{pairs: {pairs_text}}}\n")
    return lib


@pytest.mark.parametrize(("moves", "clash"), [
    (["walk-fast", "walkfast"], None),                  # different in C too: accepted
    (["walk-fast", "walk_fast"], "WALK_FAST"),
    (["Walk", "walk"], "WALK"),
    (["a.b", "a_b"], "A_B"),
    (["stand-up", "forward"], None),
])
def test_move_names_that_merge_in_c_are_refused_at_their_line(tmp_path, capsys, moves, clash):
    lib = _library(tmp_path, moves)
    capsys.readouterr()
    code = main(["validate", str(lib)])
    err = capsys.readouterr().err
    if clash is None:
        assert code == 0, err
        return
    assert code == 2 and f"(both would be {clash})" in err and len(err.splitlines()) == 1, err
    line = int(re.search(r"lib\.yaml:(\d+):", err).group(1))
    assert lib.read_text().splitlines()[line - 1].startswith(f"  {moves[1]}:")


def test_composite_segment_names_that_merge_in_c_are_refused(tmp_path, capsys):
    """Moves a and b_to_c, a_to_b and c: transitions a->b_to_c and a_to_b->c are one macro."""
    lib = _library(tmp_path, ["a", "b_to_c", "a_to_b", "c"], [("a", "b_to_c"), ("a_to_b", "c")])
    capsys.readouterr()
    code = main(["validate", str(lib)])
    err = capsys.readouterr().err
    assert code == 2 and "A_TO_B_TO_C" in err, err


def test_the_header_of_a_library_compiles_with_every_warning(tmp_path):
    gcc = need("gcc")
    out = tmp_path / "out"
    assert main(["export", str(EXAMPLES / "library" / "moves.yaml"), "-o", str(out)]) == 0
    c = tmp_path / "use.c"
    c.write_text(f'#include "{out / "moves.h"}"\nint main(void) {{ return moves_seg_next[0]; }}\n')
    r = subprocess.run([gcc, "-std=c99", "-Wall", "-Wextra", "-Werror", "-Wno-unused",
                        "-c", str(c), "-o", os.devnull], capture_output=True, text=True)
    assert r.returncode == 0, r.stderr
