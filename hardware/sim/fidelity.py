"""Sensor and actuation profiles of the simulated rig: ``realistic`` (the default) and ``ideal``.

A scene's ``profile:`` picks the defaults of its ``noise``, ``faults`` and
``fidelity`` sections; what the scene names itself overrides them. Every
``realistic`` figure has its source in docs/sim.md ("Fidelity: the sensor and
actuation model"): a datasheet, the paper, or a stated assumption where no
source gives the figure (those are what the ``robustness`` campaign sweeps).
``ideal`` is the simulation as it was before the calibrated models: kept for
comparison, never the default of a published figure.

``fidelity`` keys:

* ``ft_filter_s``: time constant (s) of the first-order low-pass the controller
  applies to the wrist wrench (lag of a contact force; the noise keeps its size).
* ``ft_drift``: random-walk drift of the wrist force, N per sqrt(s) per axis
  (torque: ``ft_drift / 20`` N m); zeroing removes what accumulated until then.
* ``ft_zero_exact``: 1 = ``zero()`` removes the noise-free offset (ideal); 0 = it
  takes the present noisy sample, as ``zeroFtSensor`` does, so one sample's noise
  stays in the offset.
* ``ft_tool_mass``: the mass (kg) whose inertial force ``-m a`` the sensor reads
  while the flange accelerates (the controller compensates the payload's weight,
  not its inertia).
* ``skin_latency_s``: from the end of a skin sample to the tree seeing it.
* ``skin_area_ref``: a pad reads ``force * skin_area_ref / pad area`` (an air pad
  carries a force by its internal pressure over its face, so a large pad rises
  less); 0 = every pad reads the force itself (ideal).
* ``stop_latency_s``: from a stop command to the controller decelerating.
* ``finger_friction``: Coulomb friction of the gripper's finger pads.
* ``object_mass_scale``: every object's mass times this (robustness sweeps).
* ``stone_fill``: 1 = a stone-filled bottle's centre of mass is where its stones
  put it, low in the body (``ObjectType.com_filled``); 0 = uniform density (ideal);
  in between, blended.
"""

from __future__ import annotations

from typing import Any

__all__ = ["PROFILES", "DEFAULT_PROFILE", "DEFAULT_FIDELITY", "profile_defaults"]

DEFAULT_PROFILE = "realistic"

#: Per profile: the defaults of the scene's ``noise``, ``faults`` and ``fidelity``.
PROFILES: dict[str, dict[str, dict[str, Any]]] = {
    "realistic": {
        "noise": {"skin": 0.15, "ft": 1.2, "ft_torque": 0.05},
        "faults": {"pad_dropout": 0.01, "dropout_s": 0.3},
        "fidelity": {
            "ft_filter_s": 0.01,
            "ft_drift": 0.1,
            "ft_zero_exact": 0.0,
            "ft_tool_mass": 1.25,
            "skin_latency_s": 0.02,
            "skin_area_ref": 0.0144,
            "stop_latency_s": 0.004,
            "finger_friction": 0.8,
            "object_mass_scale": 1.0,
            "stone_fill": 1.0,
        },
    },
    "ideal": {
        "noise": {"skin": 0.15, "ft": 0.4, "ft_torque": 0.02},
        "faults": {"pad_dropout": 0.0, "dropout_s": 0.3},
        "fidelity": {
            "ft_filter_s": 0.0,
            "ft_drift": 0.0,
            "ft_zero_exact": 1.0,
            "ft_tool_mass": 0.0,
            "skin_latency_s": 0.0,
            "skin_area_ref": 0.0,
            "stop_latency_s": 0.0,
            "finger_friction": 1.2,
            "object_mass_scale": 1.0,
            "stone_fill": 0.0,
        },
    },
}

#: The ``fidelity`` defaults of the default profile.
DEFAULT_FIDELITY: dict[str, float] = dict(PROFILES[DEFAULT_PROFILE]["fidelity"])

#: Bounds of each ``fidelity`` key in a scene file.
FIDELITY_BOUNDS: dict[str, tuple[float, float]] = {
    "ft_filter_s": (0.0, 1.0),
    "ft_drift": (0.0, 10.0),
    "ft_zero_exact": (0.0, 1.0),
    "ft_tool_mass": (0.0, 20.0),
    "skin_latency_s": (0.0, 2.0),
    "skin_area_ref": (0.0, 1.0),
    "stop_latency_s": (0.0, 1.0),
    "finger_friction": (0.0, 5.0),
    "object_mass_scale": (0.1, 10.0),
    "stone_fill": (0.0, 1.0),
}


def profile_defaults(profile: str) -> dict[str, dict[str, Any]]:
    """The ``noise``, ``faults`` and ``fidelity`` defaults of ``profile`` (a copy).

    Raises KeyError naming the profiles for an unknown one.
    """
    if profile not in PROFILES:
        raise KeyError(f"unknown profile {profile!r}; profiles: {', '.join(PROFILES)}")
    return {k: dict(v) for k, v in PROFILES[profile].items()}
