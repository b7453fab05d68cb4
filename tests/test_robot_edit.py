"""Writing calibrated values into a robot file: exactly one joint changes, in every valid
layout, written atomically beside the real file with its mode, owner and line ends; a file
changed since it was loaded is refused. Each result is read back as hexaplan reads it."""

from __future__ import annotations

import os
import stat

import pytest
from conftest import PAPER_ROBOT

from firmware_export.live.robot_edit import edit_joints, write_robot_file
from gaits.infra.errors import HexaplanError
from planner.model.robot import load_robot

BASE = PAPER_ROBOT.read_text()
LABELS = [j.label for j in load_robot(PAPER_ROBOT).joints]


def _values(path):
    robot = load_robot(path)
    return {j.label: (j.trim_us, j.direction) for j in robot.joints}


def _write(tmp_path, text, name="robot.yaml"):
    path = tmp_path / name
    path.write_bytes(text.encode())
    return path


def _apply(path, changes):
    loaded = path.read_bytes()
    new, notes = edit_joints(loaded.decode(), path, changes)
    write_robot_file(path, loaded, new)
    return notes


def _only(path, before, label, trim=None, direction=None):
    """Every joint as before but ``label``, which has the trim / direction given."""
    after = _values(path)
    for lab in LABELS:
        want = before[lab]
        if lab == label:
            want = (want[0] if trim is None else trim, want[1] if direction is None
                    else direction)
        assert after[lab] == want, (lab, after[lab], want)


MERGED = BASE.replace(
    "      coxa:  {min_deg: -45.0, max_deg: 45.0, channel: 0, direction: 1}",
    "      coxa: &cx {min_deg: -45.0, max_deg: 45.0, channel: 0, direction: 1, trim_us: 0.0}")
for ch in (3, 6, 9, 12, 15):
    MERGED = MERGED.replace(
        f"      coxa:  {{min_deg: -45.0, max_deg: 45.0, channel: {ch}, direction: 1}}",
        f"      coxa: {{<<: *cx, channel: {ch}}}")


def test_a_value_shared_through_a_merge_is_written_for_one_joint(tmp_path):
    assert MERGED.count("<<: *cx") == 5
    path = _write(tmp_path, MERGED)
    before = _values(path)
    notes = _apply(path, {("LM", "coxa"): {"trim_us": 3.0}})
    _only(path, before, "LM_coxa", trim=3.0)
    assert any("LM.joints.coxa.trim_us: was shared" in n for n in notes)


def test_the_anchor_other_joints_merge_is_refused_with_its_line(tmp_path):
    path = _write(tmp_path, MERGED)
    loaded = path.read_bytes()
    with pytest.raises(HexaplanError, match=r"legs\.LF\.joints\.coxa\.trim_us: its value at "
                                            r"line \d+, column \d+ is an anchor"):
        edit_joints(loaded.decode(), path, {("LF", "coxa"): {"trim_us": 3.0}})
    assert path.read_bytes() == loaded


def test_a_reversed_direction_shared_by_the_femurs_flips_one(tmp_path):
    text = BASE.replace("      femur: {min_deg: -55.0, max_deg: 55.0, channel: 10, direction: -1}",
                        "      femur: &rf {min_deg: -55.0, max_deg: 55.0, channel: 10, "
                        "direction: -1}")
    for ch in (13, 16):
        text = text.replace(f"      femur: {{min_deg: -55.0, max_deg: 55.0, channel: {ch}, "
                            "direction: -1}", f"      femur: {{<<: *rf, channel: {ch}}}")
    path = _write(tmp_path, text)
    before = _values(path)
    _apply(path, {("RM", "femur"): {"direction": 1}})
    _only(path, before, "RM_femur", direction=1)


@pytest.mark.parametrize("layout", ["quoted keys", "value on the next line", "no direction",
                                    "brace in a comment", "scalar alias", "block mapping"])
