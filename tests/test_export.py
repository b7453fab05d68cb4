import re
import shutil
import subprocess
from dataclasses import replace

import numpy as np
import pytest

from firmware_export.cli.main import main
from firmware_export.errors import FlashBudgetError, PulseRangeError
from firmware_export.export import build_export, export_walk
from firmware_export.readback import read_export
from firmware_export.rounding.quantise import quantise
from gaits.infra.output_folder import write_files
from planner.model.kinematics import fk_body
from planner.plan import plan_walk
from planner.walk import load_walk
from tests.conftest import EXAMPLES, need

TRIPOD = EXAMPLES / "gaits" / "tripod.yaml"
ALL = ("pic18", "pca9685", "arduino", "ssc32", "maestro")
STEP_DEG = 0.46875



@pytest.fixture(scope="module")
def tripod_plan():
    return plan_walk(load_walk(TRIPOD))


@pytest.fixture(scope="module")
def long_plan():
    """A tripod walk long enough (> 1820 frames) to split the C table in two arrays."""
    walk = load_walk(TRIPOD)
    from gaits.trajectory import foot_trajectory
    from planner.walk import Walk, geometry

    spec = replace(walk.spec, cycles=50)
    feet = foot_trajectory(geometry(spec, walk.robot), spec.samples_per_cycle)
    return plan_walk(Walk(spec, walk.robot, feet))


@pytest.fixture(scope="module")
def exported(tmp_path_factory, tripod_plan):
    out = tmp_path_factory.mktemp("export")
    export = export_walk(tripod_plan, ALL)  # limits rounding, re-planned as it needs
    write_files(out, export.files)
    return out, export


HOST_READER = r"""
#include <stdio.h>
#include <stdint.h>
#include "%(header)s"
static uint16_t crc16(uint16_t crc16_in, uint8_t byte) {
    int i;
    unsigned long crc = crc16_in ^ ((unsigned long)byte << 8);
    for (i = 0; i < 8; i++)
        crc = (crc & 0x8000ul) ? ((crc << 1) ^ 0x1021ul) : (crc << 1);
    return (uint16_t)(crc & 0xFFFFul);
}
int main(void) {
    unsigned long f;
    unsigned c;
    uint16_t crc = 0xFFFFu;
    FILE *out = fopen("readback.bin", "wb");
    if (!out) return 1;
    for (f = 0; f < %(up)s_FRAMES; f++)
        for (c = 0; c < %(up)s_CHANNELS; c++) {
            uint8_t b = %(up)s_STEP(f, c);
            fputc(b, out);
            crc = crc16(crc, b);
        }
    fclose(out);
    printf("%%04X %%04X %%lu %%lu %%u\n", (unsigned)crc, (unsigned)%(up)s_CHECKSUM,
           (unsigned long)%(up)s_LOOP_START, (unsigned long)%(up)s_LOOP_END,
           (unsigned)%(up)s_PARTS);
    return 0;
}
"""


def compile_and_run(tmp_path, header_path, name):
    gcc = need("gcc")
    up = f"HEXAPLAN_{name.upper()}"
    src = tmp_path / "reader.c"
    src.write_text(HOST_READER % {"header": header_path.name, "up": up})
    shutil.copy(header_path, tmp_path / header_path.name)
    exe = tmp_path / "reader"
    subprocess.run([gcc, "-std=c99", "-Wall", "-Wextra", "-Werror", "-pedantic", "-o", str(exe),
                    str(src)], check=True, cwd=tmp_path, capture_output=True, text=True)
    out = subprocess.run([str(exe)], check=True, cwd=tmp_path, capture_output=True, text=True)
    return out.stdout.split(), (tmp_path / "readback.bin").read_bytes()


def test_c_header_compiles_and_reads_back(tmp_path, exported):
    out, export = exported
    fields, data = compile_and_run(tmp_path, out / "tripod.h", "tripod")
    assert data == (out / "frames.bin").read_bytes() == export.table.data
    crc, declared, loop_start, loop_end, parts = fields
    assert crc == declared == export.manifest["checksum"]["value"][2:]
    assert (int(loop_start), int(loop_end)) == (export.table.loop_start, export.table.loop_end)
    assert parts == "1"


