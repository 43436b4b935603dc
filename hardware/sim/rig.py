"""SimRig: the PyBullet rig that implements :class:`hardware.interfaces.Rig`.

One physics client per rig (DIRECT by default, the GUI on request). The world
is the arena (table, basket), the UR10e multibody with skin pads and gripper,
and the scene's objects. ``advance(dt)`` moves the rig clock by exactly
``dt`` and runs as many fixed physics substeps (``rates.physics_hz``, 150 Hz by
default) as fit in the elapsed rig time, so the physics never runs ahead of
the clock and lags it by less than one substep. Around every substep the arm
sets its joint targets, and the skin, F/T sensor and gripper read the robot's
contact points; the skin samples at ``rates.skin_hz`` and the F/T sensor at
``rates.ft_hz`` of rig time, whatever the caller's tick rate.

``reset(scene)`` rebuilds the world in the same client (``resetSimulation``)
so that a run after a reset is the same as a run on a fresh rig with that
scene and seed, and a long campaign reuses one process without leaks. The
components (``arm``, ``skin``, ``ft``, ``gripper``) are new objects after a
reset: take them from the rig again (the runner does, at every setup).
"""

from __future__ import annotations

import math
import os
import sys
import time
from typing import Any

import numpy as np

from hardware.body import BodyModel
from hardware.clock import SimClock
from hardware.interfaces import RigFault, Workspace
from hardware.safe_arm import SafeArm
from hardware.safety import Envelope, SafetyLimits, tool_matrix
from hardware.sim import gripper as G
from hardware.sim.arena import BASKET, ROBOT_BASE_RADIUS, TABLE, build_arena
from hardware.sim.ft import SimForceTorque
from hardware.sim.gripper import SimGripper
from hardware.sim.objects import OBJECT_TYPES, object_outline, spawn_object
from hardware.sim.robot import FINGER_JOINTS, TOOL_LINK, SimArm, build_robot
from hardware.sim.scene import Scene
from hardware.sim.skin import PAD_LINKS, PADS, SimSkin
from hardware.transforms import pose_matrix

__all__ = [
    "SimRig",
    "HOME_Q",
    "STRETCHED_UP_Q",
    "STRETCHED_DOWN_Q",
    "stretched_q",
    "SIM_WORKSPACE",
    "sim_envelope",
]

#: Home: elbow up, tool pointing down above the table in front of the robot.
HOME_Q = (-math.pi / 2, -1.9, 1.9, -1.571, -1.571, 0.0)


#: The recording camera (``render``): behind and above the table's far right corner.
CAMERA_EYE = (1.7, -0.9, 1.6)
CAMERA_TARGET = (0.0, 0.55, 0.15)
CAMERA_FOV_DEG = 50.0
#: The arm's colour in recordings (a grey-blue that stands out from the white table).
ARM_RGBA = (0.45, 0.52, 0.62, 1.0)


def stretched_q(pan: float = 0.0, tilt: float = 0.5, elbow: float = 0.10) -> tuple[float, ...]:
    """The rough scan's stretched posture (docs/sim.md): joint angles for a pan and a tilt.

    The arm points along +y turned by ``pan`` (rad, counter-clockwise from above),
    the upper arm is raised by ``tilt`` (rad above horizontal), the elbow bends by
    ``elbow`` (slightly, to stay off the straight-arm singularity), the wrist
    continues the forearm's line with wrist 2 on top, and the tool points forward
    with the jaw axis vertical. Descending = lowering ``tilt``: the whole
    underside of the arm approaches the table (tilt 0.05: every downward pad
    about 10 cm above the table).
    """
    return (-math.pi / 2 + pan, -tilt, elbow, tilt - elbow - math.pi, -math.pi / 2, math.pi)


#: The stretched posture raised above the objects (tilt 0.5 rad), pointing along +y.
STRETCHED_UP_Q = stretched_q(0.0, 0.50)
#: The stretched posture lowered to the safety height (tilt 0.05 rad).
STRETCHED_DOWN_Q = stretched_q(0.0, 0.05)


