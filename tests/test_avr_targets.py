"""The PCA9685 and Arduino headers on the AVRs they name, and the controllers' limits.

Built with Debian's avr-gcc and avr-libc for the ATmega328P (Arduino Uno) and the
ATmega2560 (Mega) with ``-Wall -Wextra -Werror``; the linker's section sizes show where
the table lives; a reader run in simavr prints every value it reads with
``pgm_read_word`` over the UART, compared with the target's own CSV.
"""

from __future__ import annotations

import csv
import re
import subprocess
from pathlib import Path

import numpy as np
import pytest
from conftest import EXAMPLES, PAPER_ROBOT, need

from firmware_export.cli.main import main

TRIPOD = EXAMPLES / "gaits" / "tripod.yaml"
MCUS = ("atmega328p", "atmega2560")

READER = r"""
#include <avr/io.h>
#include <avr/interrupt.h>
#include <avr/sleep.h>
#include <stdio.h>
#include "%(header)s"
static int put(char c, FILE *f) {
    (void)f;
    while (!(UCSR0A & (1 << UDRE0))) {}
    UDR0 = c;
    return 0;
}
static FILE out = FDEV_SETUP_STREAM(put, NULL, _FDEV_SETUP_WRITE);
int main(void) {
    unsigned long f;
    unsigned c;
    UCSR0B = (1 << TXEN0);
    for (f = 0; f < HEXAPLAN_TRIPOD_FRAMES; f++) {
        for (c = 0; c < HEXAPLAN_TRIPOD_CHANNELS; c++)
            fprintf(&out, "%%u ", (unsigned)%(macro)s(f, c));
        fputc('\n', &out);
    }
    cli();
    sleep_cpu();
    return 0;
}
"""


@pytest.fixture(scope="module")
def exported(tmp_path_factory):
    out = tmp_path_factory.mktemp("avr") / "tripod"
    assert main(["export", str(TRIPOD), "-o", str(out), "--target", "pca9685",
                 "--target", "arduino"]) == 0
    return out


def build(tmp_path: Path, header: Path, macro: str, mcu: str) -> Path:
    gcc = need("avr-gcc")
    (tmp_path / header.name).write_bytes(header.read_bytes())
    (tmp_path / "reader.c").write_text(READER % {"header": header.name, "macro": macro})
    elf = tmp_path / f"reader_{mcu}.elf"
    subprocess.run([gcc, f"-mmcu={mcu}", "-Os", "-std=gnu99", "-Wall", "-Wextra", "-Werror",
                    "-o", str(elf), "reader.c"], cwd=tmp_path, check=True,
                   capture_output=True, text=True)
    return elf


def sections(elf: Path) -> dict[str, int]:
    size = need("avr-size")
    text = subprocess.run([size, "-A", str(elf)], capture_output=True, text=True,
                          check=True).stdout
    return {m.group(1): int(m.group(2)) for m in re.finditer(r"^(\.\w+)\s+(\d+)", text, re.M)}


def target_values(out: Path, target: str) -> np.ndarray:
    with open(out / f"tripod_{target}.csv", newline="") as fh:
        rows = list(csv.reader(fh))
    return np.array([[int(v) for v in r[2:]] for r in rows[1:]])


@pytest.mark.parametrize("mcu", MCUS)
@pytest.mark.parametrize(("target", "macro"), [("pca9685", "HEXAPLAN_TRIPOD_PCA9685_VALUE"),
                                               ("arduino", "HEXAPLAN_TRIPOD_ARDUINO_VALUE")])
def test_header_links_with_the_table_in_flash_and_reads_back_in_simavr(
        exported, tmp_path, target, macro, mcu):
    simavr = need("simavr")
    elf = build(tmp_path, exported / f"tripod_{target}.h", macro, mcu)
    values = target_values(exported, target)
    table_bytes = values.size * 2
    sec = sections(elf)
    assert sec[".text"] > table_bytes            # the table is in flash ...
    assert sec.get(".data", 0) < 512             # ... and not copied into RAM
    run = subprocess.run([simavr, "-m", mcu, "-f", "16000000", str(elf)],
                         capture_output=True, text=True, timeout=600)
    clean = re.sub(r"\x1b\[[0-9;]*m", "", run.stderr)
    lines = [ln.rstrip(".").strip() for ln in clean.splitlines()
             if re.fullmatch(r"[\d ]+\.?", ln.strip())]
    got = np.array([[int(v) for v in ln.split()] for ln in lines if ln])
    assert got.shape == values.shape
    assert np.array_equal(got, values)


def robot_with(tmp_path: Path, controllers: str) -> Path:
    text = PAPER_ROBOT.read_text()
    text = re.sub(r"controllers:\n(  .*\n)+", controllers, text)
    path = tmp_path / "robot.yaml"
    path.write_text(text)
    spec = tmp_path / "gait.yaml"
    spec.write_text(TRIPOD.read_text().replace("../robots/paper-hexapod.yaml", str(path)))
    return spec


@pytest.mark.slow
def test_eighteen_servos_on_one_pca9685_are_refused(tmp_path, capsys):
    spec = robot_with(tmp_path, "controllers:\n  pca9685: {addresses: [0x40]}\n")
    out = tmp_path / "out"
    assert main(["export", str(spec), "-o", str(out), "--target", "pca9685"]) == 2
    err = capsys.readouterr().err
    assert "controllers.pca9685.addresses: got 1 board(s) of 16 channels" in err
    assert "expected 2 board addresses" in err and not out.exists()