def test_long_table_is_split_and_reads_back(tmp_path, long_plan):
    export = build_export(long_plan, ("pic18",), "nearest", allow_quantisation=True)
    assert export.table.frames > 32767 // 18
    write_files(tmp_path / "x", export.files)
    text = (tmp_path / "x" / "tripod.h").read_text()
    sizes = [int(a) * int(b) for a, b in re.findall(r"_frames_\d+\[(\d+)\]\[(\d+)\]", text)]
    assert len(sizes) == 2 and max(sizes) <= 32767
    fields, data = compile_and_run(tmp_path, tmp_path / "x" / "tripod.h", "tripod")
    assert data == export.table.data
    assert fields[0] == fields[1] and fields[4] == "2"


GPSIM_PROGRAM = """\
    list p=18f46k22
    #include <p18f46k22.inc>
    udata_acs
s1_l    res 1
s1_h    res 1
s1_u    res 1
s2_l    res 1
s2_h    res 1
s2_u    res 1
cnt_l   res 1
cnt_h   res 1
finished res 1
reset_vec code 0x0000
    goto start
main code
start:
    clrf finished
    clrf s1_l
    clrf s1_h
    clrf s1_u
    clrf s2_l
    clrf s2_h
    clrf s2_u
    movlw upper({label})
    movwf TBLPTRU
    movlw high({label})
    movwf TBLPTRH
    movlw low({label})
    movwf TBLPTRL
    movlw low({up}_BYTES)
    movwf cnt_l
    movlw high({up}_BYTES)
    movwf cnt_h
loop:
    ; s1 += byte; s2 += s1 (24-bit): Fletcher-style, so order and position count
    tblrd*+
    movf TABLAT, W
    addwf s1_l, F
    movlw 0
    addwfc s1_h, F
    addwfc s1_u, F
    movf s1_l, W
    addwf s2_l, F
    movf s1_h, W
    addwfc s2_h, F
    movf s1_u, W
    addwfc s2_u, F
    decf cnt_l, F
    movlw 0
    subwfb cnt_h, F
    movf cnt_l, W
    iorwf cnt_h, W
    bnz loop
    setf finished
forever:
    bra forever
table code
    #include "{include}"
    end
"""


def fletcher24(data: bytes) -> tuple[int, int]:
    """(sum of bytes, sum of the running sums), both mod 2**24, as the PIC program does."""
    s1 = s2 = 0
    for b in data:
        s1 = (s1 + b) % (1 << 24)
        s2 = (s2 + s1) % (1 << 24)
    return s1, s2


def test_fletcher_sum_sees_a_transposition():
    data = bytes(range(1, 40))
    swapped = data[:10] + data[11:12] + data[10:11] + data[12:]
    assert fletcher24(data)[0] == fletcher24(swapped)[0]
    assert fletcher24(data)[1] != fletcher24(swapped)[1]


def test_gpasm_include_assembles_and_reads_in_order_in_gpsim(tmp_path, exported):
    gpasm, gplink, gpsim = need("gpasm"), need("gplink"), need("gpsim")
    out, export = exported
    shutil.copy(out / "tripod.inc", tmp_path / "tripod.inc")
    (tmp_path / "sum.asm").write_text(GPSIM_PROGRAM.format(
        label="tripod_frames", up="TRIPOD", include="tripod.inc"))
    subprocess.run([gpasm, "-p", "18f46k22", "-c", "sum.asm", "-o", "sum.o"], check=True,
                   cwd=tmp_path, capture_output=True)
    subprocess.run([gplink, "-o", "sum.hex", "sum.o"], check=True, cwd=tmp_path,
                   capture_output=True)
    (tmp_path / "run.stc").write_text("break c 4000000\nrun\ndump\nquit\n")
    # gpsim has no 18F46K22; the 18F26K22 has the same memory map and runs the build.
    res = subprocess.run([gpsim, "-i", "-p", "p18f26k22", "sum.hex", "-c", "run.stc"],
                         cwd=tmp_path, capture_output=True, text=True, timeout=120)
    row = next(ln for ln in res.stdout.splitlines() if ln.startswith("0000:"))
    regs = [int(v, 16) for v in row.split()[1:10]]
    assert regs[8] == 0xFF, "the program did not finish"
    s1, s2 = fletcher24((out / "frames.bin").read_bytes())
    assert regs[0] | regs[1] << 8 | regs[2] << 16 == s1
    assert regs[3] | regs[4] << 8 | regs[5] << 16 == s2


