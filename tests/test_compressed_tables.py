"""Compressed frame tables: the code, the format, the figures, the players in gpsim and simavr.

Every table is decoded by tests/hxz_reader.py, written from docs/compressed-tables.md and
sharing nothing with hexaplan's reader, and compared with the export's own frames
(frames.bin, or the target's CSV of pulses). The figures are computed here from frames.bin
and the assembled hex. The players' decoders are timed from gpsim's log of register writes
and from simavr at the decoder's entry.
"""

from __future__ import annotations

import json
import math
import re
import shutil
import subprocess
from collections import Counter
from hashlib import sha256
from pathlib import Path

import hxz_reader
import numpy as np
import pytest
import test_avr_player as avr
import test_library_player as pic
from conftest import EXAMPLES, PAPER_ROBOT, need

from firmware_export.cli.main import main
from firmware_export.compression import compress, read_hxz
from firmware_export.compression.prefix_code import MAX_LENGTH, huffman_lengths, prefix_code

LIBRARY = EXAMPLES / "library" / "moves.yaml"


# ---- the code ----------------------------------------------------------------------------

def test_huffman_lengths_of_the_example_librarys_counts_are_the_hand_derived_ones():
    """Counts of -2, -1, 0, 1, 2 measured on the example export: merging 3550 + 3574, then
    + 9026, then + 9056, then + 25878 gives depths 4, 2, 1, 3, 4."""
    assert huffman_lengths([3550, 9056, 25878, 9026, 3574]) == (4, 2, 1, 3, 4)


def test_canonical_codes_are_the_rfc_1951_ones():
    code = prefix_code([4, 2, 1, 3, 4])
    got = {format(c, f"0{n}b"): s for s, (c, n) in enumerate(zip(code.codes, code.lengths,
                                                                   strict=True))}
    assert got == {"0": 2, "10": 1, "110": 3, "1110": 0, "1111": 4}
    assert got == hxz_reader.canonical_codes([4, 2, 1, 3, 4])


def test_a_code_longer_than_15_bits_is_limited_and_still_complete():
    fib = [1, 1]
    while len(fib) < 24:
        fib.append(fib[-1] + fib[-2])
    lengths = huffman_lengths(fib)
    assert max(lengths) <= MAX_LENGTH and sum(2.0 ** -n for n in lengths) == 1.0
    assert max(huffman_lengths(fib[:16])) == 15          # exactly at the limit: untouched


def test_one_symbol_costs_no_bits_and_round_trips():
    steps = np.tile(np.arange(18), (40, 1))              # nothing moves
    table = compress(steps, [(0, 10), (10, 30)])
    assert table.symbols == (0,) and table.worst_frame_bits == 0
    segs, _ = hxz_reader.read(table.hxz())
    assert np.array_equal(np.array(segs[1]), steps[10:])


def test_random_tables_round_trip_through_the_independent_reader():
    rng = np.random.default_rng(5)
    for value_bytes, top in ((1, 255), (2, 1195)):
        acc = rng.integers(-3, 4, size=(300, 18)).cumsum(axis=0).cumsum(axis=0) // 40
        steps = np.clip(acc - acc.min() + 3, 0, top)
        rows = [(0, 1), (1, 120), (121, 179)]
        table = compress(steps, rows, value_bytes)
        segs, head = hxz_reader.read(table.hxz())
        assert head["value_bytes"] == value_bytes
        for (first, n), seg in zip(rows, segs, strict=True):
            assert np.array_equal(np.array(seg), steps[first:first + n])


# ---- the example library on the PIC18 ------------------------------------------------------

@pytest.fixture(scope="module")
def pic18(tmp_path_factory):
    out = tmp_path_factory.mktemp("pic") / "moves"
    assert main(["export", str(LIBRARY), "-o", str(out), "--target", "pic18-player"]) == 0
    return out


def _manifest(folder: Path) -> dict:
    return json.loads((folder / "manifest.json").read_text())


def _frames_bin(folder: Path) -> np.ndarray:
    return np.frombuffer((folder / "frames.bin").read_bytes(), np.uint8).reshape(-1, 18)


