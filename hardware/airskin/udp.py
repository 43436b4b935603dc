"""AIRSKIN pad pressures over UDP: the datagram format, a receiver and a sender.

The paper reads the pads through a custom controller at 30 Hz. This transport
expects that controller (or a small bridge next to it) to send one UDP
datagram per sample with every pad's pressure. Format, version 1, all
little-endian, 20 bytes of header then one float32 per pad::

    offset size type     field
    0      4    bytes    magic b"ASKN"
    4      1    uint8    version, 1
    5      1    uint8    flags: bit 0 = the controller reports a fault; others 0
    6      2    uint16   n, the number of pads
    8      4    uint32   seq, +1 per datagram (wraps at 2**32)
    12     8    float64  stamp, the sender's clock in seconds (any epoch)
    20     4*n float32  pressure of pad 0 .. n-1, in the order of ``skin.pads``

Pressures are differential (0 at rest), in the controller's own units; the
touch detector only compares a pad with its own recent past. A datagram that
is too short, has another magic or version, or another pad count is counted
as malformed and ignored; gaps in ``seq`` are counted as drops.

:class:`UdpSkinReceiver` binds a socket, receives on a background thread and
queues frames for the driver to drain each control cycle;
:class:`UdpSkinSender` is the other end, for tests, demos and bridges
(``python -m hardware.airskin.udp --port 50100 --pads 10`` sends a resting
skin with a little noise).
"""

from __future__ import annotations

import argparse
import math
import random
import socket
import struct
import threading
import time
from collections import deque
from dataclasses import dataclass

from hardware.interfaces import RigFault

__all__ = [
    "MAGIC",
    "VERSION",
    "HEADER",
    "FLAG_FAULT",
    "SkinFrame",
    "encode_frame",
    "decode_frame",
    "UdpSkinReceiver",
    "UdpSkinSender",
]

MAGIC = b"ASKN"
VERSION = 1
HEADER = struct.Struct("<4sBBHId")
FLAG_FAULT = 0x01
_MAX_PADS = 256


@dataclass(frozen=True)
class SkinFrame:
    """One received sample: sequence number, sender stamp, local receive time, flags, pressures."""

    seq: int
    stamp: float
    received: float
    flags: int
    pressures: tuple[float, ...]


def encode_frame(
    seq: int, pressures: list[float] | tuple[float, ...], stamp: float, flags: int = 0
) -> bytes:
    """The datagram for one sample."""
    n = len(pressures)
    if not 0 < n <= _MAX_PADS:
        raise ValueError(f"a skin datagram carries 1 to {_MAX_PADS} pads (got {n})")
    return HEADER.pack(
        MAGIC, VERSION, flags & 0xFF, n, seq & 0xFFFFFFFF, float(stamp)
    ) + struct.pack(f"<{n}f", *(float(p) for p in pressures))


def decode_frame(data: bytes, received: float, n_pads: int | None = None) -> SkinFrame:
    """Parse a datagram; raises ValueError with the reason when it is malformed."""
    if len(data) < HEADER.size:
        raise ValueError(
            f"datagram of {len(data)} bytes is shorter than the {HEADER.size}-byte header"
        )
    magic, version, flags, n, seq, stamp = HEADER.unpack_from(data)
    if magic != MAGIC:
        raise ValueError(f"bad magic {magic!r} (expected {MAGIC!r})")
    if version != VERSION:
        raise ValueError(f"unsupported version {version} (this driver reads version {VERSION})")
    if n_pads is not None and n != n_pads:
        raise ValueError(f"datagram has {n} pads, the config has {n_pads}")
    if len(data) != HEADER.size + 4 * n:
        raise ValueError(
            f"datagram of {len(data)} bytes does not hold {n} pads ({HEADER.size + 4 * n} bytes)"
        )
    pressures = struct.unpack_from(f"<{n}f", data, HEADER.size)
    return SkinFrame(
        seq=seq, stamp=stamp, received=received, flags=flags, pressures=tuple(pressures)
    )