@pytest.mark.parametrize(("rounding", "tolerance_steps"), [("nearest", 0.5), ("truncate", 1.0),
                                                          ("foot", 1.0), ("limits", 1.0)])
def test_round_trip_from_bin_and_manifest(tmp_path, tripod_plan, rounding, tolerance_steps):
    export = export_walk(tripod_plan, ("pic18",), rounding,
                         allow_quantisation=rounding != "limits")
    tripod_plan = export.plan
    write_files(tmp_path, export.files)
    decoded = read_export(tmp_path)
    assert decoded.checksum_ok
    robot = tripod_plan.walk.robot
    order = [robot.joints.index(next(j for j in robot.joints if j.label == lab))
             for lab in decoded.labels]
    planned = np.degrees(tripod_plan.frames.angles_rad[:, order])
    assert np.max(np.abs(decoded.angles_deg - planned)) <= tolerance_steps * STEP_DEG + 1e-9


def test_foot_rounding_never_worse_than_nearest(tripod_plan):
    near = quantise(tripod_plan.frames.angles_rad, tripod_plan.walk.robot, "nearest")
    foot = quantise(tripod_plan.frames.angles_rad, tripod_plan.walk.robot, "foot")
    trunc = quantise(tripod_plan.frames.angles_rad, tripod_plan.walk.robot, "truncate")
    for n, f, t in zip(near.errors, foot.errors, trunc.errors, strict=True):
        assert f.foot_worst_mm <= n.foot_worst_mm + 1e-12
        assert f.foot_mean_mm <= n.foot_mean_mm + 1e-12
        assert n.foot_worst_mm <= t.foot_worst_mm


def planned_pulses(export):
    """(n, 18) the plan's pulses [µs], manifest column order, by the servo calibration in
    the manifest (the test's own arithmetic)."""
    m = export.manifest
    robot = export.plan.walk.robot
    labels = [j.label for j in robot.joints]
    deg = np.degrees(export.plan.frames.angles_rad)
    cols = []
    for s in m["servo_order"]:
        a = deg[:, labels.index(f"{s['leg']}_{s['joint']}")]
        cols.append(s["center_us"] + s["trim_us"]
                    + s["direction"] * (a - s["zero_deg"]) / s["deg_per_us"])
    return np.column_stack(cols)


def header_rows(text):
    return np.array([[int(v) for v in row.split(",")]
                     for row in re.findall(r"\{([\d, ]+)\},  /\* \d+ \*/", text)])


# PCA9685 datasheet: PRE_SCALE = round(25 MHz / (4096 x 50 Hz)) - 1 = 121; one count
# lasts (121 + 1) / 25 MHz = 4.88 us.
PCA_COUNT_US = 122 / 25


def test_other_targets_round_to_their_own_grid(exported):
    out, export = exported
    planned = planned_pulses(export)
    n, w = planned.shape
    # PCA9685: OFF counts, each the floor or ceiling of the planned pulse in counts.
    counts = header_rows((out / "tripod_pca9685.h").read_text())
    assert counts.shape == (n, w)
    assert np.max(np.abs(counts * PCA_COUNT_US - planned)) < PCA_COUNT_US
    # Arduino: whole microseconds in PROGMEM.
    text = (out / "tripod_arduino.h").read_text()
    assert "PROGMEM" in text and "pgm_read_word" in text
    us = header_rows(text)
    assert np.max(np.abs(us - planned)) < 1.0
    # SSC-32: "#<ch>P<us>" per servo and "T20" per frame.
    stream = (out / "tripod.ssc32.txt").read_bytes().decode("ascii")
    assert stream.endswith("\r") and "\n" not in stream
    lines = stream.split("\r")[:-1]
    assert len(lines) == n and all(ln.endswith("T20") for ln in lines)
    ssc = np.array([[int(p) for _, p in re.findall(r"#(\d+)P(\d+)", ln)] for ln in lines])
    chans = [int(c) for c, _ in re.findall(r"#(\d+)P(\d+)", lines[0])]
    assert chans == list(export.table.channels)
    assert np.max(np.abs(ssc - planned)) < 1.0
    # Maestro: 0x9F count first (lo7 hi7)... in quarter-microseconds.
    q = maestro_quarters(out / "tripod.maestro.bin", export.table.channels)
    assert q.shape == (n, w)
    assert np.max(np.abs(q / 4.0 - planned)) < 0.25


