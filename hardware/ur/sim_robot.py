"""The simulated UR10e as a UR controller moves it: the robot behind the emulated control script.

:class:`SimRobot` is the :class:`~hardware.ur.control_script.ScriptRobot` of
:mod:`hardware.ur.controller_emulator`: it runs ``movel`` / ``movej`` /
``stopl`` / ``stopj`` on the simulated arm's own trajectory generator, answers
inverse and forward kinematics with the UR10e's closed-form solution, and keeps
the controller's active TCP (``set_tcp``), so poses cross the wire in the frame
the client set, as on the robot. Every call takes the rig's lock (PyBullet is
not thread-safe). The arm here is the robot, not the client's view of it: the
safety envelope stays in the client, as with a real controller.
"""

from __future__ import annotations

import threading
from typing import Any

import numpy as np

from hardware import kinematics as kin
from hardware.interfaces import Pose

__all__ = ["SimRobot", "ur_pose_matrix", "matrix_ur_pose"]


def ur_pose_matrix(pose: list[float] | tuple[float, ...]) -> np.ndarray:
    """A UR pose [x, y, z, rx, ry, rz] (axis-angle) as a 4x4 matrix."""
    p = Pose.from_ur(list(pose))
    return kin.pose_to_matrix(p.xyz, p.q)


def matrix_ur_pose(T: np.ndarray) -> list[float]:
    """A 4x4 matrix as a UR pose."""
    pos, quat = kin.matrix_to_pose(T)
    return Pose(tuple(float(v) for v in pos), tuple(float(v) for v in quat)).to_ur()


class SimRobot:
    """The simulated arm of ``rig`` under a controller: TCP, payload, moves, stops, kinematics."""

    def __init__(self, rig: Any, lock: threading.Lock) -> None:
        """Drive ``rig.raw_arm`` (the arm without the client's safety layer) under ``lock``."""
        from hardware.sim.robot_model import TOOL

        self.rig = rig
        self.lock = lock
        self._sim_tool = TOOL  # the simulated arm's own TCP (between the fingertips)
        self._tcp = np.eye(4)  # the controller's active TCP: the flange until set_tcp
        self._tcp_inv = np.eye(4)
        self._tcp_pose = [0.0] * 6
        self.payload = (0.0, [0.0, 0.0, 0.0])

    # ------------------------------------------------------------------ frames

    def set_tcp(self, pose: list[float]) -> None:
        """``set_tcp``: the flange-to-TCP transform poses are given in from now on."""
        self._tcp = ur_pose_matrix(pose)
        self._tcp_inv = np.linalg.inv(self._tcp)
        self._tcp_pose = [float(v) for v in pose]

    def tcp_offset(self) -> list[float]:
        """The active TCP offset (a UR pose)."""
        return list(self._tcp_pose)

    def set_payload(self, mass: float, cog: list[float]) -> None:
        """``set_payload``: kept and reported (the simulation's gripper has its own mass)."""
        self.payload = (float(mass), [float(v) for v in cog])

    def _sim_target(self, pose: list[float]) -> Pose:
        T = ur_pose_matrix(pose) @ self._tcp_inv @ self._sim_tool
        pos, quat = kin.matrix_to_pose(T)
        return Pose(tuple(float(v) for v in pos), tuple(float(v) for v in quat))

    def tcp_pose(self, q: np.ndarray | None = None) -> list[float]:
        """The active TCP's pose at ``q`` (default: the measured joints)."""
        if q is None:
            with self.lock:
                q = self.rig.raw_arm.joint_positions()
        return matrix_ur_pose(kin.fk(np.asarray(q, dtype=float)) @ self._tcp)

    # ------------------------------------------------------------------ motion

    def _started(self) -> str | None:
        st = self.rig.raw_arm.motion()
        return st.error if (not st.moving and st.error) else None

    def move_linear(self, pose: list[float], speed: float, accel: float) -> str | None:
        """``movel`` to a TCP pose; why the arm refused it, or None."""
        try:
            target = self._sim_target(pose)
        except ValueError as exc:
            return f"invalid pose {pose}: {exc}"
        with self.lock:
            self.rig.raw_arm.move_linear(target, speed, accel)
            return self._started()

    def move_joints(self, q: list[float], speed: float, accel: float) -> str | None:
        """``movej`` to joint angles; why the arm refused it, or None."""
        with self.lock:
            self.rig.raw_arm.move_joints(np.asarray(q, dtype=float), speed, accel)
            return self._started()

    def stop(self, decel: float) -> None:
        """``stopl``: decelerate along the path at ``decel``."""
        with self.lock:
            self.rig.raw_arm.stop(decel)

    def stop_joints(self, decel: float) -> None:
        """``stopj``: decelerate the joints at ``decel`` (the tool leaves a line a little)."""
        with self.lock:
            self.rig.raw_arm.stop(decel, joints=True)

    def halt(self) -> None:
        """Hold where the arm is now (a protective or emergency stop)."""
        with self.lock:
            self.rig.raw_arm.safe_stop()

    def moving(self) -> bool:
        """Whether a motion is in progress."""
        with self.lock:
            return bool(self.rig.raw_arm.motion().moving)

    def steady(self) -> bool:
        """At rest: no motion and the joints still (``is_steady``)."""
        with self.lock:
            arm = self.rig.raw_arm
            return not arm.motion().moving and float(np.max(np.abs(arm.joint_velocities()))) < 1e-3

    # ------------------------------------------------------------------ kinematics, sensor

    def inverse_kinematics(
        self, pose: list[float], q_near: list[float] | None
    ) -> list[float] | None:
        """``get_inverse_kin``: the solution nearest ``q_near`` (default: the present joints)."""
        if q_near is None:
            with self.lock:
                q_near = self.rig.raw_arm.joint_positions().tolist()
        try:
            T = ur_pose_matrix(pose) @ self._tcp_inv
        except ValueError:
            return None
        q = kin.ik(T, q_near=np.asarray(q_near, dtype=float))
        return None if q is None else [float(v) for v in q]

    def forward_kinematics(self, q: list[float] | None, tcp: list[float] | None) -> list[float]:
        """``get_forward_kin``: the TCP pose of ``q`` (default: the present joints)."""
        if q is None:
            with self.lock:
                q = self.rig.raw_arm.joint_positions().tolist()
        tool = self._tcp if tcp is None else ur_pose_matrix(tcp)
        return matrix_ur_pose(kin.fk(np.asarray(q, dtype=float)) @ tool)

    def zero_ft(self) -> None:
        """``zero_ftsensor()`` on the simulated wrist sensor."""
        with self.lock:
            self.rig.ft.zero()
