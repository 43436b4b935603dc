"""An arm under the shipped config's safety envelope that is at once where it is sent.

For unit tests of the safety layer and of planning inside it: no physics, the
joints follow every accepted command instantly, the TCP is their forward
kinematics with the config's tool.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

from behaviours import geometry as geo
from hardware import kinematics as kin
from hardware.interfaces import MotionState, Pose
from hardware.real_rig import envelope_for
from hardware.rig_config import load_rig_config

CONFIG = load_rig_config(Path(__file__).resolve().parents[1] / "configs" / "ur10e_airskin.yaml")
ENVELOPE = envelope_for(CONFIG)
LIM = ENVELOPE.limits
HOME = np.array(CONFIG.workspace.home_q)
DOWN = tuple(float(v) for v in geo.probe_down_quat((0.0, -1.0)))  # tool pointing down
LATERAL = tuple(float(v) for v in geo.lateral_grasp_quat((0.0, 1.0)))  # tool along +y


def tcp_of(q: np.ndarray) -> Pose:
    p, quat = kin.matrix_to_pose(ENVELOPE.tcp(q)[0])
    return Pose(tuple(float(v) for v in p), tuple(float(v) for v in quat))


class RecordingArm:
    """An Arm that records what reaches it and is at once where it was sent."""

    def __init__(self, q: np.ndarray = HOME) -> None:
        self.q = np.asarray(q, dtype=float)
        self.sent: list[tuple] = []
        self.stops: list[float] = []
        self.moving = False
        self.arrive_after: int | None = None
        self._left: int | None = None
        self._id = 100

    def tcp_pose(self) -> Pose:
        return tcp_of(self.q)

    def joint_positions(self) -> np.ndarray:
        return self.q

    def move_linear(self, target: Pose, speed: float, accel: float) -> int:
        self.sent.append(("L", target, speed, accel))
        T = kin.pose_to_matrix(target.xyz, target.q) @ ENVELOPE.tool_inv
        self.q = kin.ik(T, q_near=self.q)
        self.moving = True
        self._left = self.arrive_after
        self._id += 1
        return self._id

    def move_joints(self, q, speed, accel) -> int:
        self.sent.append(("J", tuple(q), speed, accel))
        self.q = np.asarray(q, dtype=float)
        self.moving = True
        self._left = self.arrive_after
        self._id += 1
        return self._id

    def stop(self, decel: float = 2.0) -> None:
        self.stops.append(decel)
        self.moving = False

    def motion(self) -> MotionState:
        """Moving after a command: for ever, or for ``arrive_after`` polls."""
        if self.moving and self._left is not None:
            self._left -= 1
            if self._left < 0:
                self.moving = False
        return MotionState(
            moving=self.moving, progress=0.5 if self.moving else 1.0, command_id=self._id
        )

    def reachable(self, target) -> bool:
        return True


def at(xyz: tuple[float, float, float], quat=DOWN) -> RecordingArm:
    """A recording arm whose TCP is at ``xyz`` (solved from home)."""
    T = kin.pose_to_matrix(np.array(xyz), np.array(quat)) @ ENVELOPE.tool_inv
    return RecordingArm(kin.ik(T, q_near=HOME))