def maestro_quarters(path, channels):
    raw = path.read_bytes()
    got: list[list[int]] = []
    i = 0
    while i < len(raw):
        assert raw[i] == 0x9F
        count, first = raw[i + 1], raw[i + 2]
        vals = [raw[i + 3 + 2 * k] | raw[i + 4 + 2 * k] << 7 for k in range(count)]
        if first == channels[0]:
            got.append([])
        got[-1].extend(vals)
        i += 3 + 2 * count
    return np.array(got)


def test_maestro_is_off_the_pic_grid_and_closer_than_the_pic(exported):
    out, export = exported
    robot = export.plan.walk.robot
    q = maestro_quarters(out / "tripod.maestro.bin", export.table.channels) / 4.0
    pic_steps = (q - 900.0) / 4.6875
    off_grid = np.abs(pic_steps - np.round(pic_steps)) > 1e-9
    assert off_grid.mean() > 0.5  # quarter-µs values, not the PIC's steps again
    m = export.manifest
    labels = [f"{s['leg']}_{s['joint']}" for s in m["servo_order"]]

    def feet(pulses):
        out_deg = np.empty_like(pulses)
        for col, s in enumerate(m["servo_order"]):
            out_deg[:, col] = s["zero_deg"] + s["direction"] * (
                pulses[:, col] - s["center_us"] - s["trim_us"]) * s["deg_per_us"]
        rad = np.radians(out_deg)
        return np.stack([fk_body(rad[:, [labels.index(f"{leg.name}_{j}") for j in
                                         ("coxa", "femur", "tibia")]], leg)
                         for leg in robot.legs], axis=1)

    planned = feet(planned_pulses(export))
    steps = np.frombuffer((out / "frames.bin").read_bytes(), dtype=np.uint8).reshape(-1, 18)
    pic = feet(900.0 + steps * 4.6875)
    maestro = feet(q)
    err_pic = np.linalg.norm(pic - planned, axis=-1).max()
    err_maestro = np.linalg.norm(maestro - planned, axis=-1).max()
    assert err_maestro < err_pic / 5
    rows = m["target_tables"]
    assert rows["maestro"]["grid"]["step_us"] == 0.25
    assert abs(rows["maestro"]["foot_worst_mm"] - err_maestro) < 1e-3
    assert {"pca9685", "arduino", "ssc32", "maestro"} <= set(rows)


def test_flash_budget_names_frames_that_fit(tmp_path, long_plan):
    export = build_export(long_plan, ("pic18",), "nearest", allow_quantisation=True)
    frames = export.table.frames
    # start, loop, stop: 7 uint16 per segment and 3 successors (loop; loop, stop; none)
    assert len(export.table.segments) == 3
    budget = (frames - 100) * 18 + 2 * (7 * 3 + 3)
    with pytest.raises(FlashBudgetError) as err:
        build_export(long_plan, ("pic18",), "nearest", flash_reserve_bytes=65536 - budget,
                     allow_quantisation=True)
    assert err.value.frames_that_fit == frames - 100
    assert f"which hold {frames - 100} frames" in str(err.value)


@pytest.mark.slow
def test_too_long_gait_fails_in_cli_without_files(tmp_path, capsys):
    spec = tmp_path / "long.yaml"
    spec.write_text(TRIPOD.read_text().replace("count: 4", "count: 100").replace(
        "../robots/", str(EXAMPLES / "robots") + "/"))
    out = tmp_path / "out"
    assert main(["export", str(spec), "-o", str(out)]) == 2
    err = capsys.readouterr().err
    # (65536 - 8192 reserve - 48 bytes of segment table) // 18 bytes a frame
    assert "PIC18F46K22" in err and "which hold 3183 frames" in err
    assert not out.exists() or not any(out.iterdir())


def test_pulse_out_of_range_is_refused(tripod_plan):
    robot = tripod_plan.walk.robot
    q = np.array(tripod_plan.frames.angles_rad[:5])
    q[3, 4] = np.radians(61.0)   # LM femur: 1500 + 610 us > 2095.3 us
    with pytest.raises(PulseRangeError) as err:
        quantise(q, robot)
    assert (err.value.servo, err.value.frame, err.value.channel) == ("LM_femur", 3, 4)
    assert err.value.pulse_us == pytest.approx(2110.0)


