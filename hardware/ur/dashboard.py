"""The controller's dashboard server (port 29999) as the stop that needs no RTDE link.

When the RTDE link cannot carry a stop (it dropped, or the controller stopped
answering on it), reconnecting to send one would upload a new control program,
one without the config's TCP, payload and RTDE watchdog. The dashboard server is
another TCP service of the controller: its ``stop`` ends the running program,
and the arm with it, without starting anything. :func:`dashboard_stop` sends it
through ur_rtde's own ``DashboardClient``, bounded in time whatever the link does.
"""

from __future__ import annotations

import threading
from collections.abc import Callable
from typing import Any

__all__ = ["DASHBOARD_PORT", "dashboard_stop"]

#: The dashboard server's port on every UR controller.
DASHBOARD_PORT = 29999


def dashboard_stop(
    ip: str, timeout: float = 1.0, *, client: Callable[[str], Any] | None = None
) -> str:
    """Stop the controller's running program through its dashboard server.

    Returns what happened, in words, for the run's fault record: ``"stopped"``, or
    why it could not be sent. Never raises, and returns within about ``timeout``
    seconds (the client's calls run on a daemon thread; a controller that accepts
    the connection and never answers leaves that thread behind). ``client`` builds
    the dashboard client (default: ur_rtde's ``DashboardClient``).
    """
    box: list[str] = []

    def send() -> None:
        try:
            if client is None:
                import dashboard_client

                d = dashboard_client.DashboardClient(ip)
            else:
                d = client(ip)
            d.connect(int(max(timeout, 0.1) * 1000))
            try:
                d.stop()
                box.append("stopped")
            finally:
                d.disconnect()
        except Exception as exc:  # noqa: BLE001 - reported in words, on the way out
            box.append(f"not sent: {type(exc).__name__}: {exc}")

    thread = threading.Thread(target=send, name="ur-dashboard-stop", daemon=True)
    thread.start()
    thread.join(timeout)
    if box:
        return box[0]
    return f"not sent: the dashboard server at {ip}:{DASHBOARD_PORT} did not answer within {timeout:g} s"