def _jittered(scene: Scene, rng: np.random.Generator) -> list[tuple[float, float, float]]:
    """Each object's spawn pose (x, y, yaw_deg): nominal plus the scene's seeded placement jitter.

    Gaussian offsets of ``placement_jitter`` standard deviations (``xy`` m per axis,
    ``yaw_deg``), cut at 2.5 sigma; three draws per object whatever the sizes, so
    the streams of later objects do not depend on an earlier object's jitter.
    """
    sd_xy = float(scene.placement_jitter.get("xy", 0.0))
    sd_yaw = float(scene.placement_jitter.get("yaw_deg", 0.0))
    out = []
    for spec in scene.objects:
        d = np.clip(rng.normal(size=3), -2.5, 2.5)
        out.append(
            (
                float(spec.xy[0]) + sd_xy * float(d[0]),
                float(spec.xy[1]) + sd_xy * float(d[1]),
                float(spec.yaw_deg) + sd_yaw * float(d[2]),
            )
        )
    return out


#: Constraint-solver iterations per substep, and while the fingers touch an object.
SOLVER_ITERATIONS = 15
SOLVER_ITERATIONS_GRASP = 50

#: The task geometry the simulated arena provides (``rig.workspace``).
SIM_WORKSPACE = Workspace(
    table_z=TABLE.z,
    safety_clearance=0.10,
    x_range=(-0.40, 0.40),
    y_range=(0.25, 0.95),
    basket_xy=BASKET.center,
    basket_drop_z=0.45,
    basket_size=(BASKET.inner[0] + 2 * BASKET.wall, BASKET.inner[1] + 2 * BASKET.wall),
    home_q=HOME_Q,
)


def sim_envelope(limits: SafetyLimits) -> Envelope:
    """The safety envelope of the simulated arm: ``limits`` over its own body, pads and gripper."""
    return Envelope(
        limits,
        tool=tool_matrix(G.TCP_OFFSET),
        body=BodyModel(PADS, max_width=G.MAX_WIDTH),
    )


def _has_display() -> bool:
    return bool(os.environ.get("DISPLAY") or os.environ.get("WAYLAND_DISPLAY"))