@pytest.mark.slow
def test_export_is_deterministic(tmp_path):
    a, b = tmp_path / "a", tmp_path / "b"
    targets = [arg for t in (*ALL, "pic18-player") for arg in ("--target", t)]
    for d in (a, b):
        assert main(["export", str(TRIPOD), "-o", str(d), *targets]) == 0
    names = sorted(p.name for p in a.iterdir())
    assert names == sorted(p.name for p in b.iterdir())
    for name in names:
        assert (a / name).read_bytes() == (b / name).read_bytes()


DUMP_PROGRAM = r"""
#include <stdio.h>
#include "%(header)s"
int main(void) {
    unsigned long f;
    unsigned c;
    for (f = 0; f < %(up)s_FRAMES; f++)
        for (c = 0; c < %(up)s_CHANNELS; c++)
            printf("%%u\n", (unsigned)%(value)s(f, c));
    return 0;
}
"""


@pytest.mark.parametrize(("suffix", "macro", "step_us"), [
    ("_pca9685.h", "HEXAPLAN_TRIPOD_PCA9685_VALUE", PCA_COUNT_US),
    ("_arduino.h", "HEXAPLAN_TRIPOD_ARDUINO_VALUE", 1.0),
])
def test_other_c_headers_compile_and_hold_every_value(tmp_path, exported, suffix, macro,
                                                      step_us):
    gcc = need("gcc")
    out, export = exported
    header = f"tripod{suffix}"
    shutil.copy(out / header, tmp_path / header)
    (tmp_path / "dump.c").write_text(DUMP_PROGRAM % {"header": header, "up": "HEXAPLAN_TRIPOD",
                                                     "value": macro})
    subprocess.run([gcc, "-std=c99", "-Wall", "-Wextra", "-Werror", "-pedantic", "-o", "dump",
                    "dump.c"], check=True, cwd=tmp_path, capture_output=True)
    got = subprocess.run(["./dump"], cwd=tmp_path, check=True, capture_output=True, text=True)
    values = np.array([int(v) for v in got.stdout.split()]).reshape(-1, 18)
    assert np.max(np.abs(values * step_us - planned_pulses(export))) < step_us


def test_header_puts_table_in_code_memory_with_sdcc(tmp_path, exported):
    """Debian's SDCC has no pic16 port; its mcs51 port checks the __code path."""
    sdcc = need("sdcc")
    out, _ = exported
    shutil.copy(out / "tripod.h", tmp_path / "tripod.h")
    (tmp_path / "p.c").write_text(
        '#include "tripod.h"\nvolatile unsigned char sink;\nvoid main(void) {\n'
        "    unsigned long f; unsigned char c, s = 0;\n"
        "    for (f = 0; f < HEXAPLAN_TRIPOD_FRAMES; f++)\n"
        "        for (c = 0; c < HEXAPLAN_TRIPOD_CHANNELS; c++) s += HEXAPLAN_TRIPOD_STEP(f, c);\n"
        "    sink = s;\n}\n")
    subprocess.run([sdcc, "-mmcs51", "--model-large", "-c", "p.c"], check=True, cwd=tmp_path,
                   capture_output=True)
    asm = (tmp_path / "p.asm").read_text().splitlines()
    at = asm.index("_tripod_frames_0:")
    area = next(ln for ln in reversed(asm[:at]) if ln.strip().startswith(".area"))
    assert "(CODE)" in area


