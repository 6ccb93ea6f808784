"""Real ports for the simulator to stand behind: a raw pty, a TCP socket, an SLCAN adapter.

Each port gives the server a file descriptor to wait on, ``read()`` returning wire units
(byte chunks, or CAN frames for SLCAN), ``write(unit)``, and survives its host going away:

* :class:`PtyPort` keeps its own slave descriptor open, so a host closing the device never
  turns the master into EIO; a read that does hit EIO (another process closed the last
  slave handle) is treated as "no host" and retried. Bytes written while no host listens
  are dropped, never blocking the board.
* :class:`TcpPort` serves one client at a time on ``socket://HOST:PORT``, bound to 127.0.0.1
  unless told otherwise, and takes the next client when one disconnects.
* :class:`SlcanPort` speaks the Lawicel SLCAN ASCII protocol of CANable-class adapters on a
  pty, so python-can's ``slcan`` interface (or any SLCAN tool) talks to the board over CAN.
"""
from __future__ import annotations

import errno
import os
import select
import socket
import tty


class PtyPort:
    """A raw pseudo-terminal; ``name`` is the slave device path a host opens."""

    def __init__(self) -> None:
        self.master, self._slave = os.openpty()
        tty.setraw(self._slave)  # raw at once: no echo, no line discipline, 8-bit clean
        tty.setraw(self.master)
        os.set_blocking(self.master, False)
        self.name = os.ttyname(self._slave)

    def fileno(self) -> int:
        return self.master

    def read(self) -> list[bytes]:
        try:
            data = os.read(self.master, 4096)
        except BlockingIOError:
            return []
        except OSError as exc:
            if exc.errno == errno.EIO:  # no slave open: no host right now
                return []
            raise
        return [data] if data else []

    def write(self, data: bytes) -> None:
        try:
            os.write(self.master, data)
        except (BlockingIOError, OSError):
            pass  # nobody reading and the buffer is full: drop, as a UART would

    def write_all(self, chunks: list[bytes]) -> None:
        self.write(b"".join(chunks))

    def close(self) -> None:
        for fd in (self.master, self._slave):
            try:
                os.close(fd)
            except OSError:
                pass


class TcpPort:
    """One client at a time on a listening TCP socket (pyserial's ``socket://`` URL)."""

    def __init__(self, host: str = "127.0.0.1", port: int = 0) -> None:
        self.server = socket.create_server((host, port))
        self.server.setblocking(False)
        self.host, self.port = self.server.getsockname()[:2]
        self.name = f"socket://{self.host}:{self.port}"
        self.client: socket.socket | None = None

    def fileno(self) -> int:
        return self.client.fileno() if self.client is not None else self.server.fileno()

    def read(self) -> list[bytes]:
        if self.client is None:
            try:
                self.client, _ = self.server.accept()
            except BlockingIOError:
                return []
            self.client.setblocking(False)
            self.client.setsockopt(socket.IPPROTO_TCP, socket.TCP_NODELAY, 1)
            return []
        try:
            data = self.client.recv(4096)
        except BlockingIOError:
            return []
        except OSError:
            data = b""
        if not data:  # the client left: serve the next one
            self.client.close()
            self.client = None
            return []
        return [data]

    def write(self, data: bytes) -> None:
        if self.client is None:
            return
        try:
            self.client.sendall(data)
        except OSError:
            self.client.close()
            self.client = None

    def close(self) -> None:
        if self.client is not None:
            self.client.close()
        self.server.close()


