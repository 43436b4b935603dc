"""The OnRobot RG6 (or RG2) over Modbus TCP: a client implementing the Gripper protocol.

:class:`RGGripper` speaks the vendor register map (:mod:`hardware.onrobot.registers`)
through pymodbus's synchronous TCP client:

* one register per request, as both public RG6 drivers talk to the Compute
  Box (function 3 with a count of 1, function 6): the device answers nothing
  to a request it does not accept, so a block read could only time out;
* ``move(width, force)`` writes target force, target width, then the grip
  command (registers 0, 1, 2); the gripper ignores a grip while it is busy, so
  a move during a motion first stops it and sends the new grip when the busy
  flag clears (on the next :meth:`RGGripper.poll`);
* ``stop()`` writes the stop command;
* ``state()`` reads the status register 268 (busy, grip detected, safety) and
  the actual width the gripper reports, with the fingertip offset (275) or
  without it (267); the fingertip offset (258) is read once, on
  :meth:`RGGripper.connect`;
* :meth:`RGGripper.start_polling` reads those registers on a thread of its own,
  so a slow Compute Box does not slow the control loop: the loop then takes the
  latest read, trusts none from before its last command, and trips when none
  has come for ``stale_after`` s;
* a grip counts as detected only when the gripper says so *and* the width is
  above ``empty_width`` (the paper's grasp check: "the gripper's own failure
  detection combined with finger width below a threshold means empty");
* a triggered safety circuit (status bits 3, 5, 6) is reported by
  :meth:`RGGripper.health`; the real rig stops the arm on it.

Connection failures raise :class:`~hardware.interfaces.RigFault` with the
address and a hint, within the configured timeout.
"""

from __future__ import annotations

import logging
import threading
from collections.abc import Callable
from typing import Any

from hardware.clock import WallClock
from hardware.interfaces import Clock, GraspState, RigFault
from hardware.onrobot import registers as reg

__all__ = ["RGGripper", "RGStatus"]

# pymodbus logs every unanswered request to stderr; the client reports the failure itself.
logging.getLogger("pymodbus").addHandler(logging.NullHandler())


class RGStatus:
    """One decoded read of the state registers (address -> value; a register not read is 0:
    :meth:`RGGripper.poll` reads the status and the one width the gripper reports)."""

    def __init__(self, values: dict[int, int]) -> None:
        def at(addr: int) -> int:
            return int(values.get(addr, 0))

        self.raw_status = at(reg.STATUS)
        self.fingertip_offset = reg.to_signed(at(reg.FINGERTIP_OFFSET)) / 10000.0
        self.width = at(reg.ACTUAL_WIDTH) / 10000.0
        self.width_with_offset = reg.to_signed(at(reg.ACTUAL_WIDTH_WITH_OFFSET)) / 10000.0
        self.busy = bool(self.raw_status & reg.STATUS_BUSY)
        self.grip_detected = bool(self.raw_status & reg.STATUS_GRIP_DETECTED)
        self.safety = self.raw_status & reg.STATUS_SAFETY_MASK

    def safety_message(self) -> str | None:
        """What the safety bits say, or None."""
        if not self.safety:
            return None
        parts = []
        if self.raw_status & reg.STATUS_S1_TRIGGERED:
            parts.append("safety circuit 1 triggered")
        if self.raw_status & reg.STATUS_S2_TRIGGERED:
            parts.append("safety circuit 2 triggered")
        if self.raw_status & reg.STATUS_SAFETY_ERROR:
            parts.append("a safety switch was pushed at power-on")
        return "gripper: " + ", ".join(parts) + " (power-cycle the gripper to reset)"