def test_two_pca9685_boards_split_the_channels_by_address(tmp_path):
    gcc = need("gcc")
    spec = robot_with(tmp_path, "controllers:\n  pca9685: {addresses: [0x41, 0x60]}\n")
    out = tmp_path / "out"
    assert main(["export", str(spec), "-o", str(out), "--target", "pca9685"]) == 0
    (tmp_path / "map.c").write_text(
        '#include <stdio.h>\n#include "tripod_pca9685.h"\nint main(void) {\n'
        "  const unsigned a[] = HEXAPLAN_TRIPOD_PCA9685_BOARD_ADDRESS;\n"
        "  const unsigned b[] = HEXAPLAN_TRIPOD_PCA9685_COLUMN_BOARD;\n"
        "  const unsigned o[] = HEXAPLAN_TRIPOD_PCA9685_COLUMN_OUTPUT;\n"
        "  const unsigned ch[] = HEXAPLAN_TRIPOD_CHANNEL_MAP;\n"
        '  for (unsigned k = 0; k < HEXAPLAN_TRIPOD_CHANNELS; k++) printf("%u %u %u\\n", '
        "ch[k], a[b[k]], o[k]);\n  return 0;\n}\n")
    subprocess.run([gcc, "-std=c99", "-Wall", "-Wextra", "-Werror", "-I", str(out), "-o",
                    "map", "map.c"], cwd=tmp_path, check=True)
    rows = subprocess.run([str(tmp_path / "map")], capture_output=True, text=True,
                          check=True).stdout.split("\n")
    for row in filter(None, rows):
        channel, address, output = (int(v) for v in row.split())
        assert address == (0x41 if channel < 16 else 0x60) and output == channel % 16


@pytest.mark.slow
@pytest.mark.parametrize(("controllers", "message"), [
    ("controllers:\n  maestro: {model: mini12}\n",
     "controllers.maestro.model: got mini12 (12 channels) for channels up to 17"),
    ("controllers:\n  maestro: {model: micro6}\n",
     "controllers.maestro.model: got micro6 (6 channels)"),
])
def test_a_maestro_too_small_for_the_robot_is_refused(tmp_path, capsys, controllers,
                                                      message):
    spec = robot_with(tmp_path, controllers)
    assert main(["export", str(spec), "-o", str(tmp_path / "o"), "--target", "maestro"]) == 2
    assert message in capsys.readouterr().err


def test_ssc32_pulse_range_is_checked(tmp_path, capsys):
    spec = robot_with(tmp_path, "controllers:\n  ssc32: {model: ssc32}\n")
    text = spec.read_text()
    robot = tmp_path / "robot.yaml"
    # a servo whose range starts below the SSC-32's 500 us
    robot.write_text(robot.read_text().replace("pulse_min_us: 900.0", "pulse_min_us: 400.0")
                     .replace("center_us: 1500.0", "center_us: 1000.0"))
    spec.write_text(text)
    assert main(["export", str(spec), "-o", str(tmp_path / "o"), "--target", "ssc32"]) == 2
    err = capsys.readouterr().err
    assert "within the controller's 500-2500 µs" in err


def test_avr_table_over_32_kb_is_split_and_over_64_kb_refused(tmp_path, capsys):
    need("avr-gcc")
    long = tmp_path / "long.yaml"
    long.write_text(TRIPOD.read_text().replace("count: 4", "count: 25").replace(
        "../robots/", str(EXAMPLES / "robots") + "/"))
    robot = tmp_path / "mega.yaml"
    robot.write_text(PAPER_ROBOT.read_text().replace("arduino: {mcu: atmega328p}",
                                                     "arduino: {mcu: atmega2560}"))
    long.write_text(long.read_text().replace(str(EXAMPLES / "robots" / "paper-hexapod.yaml"),
                                             str(robot)))
    out = tmp_path / "out"
    assert main(["export", str(long), "-o", str(out), "--target", "arduino"]) == 0
    header = out / "tripod_arduino.h"
    text = header.read_text()
    frames = len(target_values_named(out, "tripod_arduino.csv"))
    assert frames * 36 > 32767
    parts = int(re.search(r"ARDUINO_PARTS (\d+)u", text).group(1))
    assert parts == -(-frames * 36 // (32767 // 36 * 36))
    subprocess.run([need("avr-gcc"), "-mmcu=atmega2560", "-Os", "-Wall", "-Wextra", "-Werror",
                    "-c", "-x", "c", "-o", str(tmp_path / "h.o"), "-"],
                   input=f'#include "{header}"\nunsigned v(unsigned long f, unsigned c) '
                   "{ return HEXAPLAN_TRIPOD_ARDUINO_VALUE(f, c); }\n",
                   text=True, check=True, capture_output=True)
    longer = tmp_path / "longer.yaml"
    longer.write_text(long.read_text().replace("count: 25", "count: 45"))
    assert main(["export", str(longer), "-o", str(tmp_path / "o2"), "--target",
                 "arduino"]) == 2
    err = capsys.readouterr().err
    assert "ATmega2560" in err and "expected at most 65536 bytes" in err


def target_values_named(out: Path, name: str) -> list[list[str]]:
    with open(out / name, newline="") as fh:
        return list(csv.reader(fh))[1:]