class UdpSkinReceiver:
    """Receives skin datagrams on ``host:port`` in a background thread and queues the frames.

    ``start()`` binds (a clear :class:`RigFault` if the port is taken);
    ``drain()`` returns the frames received since the last call, oldest first;
    ``age()`` is the seconds since the last good frame (None before the first).
    With ``sender`` set, only datagrams from that address are taken; the others
    are counted (``foreign``) and dropped, so a second device on the network
    cannot feed the touch detectors.
    """

    def __init__(
        self,
        host: str,
        port: int,
        n_pads: int,
        *,
        queue_size: int = 512,
        sender: str | None = None,
    ) -> None:
        self.host = host
        self.port = port
        self.n_pads = n_pads
        #: The skin controller's address: datagrams from any other are dropped (None: any).
        self.sender = sender
        self._sender_ip: str | None = None
        self.foreign = 0
        self.last_foreign: str | None = None
        self._sock: socket.socket | None = None
        self._thread: threading.Thread | None = None
        self._stop = threading.Event()
        self._lock = threading.Lock()
        self._queue: deque[SkinFrame] = deque(maxlen=queue_size)
        self.last: SkinFrame | None = None
        self.received = 0
        self.dropped = 0
        self.malformed = 0
        self.last_error: str | None = None

    @property
    def address(self) -> tuple[str, int]:
        """The bound address (the real port when 0 was asked for)."""
        if self._sock is None:
            return (self.host, self.port)
        return self._sock.getsockname()[:2]

    def start(self) -> None:
        """Bind the socket and start receiving."""
        if self._thread is not None:
            return
        sock = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
        try:
            sock.bind((self.host, self.port))
        except OSError as exc:
            sock.close()
            raise RigFault(
                f"skin: cannot listen for UDP on {self.host}:{self.port}: {exc.strerror or exc}"
            ) from None
        self._sender_ip = None
        if self.sender is not None:
            try:
                self._sender_ip = socket.gethostbyname(self.sender)
            except OSError as exc:
                sock.close()
                raise RigFault(
                    f"skin: cannot resolve skin.sender '{self.sender}': {exc.strerror or exc}"
                ) from None
        sock.settimeout(0.05)
        self._sock = sock
        self._stop.clear()
        self._thread = threading.Thread(target=self._run, name="airskin-udp", daemon=True)
        self._thread.start()

    def _run(self) -> None:
        assert self._sock is not None
        while not self._stop.is_set():
            try:
                data, addr = self._sock.recvfrom(65536)
            except TimeoutError:
                continue
            except OSError:
                if self._stop.is_set():
                    return
                continue
            if self._sender_ip is not None and addr[0] != self._sender_ip:
                with self._lock:
                    self.foreign += 1
                    self.last_foreign = f"{addr[0]}:{addr[1]}"
                continue
            now = time.monotonic()
            try:
                frame = decode_frame(data, now, self.n_pads)
            except ValueError as exc:
                with self._lock:
                    self.malformed += 1
                    self.last_error = str(exc)
                continue
            with self._lock:
                if self.last is not None:
                    gap = (frame.seq - self.last.seq) & 0xFFFFFFFF
                    if gap == 0 or gap > 0x7FFFFFFF:
                        continue  # a duplicate or a late, reordered datagram
                    self.dropped += gap - 1
                self.received += 1
                self.last = frame
                self._queue.append(frame)

    def drain(self) -> list[SkinFrame]:
        """The frames received since the last call, oldest first."""
        with self._lock:
            frames = list(self._queue)
            self._queue.clear()
        return frames

    def age(self) -> float | None:
        """Seconds since the last good frame arrived (None if none has)."""
        with self._lock:
            last = self.last
        return None if last is None else time.monotonic() - last.received

    def stats(self) -> dict:
        """Counters for ``check-rig`` and logs."""
        with self._lock:
            return {
                "address": f"{self.address[0]}:{self.address[1]}",
                "received": self.received,
                "dropped": self.dropped,
                "malformed": self.malformed,
                "last_error": self.last_error,
                "sender": self.sender,
                "foreign": self.foreign,
                "last_foreign": self.last_foreign,
            }

    def close(self) -> None:
        """Stop the thread and close the socket."""
        self._stop.set()
        if self._thread is not None:
            self._thread.join(timeout=1.0)
            self._thread = None
        if self._sock is not None:
            self._sock.close()
            self._sock = None


class UdpSkinSender:
    """Sends skin datagrams to ``host:port``: the controller's side, for tests, demos and bridges."""

    def __init__(self, host: str, port: int, bind: str | None = None) -> None:
        """Send to ``host:port``; from the address ``bind`` when given (the controller's own)."""
        self.addr = (host, port)
        self.seq = 0
        self._sock = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
        if bind is not None:
            self._sock.bind((bind, 0))

    @property
    def source(self) -> str:
        """The address the datagrams come from (0.0.0.0 before the first when not bound)."""
        return self._sock.getsockname()[0]

    def send(
        self, pressures: list[float] | tuple[float, ...], flags: int = 0, stamp: float | None = None
    ) -> int:
        """Send one sample; returns its sequence number."""
        seq = self.seq
        self._sock.sendto(
            encode_frame(seq, pressures, time.monotonic() if stamp is None else stamp, flags),
            self.addr,
        )
        self.seq = (self.seq + 1) & 0xFFFFFFFF
        return seq

    def send_raw(self, data: bytes) -> None:
        """Send arbitrary bytes (to test how a receiver copes with garbage)."""
        self._sock.sendto(data, self.addr)

    def close(self) -> None:
        """Close the socket."""
        self._sock.close()


def main(argv: list[str] | None = None) -> int:
    """Send a resting skin (small noise) at a fixed rate, optionally pressing one pad for a while."""
    ap = argparse.ArgumentParser(prog="python -m hardware.airskin.udp", description=main.__doc__)
    ap.add_argument("--host", default="127.0.0.1", help="receiver address (default 127.0.0.1)")
    ap.add_argument("--port", type=int, default=50100, help="receiver port (default 50100)")
    ap.add_argument("--pads", type=int, default=10, help="number of pads (default 10)")
    ap.add_argument("--rate", type=float, default=30.0, help="datagrams per second (default 30)")
    ap.add_argument(
        "--noise", type=float, default=0.02, help="noise standard deviation (default 0.02)"
    )
    ap.add_argument("--press", type=int, default=None, help="index of a pad to press periodically")
    ap.add_argument(
        "--duration", type=float, default=math.inf, help="seconds to run (default: until Ctrl-C)"
    )
    args = ap.parse_args(argv)
    if args.pads < 1 or args.rate <= 0:
        ap.error("--pads must be at least 1 and --rate positive")
    sender = UdpSkinSender(args.host, args.port)
    period = 1.0 / args.rate
    t0 = time.monotonic()
    try:
        while time.monotonic() - t0 < args.duration:
            t = time.monotonic() - t0
            p = [random.gauss(0.0, args.noise) for _ in range(args.pads)]
            if args.press is not None and 0 <= args.press < args.pads and int(t) % 4 == 3:
                p[args.press] += 2.0
            sender.send(p)
            time.sleep(period)
    except KeyboardInterrupt:
        pass
    finally:
        sender.close()
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
