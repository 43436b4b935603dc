"""An RG6 behind a Compute Box, emulated at the wire: pymodbus's own Modbus TCP server.

For tests (a real protocol exchange on loopback, not a mock of our client) and
for users without a gripper::

    python -m hardware.onrobot.sim_server --port 5020          # then gripper.port: 5020

The register map here is written from OnRobot's RG2/RG6 Modbus TCP numbers on
its own, not imported from the client's :mod:`hardware.onrobot.registers`, so a
wrong address or command code in the client fails against it. As a Compute Box
does, the server

* answers only what the device accepts: reading one holding register (function
  3, count 1) of the state registers, writing one (function 6) of the command
  registers; any other request gets no reply at all (the client times out);
* serves one client at a time: a second connection is closed at once;
* can delay each reply (``reply_delay``, seconds; 0 by default: the device's
  own latency is not modelled).

:class:`RGRegisterModel` moves the jaws in time: a grip command drives the
width towards the target at ``speed``; the busy bit is set while moving; a
grip command while busy is ignored (as the vendor documents); stop halts the
jaws; an object of ``object_width`` between the fingertips stops a closing
motion at its width and sets the grip-detected bit. The model's fingertip
arithmetic is an assumption (width with offset = width between the aluminium
fingers minus twice the offset).
"""

from __future__ import annotations

import argparse
import asyncio
import threading
import time
from collections.abc import Callable
from typing import Any

from hardware.onrobot.grip_logic import grip_detected

__all__ = ["RGRegisterModel", "RGSimServer", "main", "DEVICE_ADDRESS"]

#: The Compute Box's Modbus device address for the gripper (OnRobot: 65, 0x41).
DEVICE_ADDRESS = 65
# Command registers (write): target force (1/10 N), target width (1/10 mm), control.
_TARGET_FORCE, _TARGET_WIDTH, _CONTROL = 0, 1, 2
# State registers (read): fingertip offset, depth, relative depth, width, status, width
# with the fingertip offset (1/10 mm; status a bit field).
_FINGERTIP_OFFSET, _DEPTH, _RELATIVE_DEPTH = 258, 263, 264
_WIDTH, _STATUS, _WIDTH_WITH_OFFSET = 267, 268, 275
_READABLE = frozenset(
    {_FINGERTIP_OFFSET, _DEPTH, _RELATIVE_DEPTH, _WIDTH, _STATUS, _WIDTH_WITH_OFFSET}
)
_WRITABLE = frozenset({_TARGET_FORCE, _TARGET_WIDTH, _CONTROL})
# Control codes and status bits.
_GRIP, _STOP, _GRIP_WITH_OFFSET = 0x0001, 0x0008, 0x0010
_BUSY, _GRIP_DETECTED = 0x0001, 0x0002
#: Safety circuit 1 triggered (status bit 3): no motion until power-cycled.
S1_TRIGGERED = 0x0008
#: model -> (max width 1/10 mm, max force 1/10 N).
_LIMITS = {"rg2": (1100, 400), "rg6": (1600, 1200)}