def test_every_valid_layout_is_edited_in_place(tmp_path, layout):
    line = "      femur: {min_deg: -55.0, max_deg: 55.0, channel: 1, direction: 1}"
    assert line in BASE
    text = {
        "quoted keys": BASE.replace(line, '      "femur": {"min_deg": -55.0, "max_deg": 55.0, '
                                    '"channel": 1, "direction": 1, "trim_us": 2.0}'),
        "value on the next line": BASE.replace(line, "      femur:\n        min_deg: -55.0\n"
                                               "        max_deg: 55.0\n        channel: 1\n"
                                               "        direction:\n          1\n"
                                               "        trim_us:\n          2.0"),
        "no direction": BASE.replace(line, "      femur: {min_deg: -55.0, max_deg: 55.0, "
                                     "channel: 1}"),
        "brace in a comment": BASE.replace(line, "      femur: {min_deg: -55.0, max_deg: 55.0,"
                                           "  # a } here\n              channel: 1, "
                                           "direction: 1}"),
        "scalar alias": BASE.replace(
            "      coxa:  {min_deg: -45.0, max_deg: 45.0, channel: 0, direction: 1}",
            "      coxa:  {min_deg: -45.0, max_deg: 45.0, channel: 0, direction: 1, "
            "trim_us: &t 2.0}").replace(
            line, "      femur: {min_deg: -55.0, max_deg: 55.0, channel: 1, direction: 1, "
                  "trim_us: *t}"),
        "block mapping": BASE.replace(line, "      femur:\n        min_deg: -55.0\n"
                                      "        max_deg: 55.0  # the femur's\n"
                                      "        channel: 1\n        direction: 1\n"),
    }[layout]
    path = _write(tmp_path, text)
    before = _values(path)
    _apply(path, {("LF", "femur"): {"trim_us": 7.5, "direction": -1}})
    _only(path, before, "LF_femur", trim=7.5, direction=-1)
    if layout == "scalar alias":     # the anchor no joint aliases now: edited, its name kept
        loaded = path.read_bytes()
        edited, _ = edit_joints(loaded.decode(), path, {("LF", "coxa"): {"trim_us": 1.0}})
        assert edited.count("&t") == 1


def test_a_link_is_followed_and_mode_owner_and_line_ends_kept(tmp_path):
    real_dir = tmp_path / "real"
    real_dir.mkdir()
    real = _write(real_dir, BASE.replace("\n", "\r\n"))
    os.chmod(real, 0o600)
    if os.geteuid() == 0:
        os.chown(real, 65534, 65534)
    link = tmp_path / "robot.yaml"
    link.symlink_to(real)
    other = tmp_path / "other.txt"
    other.write_text("a user's file\n")
    (real_dir / "robot.yaml.bak").symlink_to(other)            # a .bak that is a link
    before = _values(link)
    loaded = link.read_bytes()
    new, _ = edit_joints(loaded.decode(), link, {("RR", "tibia"): {"trim_us": -4.0}})
    backup = write_robot_file(link, loaded, new)
    assert link.is_symlink() and os.readlink(link) == str(real)
    _only(link, before, "RR_tibia", trim=-4.0)
    data = real.read_bytes()
    assert data.count(b"\n") == data.count(b"\r\n")             # every line end CRLF
    st = os.stat(real)
    assert stat.S_IMODE(st.st_mode) == 0o600
    if os.geteuid() == 0:
        assert (st.st_uid, st.st_gid) == (65534, 65534)
    assert backup == real_dir / "robot.yaml.bak" and not backup.is_symlink()
    assert backup.read_bytes() == loaded and other.read_text() == "a user's file\n"
    assert not [p for p in real_dir.iterdir() if p.name.endswith(".hexaplan")]


@pytest.mark.parametrize("case", ["edited", "deleted", "a fifo", "read-only", "grown"])
def test_a_file_changed_since_it_was_loaded_is_refused(tmp_path, case):
    path = _write(tmp_path, BASE)
    loaded = path.read_bytes()
    new, _ = edit_joints(loaded.decode(), path, {("LF", "coxa"): {"trim_us": 1.0}})
    if case == "edited":
        path.write_text(BASE.replace("body_mass_kg: 1.2", "body_mass_kg: 1.3"))
    elif case == "deleted":
        path.unlink()
    elif case == "a fifo":
        path.unlink()
        os.mkfifo(path)
    elif case == "read-only":
        os.chmod(path, 0o444)
    else:
        with open(path, "ab") as f:
            f.truncate(3 << 20)
    snapshot = path.read_bytes() if case in ("edited", "read-only") else None
    with pytest.raises(HexaplanError) as err:
        write_robot_file(path, loaded, new)
    assert "nothing written" in str(err.value) and "\n" not in str(err.value)
    if snapshot is not None:
        assert path.read_bytes() == snapshot
    assert not (tmp_path / "robot.yaml.bak").exists()


def test_a_trim_past_the_plausible_is_warned(tmp_path):
    import numpy as np

    from firmware_export.live.calibrate import PLAUSIBLE_TRIM_US, Calibration
    from planner.ik.joint_path import standing_angles

    path = _write(tmp_path, BASE)
    robot = load_robot(path)
    cal = Calibration(robot, path, "ssc32", standing_angles(robot))
    said: list[str] = []
    for _ in range(int(PLAUSIBLE_TRIM_US // 10)):
        cal.key("]", lambda _b: None, said.append)
    assert not [s for s in said if s.startswith("warning")]
    cal.key("+", lambda _b: None, said.append)
    assert [s for s in said if s.startswith("warning: a trim past ±100 µs")]
    assert np.isclose(cal.trims[0], PLAUSIBLE_TRIM_US + 1)