def _entropy_bytes(table: np.ndarray, segments: list[dict]) -> float:
    """The Δ² symbols' order-0 entropy [bytes], from frames.bin and the segment rows."""
    counts: Counter[int] = Counter()
    for s in segments:
        f = table[s["first_frame"]:s["first_frame"] + s["frames"]].astype(int)
        v = np.diff(f, axis=0)
        d = np.diff(np.vstack([np.zeros((1, 18), int), v]), axis=0)
        counts.update(d.ravel().tolist())
    n = sum(counts.values())
    return -sum(c * math.log2(c / n) for c in counts.values()) / 8


def _hex_bytes_from(path: Path, start: int) -> int:
    """Program bytes at or above ``start`` in an Intel HEX file (below the config words)."""
    upper, total = 0, 0
    for line in path.read_text().split():
        n, addr, kind = int(line[1:3], 16), int(line[3:7], 16), int(line[7:9], 16)
        if kind == 4:
            upper = int(line[9:13], 16) << 16
        elif kind == 0 and start <= upper + addr < 0x200000:
            total += n
    return total


def test_the_pic18_table_decodes_to_frames_bin(pic18):
    (name,) = [p.name for p in pic18.glob("*.hxz")]
    manifest = _manifest(pic18)
    assert manifest["player"]["table"]["format"] == "hxz1"
    assert manifest["player"]["table"]["file"] == name and name in manifest["files"]
    segs, head = hxz_reader.read((pic18 / name).read_bytes())
    table = _frames_bin(pic18)
    assert len(segs) == len(manifest["segments"])
    for seg, row in zip(segs, manifest["segments"], strict=True):
        assert np.array_equal(np.array(seg), table[row["first_frame"]:row["first_frame"]
                                                   + row["frames"]])


def test_the_example_library_takes_under_0_3_of_raw_within_15_percent_of_its_entropy(pic18):
    """All in: keyframes, segment rows and tree (the hex's bytes above 0x0800 less the
    routes and command map, which a raw table has too)."""
    need("gpasm")
    manifest = _manifest(pic18)
    table = _frames_bin(pic18)
    segments = manifest["segments"]
    goals = len(manifest["player"]["goals"])
    routes = len(segments) * goals
    beside = routes + routes % 2 + 128
    tables = _hex_bytes_from(pic18 / "player.hex", 0x0800) - beside
    raw = table.size
    entropy = _entropy_bytes(table, segments)
    assert tables <= 0.3 * raw, (tables, raw)
    assert tables <= 1.15 * entropy, (tables, entropy)
    fig = manifest["player"]["table"]
    assert abs(fig["bytes"] - tables) <= 4                 # the manifest says the same
    assert fig["ratio_to_raw"] == pytest.approx(tables / raw, abs=1e-3)
    assert fig["ratio_to_entropy"] == pytest.approx(tables / entropy, abs=2e-3)
    assert fig["bytes_per_frame"] == pytest.approx(tables / table.shape[0], abs=2e-3)


def test_no_compress_keeps_the_raw_table(tmp_path, pic18):
    need("gpasm")
    out = tmp_path / "raw"
    assert main(["export", str(LIBRARY), "-o", str(out), "--target", "pic18-player",
                 "--no-compress", "--quiet"]) == 0
    manifest = _manifest(out)
    # one byte a servo and frame on the PIC18's 256-step grid
    assert manifest["player"]["table"] == {"format": "raw", "bytes": manifest["frames"] * 18,
                                           "reason": "compression turned off"}
    assert not list(out.glob("*.hxz"))
    assert _hex_bytes_from(out / "player.hex", 0x0800) > 3 * _hex_bytes_from(
        pic18 / "player.hex", 0x0800)


# ---- sabotage ------------------------------------------------------------------------------

def _rehash(folder: Path, name: str) -> None:
    """The manifest's SHA-256 of ``name`` made to match (so only decoding can tell)."""
    path = folder / "manifest.json"
    text = path.read_text()
    manifest = json.loads(text)
    old = manifest["files"][name]
    path.write_text(text.replace(old, sha256((folder / name).read_bytes()).hexdigest()))