class RGRegisterModel:
    """The RG6's registers and jaw motion, as a plain object (thread-safe through ``lock``)."""

    def __init__(
        self,
        model: str = "rg6",
        *,
        speed: float = 0.16,
        width: float | None = None,
        fingertip_offset: float = 0.0,
        object_width: float | None = None,
        time_fn: Callable[[], float] = time.monotonic,
    ) -> None:
        max_w, max_f = _LIMITS[model]
        self.max_width = max_w / 10000.0
        self.max_force = max_f / 10.0
        self.speed = speed
        self.fingertip_offset = fingertip_offset
        self.width = self.max_width if width is None else width  # between the aluminium fingers, m
        self.target = self.width
        self.force = 0.0
        self.busy = False
        self.grip = False
        self.safety_bits = 0
        self.object_width = object_width
        self.time_fn = time_fn
        self.commands: list[tuple[int, int, int]] = []
        self.lock = threading.Lock()
        self._t = time_fn()

    def trigger_safety(self, bits: int = S1_TRIGGERED) -> None:
        """Trip a safety circuit: the gripper stops and will not move again."""
        self.update()
        self.safety_bits |= bits
        self.busy = False
        self.target = self.width

    def command(self, control: int, force_reg: int, width_reg: int) -> None:
        """Apply a write of the control register with the current target force and width."""
        self.update()
        self.commands.append((control, force_reg, width_reg))
        if self.safety_bits:
            return
        if control == _STOP:
            self.stop_jaws()
            return
        if control not in (_GRIP, _GRIP_WITH_OFFSET) or self.busy:
            return
        w = width_reg / 10000.0
        if control == _GRIP_WITH_OFFSET:
            w += 2.0 * self.fingertip_offset
        self.target = min(max(w, 0.0), self.max_width)
        self.force = min(force_reg / 10.0, self.max_force)
        self.start_jaws()

    def start_jaws(self) -> None:
        """Start the jaws towards :attr:`target` with :attr:`force` (a grip command's effect)."""
        self.grip = False
        self.busy = abs(self.target - self.width) > 1e-6

    def stop_jaws(self) -> None:
        """Halt the jaws where they are (the stop command's effect)."""
        self.target = self.width
        self.busy = False

    def update(self, now: float | None = None) -> None:
        """Move the jaws to time ``now``."""
        now = self.time_fn() if now is None else now
        dt, self._t = max(0.0, now - self._t), now
        if not self.busy:
            return
        step = self.speed * dt
        closing = self.target < self.width
        if closing:
            before = self.width_at(self.width)
            self.width = max(self.target, self.width - step)
            obj = self.object_width
            if (
                obj is not None
                and self.width_at(self.target) < obj <= before + 1e-9
                and self.width_at(self.width) <= obj
            ):
                self.width = self.object_width + 2.0 * self.fingertip_offset
                self.busy = False
                self.grip = grip_detected(self.width, self.target, moving=False)
                return
        else:
            self.width = min(self.target, self.width + step)
        if abs(self.width - self.target) < 1e-9:
            self.busy = False

    def width_at(self, inner: float) -> float:
        """Fingertip width for an inner width."""
        return inner - 2.0 * self.fingertip_offset

    def registers(self) -> dict[int, int]:
        """The state registers' current values."""
        status = (_BUSY if self.busy else 0) | (_GRIP_DETECTED if self.grip else 0)
        return {
            _FINGERTIP_OFFSET: round(self.fingertip_offset * 10000.0) & 0xFFFF,
            _DEPTH: 0,
            _RELATIVE_DEPTH: 0,
            _WIDTH: round(self.width * 10000.0),
            _STATUS: status | self.safety_bits,
            _WIDTH_WITH_OFFSET: round(self.width_at(self.width) * 10000.0) & 0xFFFF,
        }


def accepted(function_code: int, address: int, count: int) -> bool:
    """Whether the Compute Box answers this request (else it gives no reply)."""
    if function_code == 3:
        return count == 1 and address in _READABLE
    if function_code == 6:
        return address in _WRITABLE
    return False