class SimRig:
    """The simulated UR10e rig: arm, skin, wrist F/T, gripper, clock, arena and objects.

    ``scene`` defaults to :meth:`Scene.default` (the can at (0, 0.6)); ``gui``
    opens the PyBullet window (then ``realtime`` paces the run to that many
    times real time, None for as fast as possible).

    The arm sits behind the safety layer, as the real one does: ``arm`` is a
    :class:`~hardware.safe_arm.SafeArm` over the simulated arm (``raw_arm``) with
    ``limits`` (default: the shipped real-robot config's) on the simulated
    body, or with an explicit ``envelope``. ``limits=None`` and no envelope
    runs without one (research only: ``bt-blind run --no-safety``).
    """

    name = "sim"

    def __init__(
        self,
        scene: Scene | None = None,
        gui: bool = False,
        realtime: float | None = 1.0,
        *,
        limits: SafetyLimits | None = SafetyLimits(),  # noqa: B008 - frozen, shared safely
        envelope: Envelope | None = None,
    ) -> None:
        import pybullet as p

        if envelope is None and limits is not None:
            envelope = sim_envelope(limits)
        self.envelope: Envelope | None = envelope

        self._p = p
        self.gui = bool(gui)
        self.realtime = realtime if self.gui else None
        self.scene = scene if scene is not None else Scene.default()
        self.clock = SimClock()
        self.workspace = Workspace(
            **{f: getattr(SIM_WORKSPACE, f) for f in SIM_WORKSPACE.__dataclass_fields__}
        )
        if self.gui and sys.platform.startswith("linux") and not _has_display():
            # pybullet would print "cannot connect to X server" and end the whole process
            raise RigFault(
                "the PyBullet GUI needs a display (DISPLAY is not set); run without --gui"
            )
        try:
            self._client = p.connect(p.GUI if self.gui else p.DIRECT)
        except Exception as exc:  # pybullet raises a bare error when no display is available
            raise RigFault(
                f"cannot start the PyBullet {'GUI' if self.gui else 'DIRECT'} client: {exc}"
            ) from exc
        if self._client < 0:
            raise RigFault("cannot start the PyBullet client (is a display available for --gui?)")
        self._closed = False
        if self.gui:
            p.configureDebugVisualizer(p.COV_ENABLE_GUI, 0, physicsClientId=self._client)
            p.resetDebugVisualizerCamera(
                cameraDistance=2.2,
                cameraYaw=-140.0,
                cameraPitch=-30.0,
                cameraTargetPosition=[0.0, 0.45, 0.1],
                physicsClientId=self._client,
            )
        self._build(self.scene)

    # ------------------------------------------------------------------ world

    def _build(self, scene: Scene) -> None:
        p, c = self._p, self._client
        self.scene = scene
        rates = scene.rates
        self._hz = float(rates["physics_hz"])
        self._h = 1.0 / self._hz
        if self.gui:
            p.configureDebugVisualizer(p.COV_ENABLE_RENDERING, 0, physicsClientId=c)
        p.resetSimulation(physicsClientId=c)
        p.setGravity(0.0, 0.0, -9.81, physicsClientId=c)
        p.setPhysicsEngineParameter(
            fixedTimeStep=self._h,
            numSubSteps=0,
            numSolverIterations=SOLVER_ITERATIONS,
            solverResidualThreshold=1e-4,
            deterministicOverlappingPairs=1,
            physicsClientId=c,
        )
        self._arena = build_arena(
            c, float(scene.friction), visual=self.gui, table_z=float(scene.table_z)
        )
        self.robot = build_robot(p, c, np.asarray(HOME_Q), visual=self.gui)
        seeds = np.random.SeedSequence(int(scene.seed)).spawn(3)
        self._objects: list[tuple[str, int]] = []
        self._coms: list[tuple[float, float, float]] = []
        self.placements: list[tuple[float, float, float]] = []
        for spec, (x, y, yaw) in zip(
            scene.objects, _jittered(scene, np.random.default_rng(seeds[2])), strict=True
        ):
            otype = OBJECT_TYPES[spec.type]
            com = otype.com_filled(float(scene.fidelity["stone_fill"]))
            body = spawn_object(
                c, otype, (x, y), yaw, table_z=TABLE.z + scene.table_z, visual=self.gui, com=com
            )
            self._coms.append(com)
            scale = float(scene.fidelity["object_mass_scale"])
            if scale != 1.0:
                info = p.getDynamicsInfo(body, -1, physicsClientId=c)
                p.changeDynamics(
                    body,
                    -1,
                    mass=info[0] * scale,
                    localInertiaDiagonal=[v * scale for v in info[2]],
                    physicsClientId=c,
                )
            self._objects.append((spec.type, body))
            self.placements.append((x, y, yaw))
        if self.gui:
            p.configureDebugVisualizer(p.COV_ENABLE_RENDERING, 1, physicsClientId=c)

        body = self.robot.body
        self.clock.reset()
        self._time_ns = 0
        self._steps = 0
        self._had_contacts = False
        self._fine = False
        self._skin_n = 0
        self._ft_n = 0
        fid = scene.fidelity
        for j in FINGER_JOINTS:
            p.changeDynamics(
                self.robot.body, j, lateralFriction=float(fid["finger_friction"]), physicsClientId=c
            )
        self.raw_arm = SimArm(
            p, c, self.robot, self.clock.now, stop_latency=float(fid["stop_latency_s"])
        )
        self._link_cache: dict[int, Any] = {}  # frames, inverses and raw states by key
        self._painted: Scene | None = None  # the recording colours, set again on every build
        self.skin = SimSkin(
            {name: self.robot.link_index[name] for name in PAD_LINKS},
            self._link_matrix,
            np.random.default_rng(seeds[0]),
            float(scene.noise["skin"]),
            scene.detector,
            scene.faults,
            self.clock.now,
            link_inverse=self._link_inverse,
            fidelity=fid,
        )
        self.skin.set_period(1.0 / float(rates["skin_hz"]))
        self.ft = SimForceTorque(
            {TOOL_LINK, *FINGER_JOINTS},
            lambda: self._link_matrix(TOOL_LINK),
            np.random.default_rng(seeds[1]),
            scene.noise,
            scene.faults,
            fid,
            period=1.0 / float(rates["ft_hz"]),
            moving=self.raw_arm.commanded,
            flange_frame=self._flange_frame,
        )
        self.arm: SimArm | SafeArm = (
            self.raw_arm
            if self.envelope is None
            else SafeArm(self.raw_arm, envelope=self.envelope, ft=self.ft, clock=self.clock)
        )
        self.gripper = SimGripper(p, c, body, FINGER_JOINTS, self.clock.now)
        self.gripper.set_static_bodies(set(self._arena.values()))
        self._skin_period = 1.0 / float(rates["skin_hz"])
        self._ft_period = 1.0 / float(rates["ft_hz"])
        self._next_skin = self._skin_period
        self._next_ft = self._ft_period
        self._wall0: float | None = None
        self._rig0 = 0.0
        # settle: let the objects come to rest on the table before time starts
        for _ in range(int(0.25 * self._hz)):
            p.stepSimulation(physicsClientId=c)
        self.raw_arm.reset()
        self._link_cache.clear()

    def _set_solver(self, fine: bool) -> None:
        """More solver iterations while the fingers touch an object (a grasp needs them to
        converge; everything else is as good with fewer, and faster)."""
        self._fine = fine
        self._p.setPhysicsEngineParameter(
            numSolverIterations=SOLVER_ITERATIONS_GRASP if fine else SOLVER_ITERATIONS,
            physicsClientId=self._client,
        )

    def _link_matrix(self, link: int) -> np.ndarray:
        """A robot link's world frame (4x4) at the current substep, read once per substep.

        Skin, F/T and the pad footprints all ask for link frames; the physics
        step clears the cache (``_link_cache``), so each link is read from
        PyBullet at most once between two steps whoever asks.
        """
        T = self._link_cache.get(link)
        if T is None:
            T = self._link_cache[link] = self._read_link(link)
        return T

    def _link_inverse(self, link: int) -> np.ndarray:
        """The inverse of :meth:`_link_matrix` (world to link), cached alike."""
        key = -1000 - link
        T = self._link_cache.get(key)
        if T is None:
            T = self._link_cache[key] = np.linalg.inv(self._link_matrix(link))
        return T

    def _link_state(self, link: int) -> tuple:
        """PyBullet's link state (world position and quaternion of the link frame), read
        once per substep like the frames."""
        key = -2000 - link
        s = self._link_cache.get(key)
        if s is None:
            s = self._link_cache[key] = self._p.getLinkState(
                self.robot.body, link, physicsClientId=self._client
            )
        return s

    def _read_link(self, link: int) -> np.ndarray:
        s = self._link_state(link)
        return pose_matrix(s[4], s[5])

    def _flange_frame(self) -> tuple[float, ...]:
        """The flange's origin and z axis (six floats) at the current substep, for the F/T
        sensor: the same numbers as :meth:`_link_matrix`'s, without building the matrix."""
        s = self._link_state(TOOL_LINK)
        (px, py, pz), (x, y, z, w) = s[4], s[5]
        return (px, py, pz, 2 * (x * z + y * w), 2 * (y * z - x * w), 1 - 2 * (x * x + y * y))

    # ------------------------------------------------------------------ time

    def advance(self, dt: float) -> None:
        """Let ``dt`` seconds of rig time pass: the clock moves by exactly ``dt``."""
        if self._closed:
            raise RigFault("the simulated rig is closed")
        dt = float(dt)
        if not math.isfinite(dt) or dt < 0:
            raise ValueError(f"cannot advance the rig by {dt!r} seconds")
        self.clock.advance(dt)
        self._time_ns += round(dt * 1e9)
        target = math.floor(self._time_ns * 1e-9 * self._hz + 1e-6)
        p, c, body = self._p, self._client, self.robot.body
        h = self._h
        arm, skin, ft, grip = self.raw_arm, self.skin, self.ft, self.gripper
        steps, had = self._steps, self._had_contacts
        skin_n, ft_n = self._skin_n, self._ft_n
        links = self._link_cache
        ft.begin_cycle()
        try:
            while steps < target:
                steps += 1
                t_next = steps * h
                arm.control(t_next)
                p.stepSimulation(physicsClientId=c)
                links.clear()
                arm.stepped()
                contacts = p.getContactPoints(bodyA=body, physicsClientId=c)
                if contacts or had:
                    skin.accumulate(contacts)
                    ft.accumulate(contacts)
                    grip.update(contacts)
                    had = bool(contacts)
                    if grip.touching() != self._fine:
                        self._set_solver(not self._fine)
                skin_n += 1
                ft_n += 1
                if t_next >= self._next_ft - 1e-9:
                    ft.sample(ft_n)
                    ft_n = 0
                    self._next_ft += self._ft_period
                if t_next >= self._next_skin - 1e-9:
                    skin.sample(t_next, skin_n)
                    skin_n = 0
                    self._next_skin += self._skin_period
                    arm.check()
        except self._p.error as exc:
            self._steps = steps
            self.safe_stop()
            raise RigFault(f"physics error: {exc}") from exc
        self._steps, self._had_contacts = steps, had
        self._skin_n, self._ft_n = skin_n, ft_n
        skin.moved()
        if self.arm is not self.raw_arm:
            self.arm.poll()  # the safety layer's wrist-force stop
        if self.realtime:
            self._pace()

    def _pace(self) -> None:
        now = time.monotonic()
        if self._wall0 is None:
            self._wall0, self._rig0 = now, self.clock.now()
            return
        ahead = (self.clock.now() - self._rig0) / float(self.realtime) - (now - self._wall0)
        if ahead > 0:
            time.sleep(min(ahead, 0.5))

    # ------------------------------------------------------------------ Rig protocol

    def safe_stop(self) -> None:
        """Hold the arm where it is and the jaws where they are. Never raises."""
        try:
            if not self._closed:
                self.raw_arm.safe_stop()
                self.gripper.stop()
        except Exception:  # noqa: BLE001 - a safe stop must never raise
            pass

    def close(self) -> None:
        """Disconnect the physics client (idempotent)."""
        if not self._closed:
            self._closed = True
            try:
                self._p.disconnect(physicsClientId=self._client)
            except Exception:  # noqa: BLE001 - already gone
                pass

    def __enter__(self) -> SimRig:
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()

    def __del__(self) -> None:
        try:
            self.close()
        except Exception:  # noqa: BLE001
            pass

    def reset(self, scene: Scene | None = None) -> None:
        """Rebuild the world for ``scene`` (default: the current one) in the same client."""
        if self._closed:
            raise RigFault("the simulated rig is closed")
        self._build(scene if scene is not None else self.scene)

    def set_joint_positions(self, q: tuple[float, ...] | np.ndarray) -> None:
        """Teleport the arm to ``q`` at rest and hold it there (tests and experiments only)."""
        qa = np.asarray(q, dtype=float).reshape(6)
        for k in range(6):
            self._p.resetJointState(
                self.robot.body, k, float(qa[k]), 0.0, physicsClientId=self._client
            )
        self.raw_arm.reset()
        self._link_cache.clear()
        self.skin.moved()

    def add_box(
        self,
        half_extents: tuple[float, float, float],
        position: tuple[float, float, float],
        mass: float = 0.2,
        quat: tuple[float, float, float, float] = (0.0, 0.0, 0.0, 1.0),
    ) -> int:
        """Add a plain box body (tests and experiments: a probe object); returns its body id."""
        col = self._p.createCollisionShape(
            self._p.GEOM_BOX, halfExtents=list(half_extents), physicsClientId=self._client
        )
        return self._p.createMultiBody(
            float(mass), col, -1, list(position), list(quat), physicsClientId=self._client
        )

    def object_poses(self) -> list[dict[str, Any]]:
        """Ground truth of every object (tests and experiments only, never behaviours).

        Each entry: ``type``, ``body``, ``position`` (centre of mass), ``quat``,
        ``tilt_deg`` (from upright) and ``in_bin``.
        """
        out = []
        for otype, body in self._objects:
            pos, quat = self._p.getBasePositionAndOrientation(body, physicsClientId=self._client)
            x, y, z, w = quat
            up_z = 1 - 2 * (x * x + y * y)
            out.append(
                {
                    "type": otype,
                    "body": body,
                    "position": tuple(float(v) for v in pos),
                    "quat": tuple(float(v) for v in quat),
                    "tilt_deg": math.degrees(math.acos(max(-1.0, min(1.0, up_z)))),
                    "in_bin": BASKET.contains(pos[0], pos[1], pos[2]),
                }
            )
        return out

    def render(self, width: int = 480, height: int = 360) -> np.ndarray:
        """An RGB picture of the cell (``height x width x 3``, uint8), with no display needed.

        PyBullet's software renderer (TinyRenderer) draws the collision
        shapes from a fixed camera behind the table's far corner; objects get
        their colours. For ``bt-blind run --record``; never read by behaviours.
        """
        p, c = self._p, self._client
        if self._painted is not self.scene:
            for otype, body in self._objects:
                p.changeVisualShape(
                    body, -1, rgbaColor=list(OBJECT_TYPES[otype].rgba), physicsClientId=c
                )
            arm = self.robot.body
            for link in range(-1, p.getNumJoints(arm, physicsClientId=c)):
                p.changeVisualShape(arm, link, rgbaColor=list(ARM_RGBA), physicsClientId=c)
            self._painted = self.scene
        view = p.computeViewMatrix(
            cameraEyePosition=list(CAMERA_EYE),
            cameraTargetPosition=list(CAMERA_TARGET),
            cameraUpVector=[0.0, 0.0, 1.0],
        )
        proj = p.computeProjectionMatrixFOV(CAMERA_FOV_DEG, width / height, 0.05, 10.0)
        w, h, rgba, _depth, _seg = p.getCameraImage(
            int(width),
            int(height),
            view,
            proj,
            renderer=p.ER_TINY_RENDERER,
            physicsClientId=c,
        )
        return np.asarray(rgba, dtype=np.uint8).reshape(h, w, 4)[:, :, :3].copy()

    def truth(self) -> list[dict[str, Any]]:
        """Ground truth for the record (tick log ``truth`` lines, plots), never for behaviours.

        Each object: ``type``, ``xy`` (centre of mass over the table), ``z``,
        ``yaw_deg`` (about the vertical), ``tilt_deg``, ``in_bin`` and its
        ``outline`` seen from above (a counter-clockwise polygon, metres).
        """
        out = []
        for pose, (otype, _body), com in zip(
            self.object_poses(), self._objects, self._coms, strict=True
        ):
            x, y, z, w = pose["quat"]
            yaw = math.degrees(math.atan2(2 * (w * z + x * y), 1 - 2 * (y * y + z * z)))
            outline = object_outline(OBJECT_TYPES[otype], pose["position"], pose["quat"], com=com)
            out.append(
                {
                    "type": otype,
                    "xy": [round(pose["position"][0], 5), round(pose["position"][1], 5)],
                    "z": round(pose["position"][2], 5),
                    "yaw_deg": round(yaw, 2),
                    "tilt_deg": round(pose["tilt_deg"], 2),
                    "in_bin": pose["in_bin"],
                    "outline": [[round(a, 5), round(b, 5)] for a, b in outline],
                }
            )
        return out

    def safety_summary(self) -> dict[str, Any]:
        """The safety layer's counts and violations this run (``enabled`` False without one)."""
        if isinstance(self.arm, SafeArm):
            return {"enabled": True, **self.arm.summary()}
        return {"enabled": False, "commands_checked": 0, "commands_refused": 0, "violations": []}

    def info(self) -> dict[str, Any]:
        """Facts for results: object counts (in the basket, from the physics), scene, seed, timing."""
        poses = self.object_poses()
        return {
            "rig": "sim",
            "objects_total": len(poses),
            "objects_in_bin": sum(1 for o in poses if o["in_bin"]),
            "scene": self.scene.name,
            "scene_source": self.scene.source,
            "seed": int(self.scene.seed),
            "objects": [
                {
                    "type": o["type"],
                    "xy": [round(o["position"][0], 4), round(o["position"][1], 4)],
                    "z": round(o["position"][2], 4),
                    "tilt_deg": round(o["tilt_deg"], 1),
                    "in_bin": o["in_bin"],
                }
                for o in poses
            ],
            "arena": {
                "table": {"x_range": list(TABLE.x_range), "y_range": list(TABLE.y_range)},
                "basket": {"center": list(BASKET.center), "inner": list(BASKET.inner)},
                "base_radius": ROBOT_BASE_RADIUS,
            },
            "physics_hz": self._hz,
            "substeps": self._steps,
            "safety": self.safety_summary(),
            "gripper": {
                "max_width": G.MAX_WIDTH,
                "tcp_offset": G.TCP_OFFSET,
                "effective_width": G.EFFECTIVE_WIDTH,
            },
        }