def test_default_export_passes_the_strict_check_nearest_only_with_the_allowance(
        exported, tmp_path, capsys):
    from tests.conftest import PAPER_ROBOT

    out, export = exported
    loop = [str(export.table.loop_start), str(export.table.loop_end)]
    args = ["check", str(out / "frames.csv"), "--robot", str(PAPER_ROBOT), "--loop", *loop]
    assert main(args) == 0  # limits rounding: no allowance needed
    assert main(["check", str(out), "--robot", str(PAPER_ROBOT)]) == 0
    capsys.readouterr()
    near = tmp_path / "near"
    assert main(["export", str(TRIPOD), "-o", str(near), "--rounding", "nearest"]) == 2
    assert "--rounding limits" in capsys.readouterr().err and not near.exists()
    assert main(["export", str(TRIPOD), "-o", str(near), "--rounding", "nearest",
                 "--allow-quantisation"]) == 0
    capsys.readouterr()
    args = ["check", str(near / "frames.csv"), "--robot", str(PAPER_ROBOT)]
    assert main(args + ["--allow-quantisation"]) == 0
    assert "with the quantisation allowance" in capsys.readouterr().out
    # Without it the same steps fail: nearest rounding of a 98 % plan adds up to two
    # steps per frame^2 (2 * 0.46875 deg / 0.02 s^2 = 2344 deg/s^2), past the bare limit.
    assert main(args) == 1
    text = capsys.readouterr().out
    rows = [ln.split() for ln in text.splitlines()[2:] if ln and not ln.startswith("...")]
    assert rows and {r[3] for r in rows} == {"acceleration"}


def test_check_reads_an_export_folder(exported, tmp_path, capsys):
    from tests.conftest import PAPER_ROBOT

    out, _ = exported
    assert main(["check", str(out), "--robot", str(PAPER_ROBOT), "--allow-quantisation"]) == 0
    assert "frames (step)" in capsys.readouterr().out
    bad = tmp_path / "bad"
    shutil.copytree(out, bad)
    data = bytearray((bad / "frames.bin").read_bytes())
    data[5] ^= 0x01
    (bad / "frames.bin").write_bytes(bytes(data))
    assert main(["check", str(bad), "--robot", str(PAPER_ROBOT)]) == 2
    assert "checksum" in capsys.readouterr().err


def test_permuted_channels_trims_zero_offsets_and_two_byte_steps(tmp_path):
    """A robot whose channels are not in file order, with trims, zero offsets and a
    1024-step servo: frames.bin, decoded here by the README's formulas alone, holds the
    planned angles in channel order, within half a step."""
    import yaml

    from tests.conftest import paper_robot_data

    data = paper_robot_data()
    data["servo"].update({"steps": 1024, "step_us": 1.171875})  # 900..2098.8 us, 2 bytes
    joints = []
    for leg in data["legs"].values():
        for name in ("coxa", "femur", "tibia"):
            joint = leg["joints"][name]
            c = joint["channel"]
            joint["channel"] = (5 * c + 3) % 18  # a permutation of 0..17
            joint["trim_us"] = float((c % 5) * 4 - 8)
            joint["zero_deg"] = {"coxa": 0.0, "femur": 2.0, "tibia": -1.5}[name]
            joints.append(joint)
    robot_file = tmp_path / "robot.yaml"
    robot_file.write_text(yaml.safe_dump(data, sort_keys=False))
    spec = tmp_path / "walk.yaml"
    spec.write_text(TRIPOD.read_text().replace("../robots/paper-hexapod.yaml", str(robot_file))
                    .replace("count: 4", "count: 2"))
    assert main(["plan", str(spec), "-o", str(tmp_path / "plan")]) == 0
    assert main(["export", str(spec), "-o", str(tmp_path / "out"), "--target", "pic18",
                 "--rounding", "nearest", "--allow-quantisation"]) == 0
    out = tmp_path / "out"
    angles = np.loadtxt(tmp_path / "plan" / "trajectory.csv", delimiter=",", skiprows=1)[:, 1:]
    pulse = np.array([1500.0 + j["trim_us"] + j["direction"] * (angles[:, k] - j["zero_deg"])
                      / 0.1 for k, j in enumerate(joints)]).T
    exact = (pulse - 900.0) / 1.171875  # (n, 18) in robot-file order
    by_channel = np.argsort([j["channel"] for j in joints])
    raw = np.frombuffer((out / "frames.bin").read_bytes(), dtype="<u2").reshape(-1, 18)
    assert raw.shape[0] == angles.shape[0] and raw.max() > 255  # really two bytes a step
    assert np.max(np.abs(raw - exact[:, by_channel])) <= 0.5 + 1e-3
    header = (out / "frames.csv").read_text().splitlines()[0].split(",")[2:]
    labels = [f"{leg}_{n}_step" for leg in data["legs"] for n in ("coxa", "femur", "tibia")]
    assert header == [labels[k] for k in by_channel]
    assert main(["check", str(out), "--robot", str(robot_file), "--allow-quantisation"]) == 0
