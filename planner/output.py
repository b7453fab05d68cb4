"""Write a set of output files all-or-nothing, byte-identical for the same content."""

from __future__ import annotations

import os
import tempfile
from collections.abc import Mapping
from pathlib import Path

from gaits.errors import HexaplanError


def _umask() -> int:
    mask = os.umask(0)
    os.umask(mask)
    return mask


def write_files(out_dir: str | Path, files: Mapping[str, bytes]) -> list[Path]:
    """Write ``files`` (name -> content) into ``out_dir``.

    Every file is first written to a temporary file beside its target; only when all of
    them are written are they renamed into place, so a failure while producing or writing
    the content leaves no partial output (and no temporary files).
    """
    out = Path(out_dir)
    try:
        out.mkdir(parents=True, exist_ok=True)
    except OSError as err:
        raise HexaplanError(f"{out}: cannot create the output folder ({err.strerror})") from err
    blocked = [name for name in files if (out / name).is_dir()]
    if blocked:
        raise HexaplanError(f"{out / blocked[0]}: is a folder; expected a file name to write")
    temps: list[tuple[Path, Path]] = []
    try:
        for name, data in files.items():
            target = out / name
            fd, tmp_name = tempfile.mkstemp(prefix=f".{name}.", suffix=".tmp", dir=out)
            with os.fdopen(fd, "wb") as fh:
                fh.write(data)
            os.chmod(tmp_name, 0o666 & ~_umask())
            temps.append((Path(tmp_name), target))
    except OSError as err:
        for tmp_path, _ in temps:
            tmp_path.unlink(missing_ok=True)
        raise HexaplanError(f"{out}: cannot write output ({err.strerror})") from err
    try:
        for tmp_path, target in temps:
            os.replace(tmp_path, target)
    except OSError as err:
        for tmp_path, _ in temps:
            tmp_path.unlink(missing_ok=True)
        raise HexaplanError(f"{out}: cannot write output ({err.strerror})") from err
    return [target for _, target in temps]