class SlcanPort:
    """An emulated SLCAN (Lawicel) adapter on a pty: ASCII lines in, CAN frames out.

    Commands answered: ``S0``-``S8`` (bitrate), ``O`` (open), ``L`` (listen only), ``C``
    (close), ``V`` (version), ``N`` (serial), ``F`` (status), ``Z`` (timestamps), ``t``/``T``
    (transmit standard/extended, acknowledged ``z``/``Z``). Errors answer BEL. Only standard
    11-bit data frames reach the board; received frames go out as ``tIIILDD..\\r`` while open.
    """

    def __init__(self) -> None:
        self.pty = PtyPort()
        self.name = self.pty.name
        self.is_open = False
        self._line = bytearray()

    def fileno(self) -> int:
        return self.pty.fileno()

    def read(self) -> list[tuple[int, bytes]]:
        frames = []
        for chunk in self.pty.read():
            for b in chunk:
                if b in (0x0D, 0x0A):
                    if self._line:
                        frames += self._command(bytes(self._line))
                        self._line.clear()
                elif len(self._line) < 64:
                    self._line.append(b)
                else:  # a runaway line: drop it, like an adapter's buffer overflow
                    self._line.clear()
                    self.pty.write(b"\a")
        return frames

    def _command(self, line: bytes) -> list[tuple[int, bytes]]:
        cmd, arg = chr(line[0]), line[1:]
        ok, err = b"\r", b"\a"
        if cmd in "SsZ" or cmd == "M" or cmd == "m":
            self.pty.write(ok)
        elif cmd in "OL":
            self.is_open = True
            self.pty.write(ok)
        elif cmd == "C":
            self.is_open = False
            self.pty.write(ok)
        elif cmd == "V":
            self.pty.write(b"V1013\r")
        elif cmd == "N":
            self.pty.write(b"NKS01\r")
        elif cmd == "F":
            self.pty.write(b"F00\r")
        elif cmd in "tT" and self.is_open:
            frame = self._parse_frame(cmd, arg)
            if frame is None:
                self.pty.write(err)
                return []
            self.pty.write(b"z\r" if cmd == "t" else b"Z\r")
            return [frame] if cmd == "t" else []
        else:
            self.pty.write(err)
        return []

    @staticmethod
    def _parse_frame(cmd: str, arg: bytes) -> tuple[int, bytes] | None:
        id_len = 3 if cmd == "t" else 8
        try:
            can_id = int(arg[:id_len], 16)
            dlc = int(arg[id_len:id_len + 1], 16)
            data = bytes.fromhex(arg[id_len + 1:].decode("ascii"))
        except (ValueError, UnicodeDecodeError):
            return None
        if dlc > 8 or len(data) != dlc:
            return None
        return can_id, data

    @staticmethod
    def _frame_line(frame: tuple[int, bytes]) -> bytes:
        can_id, data = frame
        return f"t{can_id:03X}{len(data)}{data.hex().upper()}\r".encode()

    def write(self, frame: tuple[int, bytes]) -> None:
        if self.is_open:
            self.pty.write(self._frame_line(frame))

    def write_all(self, frames: list[tuple[int, bytes]]) -> None:
        if self.is_open:
            self.pty.write(b"".join(self._frame_line(f) for f in frames))

    def close(self) -> None:
        self.pty.close()


class CanBusPort:
    """Any python-can bus as the board's CAN port (``virtual`` in-process, ``socketcan``...).

    python-can buses have no portable descriptor to wait on, so this port waits with
    ``bus.recv(timeout)`` and keeps the frame it got for the next :meth:`read`.
    """

    def __init__(self, bus) -> None:
        self.bus = bus
        self.name = f"can:{bus.__class__.__name__}:{getattr(bus, 'channel_info', '')}"
        self._held: list[tuple[int, bytes]] = []

    def wait(self, timeout: float) -> bool:
        if self._held:
            return True
        frame = self.bus.recv(max(timeout, 0.0))
        if frame is not None and not frame.is_extended_id and not frame.is_remote_frame:
            self._held.append((frame.arbitration_id, bytes(frame.data)))
        return bool(self._held)

    def read(self) -> list[tuple[int, bytes]]:
        out, self._held = self._held, []
        while True:
            frame = self.bus.recv(0.0)
            if frame is None:
                return out
            if not frame.is_extended_id and not frame.is_remote_frame:
                out.append((frame.arbitration_id, bytes(frame.data)))

    def write(self, frame: tuple[int, bytes]) -> None:
        import can
        can_id, data = frame
        try:
            self.bus.send(can.Message(arbitration_id=can_id, data=data, is_extended_id=False))
        except can.CanError:
            pass  # bus off or full: the frame is lost, as on a real bus

    def close(self) -> None:
        self.bus.shutdown()


def wait_readable(port, timeout: float) -> bool:
    """Block until ``port`` has input or ``timeout`` s pass (0: just look)."""
    if hasattr(port, "wait"):
        return port.wait(timeout)
    try:
        r, _, _ = select.select([port.fileno()], [], [], max(timeout, 0.0))
    except (OSError, ValueError):
        return False
    return bool(r)