@pytest.mark.parametrize("where", ["code", "keyframe"])
def test_a_flipped_bit_is_unreadable_to_the_reader_and_to_check(pic18, tmp_path, capsys,
                                                              where):
    copy = tmp_path / "copy"
    shutil.copytree(pic18, copy)
    (path,) = copy.glob("*.hxz")
    data = bytearray(path.read_bytes())
    _, table = read_hxz(bytes(data))
    head = len(data) - len(table.stream)
    seg = table.segments[3]
    at = head + seg.offset + (18 + 5 if where == "code" else 4)
    data[at] ^= 0x10
    path.write_bytes(bytes(data))
    with pytest.raises(hxz_reader.Unreadable):
        hxz_reader.read(bytes(data))
    capsys.readouterr()
    assert main(["check", str(copy), "--robot", str(PAPER_ROBOT)]) == 2
    err = capsys.readouterr().err
    assert "is not the file the export wrote" in err           # the hash first
    _rehash(copy, path.name)
    assert main(["check", str(copy), "--robot", str(PAPER_ROBOT)]) == 2
    err = capsys.readouterr().err.strip()
    assert path.name in err and ("unreadable" in err or "decodes to other frames" in err), err
    assert len(err.splitlines()) == 1 and "Traceback" not in err


# ---- the decoder's time --------------------------------------------------------------------

def _cblock(asm: str) -> dict[str, int]:
    """RAM address of every cblock variable of a gpasm program (cblock 0x000)."""
    body = asm.split("cblock 0x000", 1)[1].split("endc", 1)[0]
    names = [n.strip() for n in body.replace("\n", ",").split(",") if n.strip()]
    return {n: k for k, n in enumerate(names)}


def test_the_pic18_decoder_ends_before_the_frames_first_timer2_flag(pic18):
    """From gpsim's log: each decode from its set-up (jcnt = 18) to its last joint's write
    (nxt17), against the documented cycle count and the 64,000 cycles to the first flag."""
    from firmware_export.codegen.pic18.pic18_decoder_asm import BUDGET_CYCLES, decode_cycles

    need("gpasm")
    manifest = _manifest(pic18)
    cmd = manifest["player"]["commands"]
    ram = _cblock((pic18 / "player_26k22.asm").read_text())
    log = pic.run(pic18, 160, [(30, ord(cmd["forward"]))],
                  watch=(ram["jcnt"], ram["nxt17"]))
    _, rise, _, _ = pic.played(pic18, log)
    starts = [c for c, v in pic.writes(log, "jcnt") if v == 18]
    ends = [c for c, _ in pic.writes(log, "nxt17")]
    spans = []
    for s in starts[1:]:
        e = min(c for c in ends if c > s)
        frame_start = rise[np.searchsorted(rise[:, 0], s) - 1, 0]
        spans.append((e - s, e - frame_start))
    assert len(spans) > 100
    worst = max(d for d, _ in spans)
    bound = decode_cycles(manifest["player"]["table"]["worst_frame_bits"])
    assert worst <= bound, (worst, bound)
    assert max(end for _, end in spans) < 64_000              # before the first Timer2 flag
    assert bound < BUDGET_CYCLES / 20                        # the margin the docs state


def test_a_frame_that_would_not_decode_in_time_is_refused(tmp_path, capsys, monkeypatch, pic18):
    """The budget set just below the worst frame's cycles refuses; at them, exports."""
    from firmware_export.codegen.pic18 import pic18_decoder_asm as dec

    worst = dec.decode_cycles(_manifest(pic18)["player"]["table"]["worst_frame_bits"])
    monkeypatch.setattr(dec, "BUDGET_CYCLES", worst - 1)
    capsys.readouterr()
    assert main(["export", str(LIBRARY), "-o", str(tmp_path / "a"), "--target",
                 "pic18-player", "--quiet"]) == 2
    err = capsys.readouterr().err
    assert f"takes {worst} cycles to decode; expected at most {worst - 1}" in err
    assert "export with --no-compress (raw tables)" in err
    assert not (tmp_path / "a").exists()
    monkeypatch.setattr(dec, "BUDGET_CYCLES", worst)
    assert main(["export", str(LIBRARY), "-o", str(tmp_path / "b"), "--target",
                 "pic18-player", "--quiet"]) == 0


