"""pyserial, wrapped: the one module that opens a serial port.

A port that cannot be opened is a :class:`PortOpenError` (the command exits 2); one that
fails or vanishes while in use is a :class:`PortLostError` (exit 1). Writes are whole:
``write`` returns when every byte is handed to the port.
"""

from __future__ import annotations

from typing import Any

from gaits.infra.errors import HexaplanError

__all__ = ["Link", "open_link", "PortOpenError", "PortLostError"]


class PortOpenError(HexaplanError):
    """The serial port cannot be opened (missing, busy, not a serial device)."""


class PortLostError(HexaplanError):
    """The serial port failed or vanished while in use."""


def _lost() -> tuple[type[BaseException], ...]:
    """What a port that fails or vanishes raises.

    pyserial's error, an OS error, or (from ``flush``'s ``tcdrain`` and the attribute
    calls on POSIX) a ``termios.error``, which is neither.
    """
    import serial

    out: tuple[type[BaseException], ...] = (serial.SerialException, OSError)
    try:
        import termios
    except ImportError:  # pragma: no cover - not POSIX
        return out
    return (*out, termios.error)


class Link:
    """An open serial port: whole writes, non-blocking reads."""

    def __init__(self, port: Any, name: str) -> None:
        self._port = port
        self.name = name

    def write(self, data: bytes) -> None:
        """Send ``data`` (all of it)."""
        try:
            self._port.write(data)
            self._port.flush()
        except _lost() as err:
            raise PortLostError(f"{self.name}: the port failed while sending "
                                f"({err.__class__.__name__}: {err}); expected it to stay "
                                "connected") from None

    def read_available(self) -> bytes:
        """The bytes received so far (none: b"")."""
        try:
            waiting = self._port.in_waiting
            return bytes(self._port.read(waiting)) if waiting else b""
        except _lost() as err:
            raise PortLostError(f"{self.name}: the port failed while receiving "
                                f"({err.__class__.__name__}: {err}); expected it to stay "
                                "connected") from None

    def close(self) -> None:
        """Close the port (errors on closing a lost port are ignored)."""
        try:
            self._port.close()
        except Exception:  # noqa: BLE001 - a vanished port may not close cleanly
            pass


def open_link(name: str, baud: int) -> Link:
    """Open port ``name`` at ``baud``, 8N1, no flow control.

    Raises:
        PortOpenError: naming the port and why.
    """
    import serial

    try:
        port = serial.Serial(name, baudrate=baud, timeout=0, write_timeout=2.0)
    except (serial.SerialException, OSError, ValueError) as err:
        why = getattr(err, "strerror", None) or str(err)
        raise PortOpenError(f"{name}: cannot open the serial port ({why}); expected a "
                            "connected serial device") from None
    return Link(port, name)