class RGSimServer:
    """Serves an :class:`RGRegisterModel` over Modbus TCP (pymodbus's server) from a background thread.

    ``port=0`` picks a free port; :attr:`port` is the real one after :meth:`start`.
    Use as a context manager or call :meth:`start` / :meth:`stop`. ``unanswered``
    counts the requests the device gave no reply to, ``refused`` the connections
    it closed because another client held it.
    """

    def __init__(
        self,
        host: str = "127.0.0.1",
        port: int = 0,
        unit: int = DEVICE_ADDRESS,
        model: RGRegisterModel | None = None,
        *,
        reply_delay: float = 0.0,
    ) -> None:
        self.host = host
        self.port = port
        self.unit = unit
        self.model = model or RGRegisterModel()
        self.reply_delay = float(reply_delay)
        self.requests = 0
        self.unanswered = 0
        self.refused = 0
        self.clients = 0
        self._loop: asyncio.AbstractEventLoop | None = None
        self._thread: threading.Thread | None = None
        self._ready = threading.Event()
        self._stopped: asyncio.Event | None = None
        self._error: BaseException | None = None

    async def _action(
        self,
        function_code: int,
        start_address: int,
        address: int,
        count: int,
        registers: list[int],
        set_values: list[int] | list[bool] | None,
    ) -> None:
        m = self.model
        with m.lock:
            self.requests += 1
            if set_values:
                cur = {a: registers[a - start_address] for a in sorted(_WRITABLE)}
                for i, v in enumerate(set_values):
                    cur[address + i] = int(v)
                if address == _CONTROL:
                    m.command(cur[_CONTROL], cur[_TARGET_FORCE], cur[_TARGET_WIDTH])
            m.update()
            for a, v in m.registers().items():
                registers[a - start_address] = v
        return None

    def _device(self) -> Any:
        from pymodbus.simulator import DataType, SimData, SimDevice

        return SimDevice(
            id=self.unit,
            simdata=[
                SimData(_TARGET_FORCE, count=3, values=0, datatype=DataType.REGISTERS),
                SimData(256, count=24, values=0, datatype=DataType.REGISTERS, readonly=True),
            ],
            action=self._action,
        )

    def _server(self) -> Any:
        """pymodbus's TCP server, with the Compute Box's policy in its request handler."""
        from pymodbus.server import ModbusTcpServer
        from pymodbus.server.requesthandler import ServerRequestHandler

        owner = self

        class ComputeBoxHandler(ServerRequestHandler):
            held = False

            def callback_connected(self) -> None:
                super().callback_connected()
                if owner.clients >= 1:  # the device takes one client at a time
                    owner.refused += 1
                    self.transport.close()
                    return
                owner.clients += 1
                self.held = True

            def callback_disconnected(self, exc: Exception | None) -> None:
                if self.held:
                    owner.clients -= 1
                    self.held = False
                super().callback_disconnected(exc)

            async def handle_request(self, *args: Any) -> None:
                # pymodbus up to 3.16.2 calls handle_request() and reads last_pdu;
                # 3.16.3 passes (pdu, addr).
                pdu = args[0] if args else self.last_pdu
                if pdu is None:
                    return
                count = int(getattr(pdu, "count", 1) or 1)
                if not accepted(pdu.function_code, int(pdu.address), count):
                    owner.unanswered += 1
                    return  # no reply: the client times out
                if owner.reply_delay > 0:
                    await asyncio.sleep(owner.reply_delay)
                await super().handle_request(*args)

        class ComputeBoxServer(ModbusTcpServer):
            def callback_new_connection(self) -> ComputeBoxHandler:
                return ComputeBoxHandler(
                    self, self.trace_packet, self.trace_pdu, self.trace_connect
                )

        return ComputeBoxServer(self._device(), address=(self.host, self.port))

    async def _serve(self) -> None:
        self._stopped = asyncio.Event()
        server = self._server()
        await server.serve_forever(background=True)
        try:
            self.port = server.transport.sockets[0].getsockname()[1]
            self._ready.set()
            await self._stopped.wait()
        finally:
            await server.shutdown()

    def _run(self) -> None:
        self._loop = asyncio.new_event_loop()
        try:
            self._loop.run_until_complete(self._serve())
        except BaseException as exc:  # reported to start()
            self._error = exc
            self._ready.set()
        finally:
            self._loop.close()

    def start(self, timeout: float = 5.0) -> RGSimServer:
        """Start serving; returns self once the port is bound (RuntimeError if it cannot be)."""
        self._thread = threading.Thread(target=self._run, name="rg6-sim-server", daemon=True)
        self._thread.start()
        if not self._ready.wait(timeout):
            raise RuntimeError(f"the RG6 sim server did not start within {timeout} s")
        if self._error is not None:
            raise RuntimeError(
                f"the RG6 sim server could not listen on {self.host}:{self.port}: {self._error}"
            )
        return self

    def stop(self) -> None:
        """Stop serving and join the thread."""
        if self._loop is not None and self._stopped is not None and self._thread is not None:
            if self._thread.is_alive():
                self._loop.call_soon_threadsafe(self._stopped.set)
            self._thread.join(timeout=5.0)
        self._thread = None

    def __enter__(self) -> RGSimServer:
        return self.start()

    def __exit__(self, *exc: object) -> None:
        self.stop()


def main(argv: list[str] | None = None) -> int:
    """Serve a simulated RG6 on Modbus TCP until Ctrl-C."""
    ap = argparse.ArgumentParser(
        prog="python -m hardware.onrobot.sim_server", description=main.__doc__
    )
    ap.add_argument("--host", default="127.0.0.1", help="address to listen on (default 127.0.0.1)")
    ap.add_argument(
        "--port",
        type=int,
        default=5020,
        help="TCP port (default 5020; the real Compute Box uses 502)",
    )
    ap.add_argument(
        "--unit", type=int, default=DEVICE_ADDRESS, help="Modbus device address (default 65)"
    )
    ap.add_argument(
        "--object-width",
        type=float,
        default=None,
        help="width (m) of an object between the fingers",
    )
    args = ap.parse_args(argv)
    server = RGSimServer(
        args.host, args.port, args.unit, RGRegisterModel(object_width=args.object_width)
    )
    try:
        server.start()
    except RuntimeError as exc:
        print(f"error: {exc}")
        return 3
    print(f"simulated RG6 on {server.host}:{server.port}, device {server.unit}; Ctrl-C to stop")
    try:
        while True:
            time.sleep(1.0)
    except KeyboardInterrupt:
        pass
    finally:
        server.stop()
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