class RGGripper:
    """:class:`~hardware.interfaces.Gripper` for an RG6/RG2 behind an OnRobot Compute Box.

    Widths are in metres and forces in newtons at this interface; the
    registers hold 1/10 mm and 1/10 N. ``client`` may be given (any pymodbus
    sync client); by default a ``ModbusTcpClient`` to ``host:port`` is made
    on :meth:`connect`.
    """

    def __init__(
        self,
        host: str,
        port: int = reg.DEFAULT_PORT,
        unit: int = reg.DEFAULT_UNIT,
        *,
        model: str = "rg6",
        timeout: float = 1.0,
        max_width: float | None = None,
        max_force: float | None = None,
        effective_width: float = 0.06,
        tcp_offset: float = 0.0,
        empty_width: float = 0.012,
        use_fingertip_offset: bool = True,
        clock: Clock | None = None,
        client: Any | None = None,
        busy_grace: float = 0.15,
        max_age: float = 0.01,
    ) -> None:
        if model not in reg.LIMITS:
            raise ValueError(f"gripper model must be one of {sorted(reg.LIMITS)} (got '{model}')")
        hw_width, hw_force = reg.LIMITS[model]
        self.host, self.port, self.unit, self.model = host, port, unit, model
        self.timeout = timeout
        self.hw_max_width = hw_width / 10000.0
        self.hw_max_force = hw_force / 10.0
        self.max_width = min(
            max_width if max_width is not None else self.hw_max_width, self.hw_max_width
        )
        self.max_force = min(
            max_force if max_force is not None else self.hw_max_force, self.hw_max_force
        )
        self.effective_width = effective_width
        self.tcp_offset = tcp_offset
        self.empty_width = empty_width
        self.use_fingertip_offset = use_fingertip_offset
        self.clock = clock or WallClock()
        self.client = client
        self.busy_grace = busy_grace
        self.max_age = max_age
        self.status: RGStatus | None = None
        #: Why the Compute Box stopped answering (a request that failed), or None: every
        #: later request fails at once instead of waiting out ``timeout`` again.
        self.dead: str | None = None
        self._t_status = -1e9
        self._pending: tuple[int, int, int] | None = None
        self._t_cmd = -1e9
        self._force = 0.0
        self._offset_raw = 0
        self.warnings: list[str] = []
        #: One request at a time on the client (the poller's reads, the loop's writes).
        self._io = threading.Lock()
        self._poller: threading.Thread | None = None
        self._poll_stop = threading.Event()
        #: With the poller: the writes the loop handed it, sent before its next read.
        self._outbox: list[tuple[int, list[int]]] = []
        self._outbox_lock = threading.Lock()
        self._wake = threading.Event()  # a write to send: read no later than now
        #: Why the device refused a write the poller sent, for the loop's next poll.
        self._refused: str | None = None
        #: With the poller: no read for this long (s) is a fault of the gripper's link.
        self.stale_after = max(3.0 * timeout, 1.0)

    @property
    def where(self) -> str:
        """``host:port unit N``, for messages."""
        return f"{self.host}:{self.port} (Modbus device {self.unit})"

    # ------------------------------------------------------------------ connection

    def connect(self) -> None:
        """Open the Modbus TCP connection and read the state once; RigFault if either fails."""
        if self.client is None:
            from pymodbus.client import ModbusTcpClient

            self.client = ModbusTcpClient(
                self.host, port=self.port, timeout=self.timeout, retries=0
            )
        try:
            ok = self.client.connect()
        except Exception as exc:  # pymodbus raises a few kinds here
            raise RigFault(f"gripper at {self.where}: cannot connect: {exc}") from None
        if not ok:
            raise RigFault(
                f"gripper at {self.where}: cannot connect within {self.timeout:.1f} s "
                "(is the Compute Box on, and gripper.ip / gripper.port right?)"
            )
        self._offset_raw = self._read(reg.FINGERTIP_OFFSET)
        self.poll()

    def close(self) -> None:
        """Stop the poller (bounded by one request's timeout) and close the connection."""
        self._poll_stop.set()
        self._wake.set()
        if self._poller is not None:
            self._poller.join(self.timeout + 0.5)
        if self.client is not None:
            self.client.close()

    def start_polling(self, period: float = 0.02) -> None:
        """Read the state registers every ``period`` s on a daemon thread (until :meth:`close`).

        The control loop then never waits on the Compute Box: :meth:`poll` and
        :meth:`state` take the latest read, and a command's writes go to the poller,
        which sends them before its next read (one request per register, each costing
        the reply's latency: at 20 ms replies a grip sent from the loop held its cycle
        110 ms). A request that fails marks the link dead, as in the loop.
        """
        if self._poller is not None:
            return
        self._poller = threading.Thread(
            target=self._poll_loop, args=(float(period),), name="rg-poller", daemon=True
        )
        self._poller.start()

    def _poll_loop(self, period: float) -> None:
        while not self._poll_stop.is_set() and self.dead is None:
            self._wake.wait(period)
            self._wake.clear()
            if self._poll_stop.is_set():
                return
            t = self.clock.now()  # before the writes: a command handed over later is newer
            try:
                self._flush()
            except RigFault as exc:
                self._refused = str(exc)  # the loop's next poll raises it
                continue
            try:
                status = RGStatus(self._read_state())
            except RigFault:
                continue  # a dead link is reported by the loop's next poll; a refusal retried
            self.status, self._t_status = status, t

    def _flush(self) -> None:
        """Send the writes handed to the poller, in order."""
        while True:
            with self._outbox_lock:
                if not self._outbox:
                    return
                address, values = self._outbox.pop(0)
            self._write(address, values)

    def _send(self, address: int, values: list[int]) -> None:
        """Write registers: now, or with the poller, by handing the write to it."""
        if self._poller is None:
            self._write(address, values)
            return
        self._alive()
        with self._outbox_lock:
            self._outbox.append((address, list(values)))
        self._wake.set()

    def _read(self, address: int) -> int:
        """One holding register (function 3, count 1)."""
        with self._io:
            rr = self._request(
                "reading",
                "the read of",
                address,
                lambda: self.client.read_holding_registers(address, count=1, device_id=self.unit),
            )
        return int(rr.registers[0])

    def _write(self, address: int, values: list[int]) -> None:
        """Consecutive registers from ``address``, one request each (function 6)."""
        with self._io:  # the whole command at once: a stop never lands inside a grip
            for i, value in enumerate(values):
                a, v = address + i, int(value)
                self._request(
                    "writing",
                    "the write to",
                    a,
                    lambda a=a, v=v: self.client.write_register(a, v, device_id=self.unit),
                )

    def _request(self, doing: str, refused: str, address: int, send: Callable[[], Any]) -> Any:
        """One Modbus request (the caller holds ``_io``): a failed one marks the link dead,
        a refused one is a RigFault of its own."""
        from pymodbus.exceptions import ModbusException

        self._alive()
        try:
            rr = send()
        except (ModbusException, OSError) as exc:
            self.dead = f"gripper at {self.where}: {doing} register {address} failed: {exc}"
            raise RigFault(self.dead) from None
        if rr.isError():
            raise RigFault(
                f"gripper at {self.where}: the device refused {refused} register {address}: {rr}"
            )
        return rr

    def _alive(self) -> None:
        if self.dead is not None:
            raise RigFault(f"not sent: {self.dead}")

    def _read_state(self) -> dict[int, int]:
        # The status and the one width this gripper reports (with or without the fingertip
        # offset): the Compute Box answers one register per request, and each reply costs
        # the control cycle its latency (three reads at 20 ms replies made a 66 ms cycle).
        width = reg.ACTUAL_WIDTH_WITH_OFFSET if self.use_fingertip_offset else reg.ACTUAL_WIDTH
        values = {a: self._read(a) for a in (reg.STATUS, width)}
        values[reg.FINGERTIP_OFFSET] = self._offset_raw
        return values

    def widths(self) -> tuple[float, float]:
        """Both widths now (m): between the aluminium fingers, and with the fingertip offset
        (two requests; the control loop's :meth:`poll` reads only the one it reports)."""
        return (
            int(self._read(reg.ACTUAL_WIDTH)) / 10000.0,
            reg.to_signed(int(self._read(reg.ACTUAL_WIDTH_WITH_OFFSET))) / 10000.0,
        )

    # ------------------------------------------------------------------ polling

    def poll(self) -> RGStatus:
        """Read the state registers (with the poller: take its latest read); send a queued
        grip once the gripper is no longer busy."""
        if self.client is None:
            raise RigFault(f"gripper at {self.where}: not connected")
        if self._poller is not None:
            if self.dead is not None:  # the poller's request failed: that is the fault
                raise RigFault(self.dead)
            if self._refused is not None:
                raise RigFault(self._refused)
            age = self.clock.now() - self._t_status
            if age > self.stale_after:
                raise RigFault(
                    f"gripper at {self.where}: no state read for {age:.1f} s (limit "
                    f"{self.stale_after:.1f} s; the Compute Box stopped answering?)"
                )
        else:
            self.status = RGStatus(self._read_state())
            self._t_status = self.clock.now()
        assert self.status is not None
        if self._pending is not None and self._fresh() and not self.status.busy:
            self._send(reg.TARGET_FORCE, list(self._pending))
            self._pending = None
            self._t_cmd = self.clock.now()  # after the hand-over: see _poll_loop
        return self.status

    def _fresh(self) -> bool:
        """Whether the status held was read after the last command was sent."""
        return self._t_status >= self._t_cmd

    def health(self) -> str | None:
        """The gripper's safety state, or None when it can move."""
        return self.status.safety_message() if self.status is not None else None

    # ------------------------------------------------------------------ Gripper protocol

    def move(self, width: float, force: float) -> None:
        """Start moving the jaws to ``width`` m with at most ``force`` N (clamped to the gripper's range)."""
        w = min(max(float(width), 0.0), self.max_width)
        f = min(max(float(force), 0.0), self.max_force)
        if w != width or f != force:
            self.warnings.append(f"gripper move({width}, {force}) clamped to ({w}, {f})")
        cmd = reg.CMD_GRIP_WITH_OFFSET if self.use_fingertip_offset else reg.CMD_GRIP
        values = (round(f * 10.0), round(w * 10000.0), cmd)
        self._force = f
        status = self.status if self.status is not None else self.poll()
        if status.busy:
            self._send(reg.CONTROL, [reg.CMD_STOP])
            self._pending = values
        else:
            self._send(reg.TARGET_FORCE, list(values))
            self._pending = None
        self._t_cmd = self.clock.now()  # after the hand-over: see _poll_loop
        if self._poller is None:
            self._t_status = -1e9  # the next state() reads fresh registers

    def stop(self) -> None:
        """Stop the jaws where they are (and drop a queued grip)."""
        self._pending = None
        with self._outbox_lock:
            self._outbox.clear()  # a grip handed to the poller and not sent yet never is
        self._write(reg.CONTROL, [reg.CMD_STOP])  # at once, from the caller (the fault path)
        if self._poller is None:
            self._t_status = -1e9
        else:
            self._t_cmd = self.clock.now()  # no read from before the stop is trusted

    def state(self) -> GraspState:
        """Width, busy and grasp detection (registers read at most every ``max_age`` s)."""
        if self._poller is None and (
            self.status is None or self.clock.now() - self._t_status > self.max_age
        ):
            self.poll()
        s = self.status
        assert s is not None
        width = s.width_with_offset if self.use_fingertip_offset else s.width
        in_grace = self.clock.now() - self._t_cmd < self.busy_grace
        busy = (
            s.busy
            or self._pending is not None
            or bool(self._outbox)  # handed to the poller, not sent yet
            or (in_grace and not s.grip_detected)
            or not self._fresh()  # the poller's latest read began before the last command
        )
        held = s.grip_detected and width > self.empty_width
        return GraspState(
            width=width, busy=busy, grasp_detected=held, force=self._force if held else 0.0
        )