# ---- every pair: the whole library on the PIC18 and the Mega -------------------------------

def _all_pairs(tmp_path: Path) -> Path:
    text = LIBRARY.read_text()
    text = re.sub(r"\n  pairs:\n(    - \[.*\]\n)+", "\n  pairs: all\n", text)
    assert "pairs: all" in text
    text = text.replace("../robots/", f"{LIBRARY.parent.parent}/robots/")
    text = text.replace("../envelopes/", f"{LIBRARY.parent.parent}/envelopes/")
    path = tmp_path / "all.yaml"
    path.write_text(text)
    return path


@pytest.fixture(scope="module")
def all_pairs(tmp_path_factory):
    return _all_pairs(tmp_path_factory.mktemp("all"))


def _three_switches(manifest: dict) -> tuple[list, int]:
    cmd = manifest["player"]["commands"]
    by = {s["name"]: s["frames"] for s in manifest["segments"]}
    stand = manifest["player"]["stand_frames"]
    f_at = stand + 5
    t_at = f_at + by["start:forward"] + by["loop:forward"] + 10
    c_at = t_at + by["forward->turn_left"] + by["loop:turn_left"] + 10
    b_at = c_at + by["turn_left->crab_left"] + by["loop:crab_left"] + 10
    sends = [(f_at, ord(cmd["forward"])), (t_at, ord(cmd["turn_left"])),
             (c_at, ord(cmd["crab_left"])), (b_at, ord(cmd["backward"]))]
    return sends, b_at + by["crab_left->backward"] + by["loop:backward"] + 20


def test_every_pair_fits_the_pic18_and_plays_pulse_exact(all_pairs, tmp_path):
    """``pairs: all``: 5,964 frames, 1.6 times the chip raw, beside the player; in gpsim
    three commanded switches along the graph, every frame the export's."""
    need("gpasm")
    out = tmp_path / "pic"
    assert main(["export", str(all_pairs), "-o", str(out), "--target", "pic18-player",
                 "--quiet"]) == 0
    manifest = _manifest(out)
    assert manifest["frames"] * 18 > 1.5 * 65536
    assert _hex_bytes_from(out / "player.hex", 0) <= 65536
    segs, _ = hxz_reader.read(next(out.glob("*.hxz")).read_bytes())
    table = _frames_bin(out)
    assert sum(len(s) for s in segs) == table.shape[0]
    sends, total = _three_switches(manifest)
    log = pic.run(out, total, sends)
    manifest, rise, tx = pic.check_play(out, log, table)
    seq = pic.names(manifest, tx)
    for a, b in (("forward", "turn_left"), ("turn_left", "crab_left"),
                 ("crab_left", "backward")):
        assert f"{a}->{b}" in seq and f"loop:{b}" in seq


def _symbol(elf: Path, name: str) -> int:
    out = subprocess.run([need("avr-nm"), str(elf)], capture_output=True, text=True,
                         check=True).stdout
    (addr,) = [int(line.split()[0], 16) for line in out.splitlines()
               if line.split()[-1] == name]
    return addr


def test_every_pair_fits_the_mega_and_plays_cycle_exact(all_pairs, tmp_path, harness):
    """Every pair, compressed (a quarter of raw; a table over the Mega's 248 KB raw is the
    8 x 2 drive bank of test_drive_players), plays in simavr
    with widths exact to the cycle through three switches; each decode, timed from the
    harness's log of the entries of ``decode`` and of ``build`` (which follows it), stays
    under 1 ms of the frame's 17.7 ms idle time."""
    need("avr-gcc")
    out = tmp_path / "mega"
    assert main(["export", str(all_pairs), "-o", str(out), "--target", "avr-player",
                 "--quiet"]) == 0
    manifest = _manifest(out)
    assert manifest["player"]["table"]["format"] == "hxz1"
    assert manifest["player"]["table"]["bytes"] < 0.3 * manifest["frames"] * 36
    segs, _ = hxz_reader.read(next(out.glob("*.hxz")).read_bytes())
    csv_steps = avr.pulses_us(out) - manifest["target_tables"]["avr-player"]["grid"][
        "unit_offset"]
    for seg, row in zip(segs, manifest["segments"], strict=True):
        assert np.array_equal(np.array(seg), csv_steps[row["first_frame"]:row["first_frame"]
                                                       + row["frames"]])
    sends, total = _three_switches(manifest)
    decode, build = _symbol(out / "player.elf", "decode"), _symbol(out / "player.elf", "build")
    r = avr.run(harness, out, total, sends, watch=(decode, build))
    avr.check_play(out, r)
    seq = r.names()
    for a, b in (("forward", "turn_left"), ("turn_left", "crab_left"),
                 ("crab_left", "backward")):
        assert f"{a}->{b}" in seq and f"loop:{b}" in seq
    entries = [(int(c), int(a, 16)) for c, a in re.findall(r"^W (\d+) ([0-9a-f]+)$", r.log,
                                                           re.M)]
    spans = [b[0] - a[0] for a, b in zip(entries, entries[1:], strict=False)
             if a[1] == decode and b[1] == build]
    assert len(spans) > 100 and max(spans) < 16_000, max(spans)


harness = avr.harness


@pytest.mark.parametrize("spare", [0, -1])
def test_a_compressed_table_too_large_is_refused_before_gpasm(pic18, tmp_path, capsys,
                                                            monkeypatch, spare):
    """The part's flash set to the player's code area and this table's bytes in the hex
    (above 0x0800): it exports; one byte less: refused with the figures, nothing written."""
    from firmware_export.targets import pic18_player

    need("gpasm")
    tables = _hex_bytes_from(pic18 / "player.hex", 0x0800)
    monkeypatch.setattr(pic18_player, "FLASH_BYTES", 0x0800 + tables + spare)
    capsys.readouterr()
    out = tmp_path / "o"
    code = main(["export", str(LIBRARY), "-o", str(out), "--target", "pic18-player",
                 "--quiet"])
    err = capsys.readouterr().err
    if spare == 0:
        assert code == 0, err
        assert _hex_bytes_from(out / "player.hex", 0x0800) == tables
        return
    assert code == 2 and not out.exists()
    assert f"table needs {tables} bytes of flash; expected at most {tables - 1} bytes" in err


def test_raw_tables_still_play_on_the_pic18(tmp_path):
    """``--no-compress``: the raw player of before, pulse-exact in gpsim."""
    need("gpasm")
    out = tmp_path / "raw"
    assert main(["export", str(LIBRARY), "-o", str(out), "--target", "pic18-player",
                 "--no-compress", "--quiet"]) == 0
    manifest = _manifest(out)
    assert manifest["player"]["table"]["format"] == "raw"
    cmd = manifest["player"]["commands"]
    log = pic.run(out, 200, [(30, ord(cmd["forward"])), (150, ord(cmd["stand"]))])
    manifest, _, tx = pic.check_play(out, log, _frames_bin(out))
    assert pic.names(manifest, tx)[:3] == ["hold:stand", "start:forward", "loop:forward"]


def test_raw_tables_still_play_on_the_mega(tmp_path, harness):
    """``--no-compress``: the raw Mega player of before, exact to the cycle in simavr."""
    need("avr-gcc")
    out = tmp_path / "raw"
    assert main(["export", str(LIBRARY), "--sequence", "tour", "-o", str(out), "--target",
                 "avr-player", "--no-compress", "--quiet"]) == 0
    manifest = _manifest(out)
    assert manifest["player"]["table"]["format"] == "raw"
    r = avr.run(harness, out, manifest["player"]["stand_frames"] + 120)
    avr.check_play(out, r)
    assert [s for _, s in r.tx] == list(range(len(r.tx))) and len(r.tx) >= 3
