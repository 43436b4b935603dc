"""check-rig's readiness rules on readings (no robot): what each miss says."""

from __future__ import annotations

from bt_blind.cli_rig import robot_problems

READY = {
    "robot_mode": 7,
    "safety_mode": 1,
    "protective_stop": False,
    "emergency_stop": False,
    "speed_slider": 1.0,
    "remote_control": True,
    "polyscope": "5.11.0",
}
TOOL = {
    "tcp_offset_set": [0.0, 0.0, 0.215, 0.0, 0.0, 0.0],
    "tcp_offset_config": [0.0, 0.0, 0.215, 0.0, 0.0, 0.0],
    "payload_set_kg": 1.25,
    "payload_config_kg": 1.25,
    "fk_tcp_mm": 0.3,
    "fk_tcp_limit_mm": 2.0,
}


def test_a_ready_robot_whose_tool_reads_back_has_no_problem() -> None:
    assert robot_problems(READY) == []
    assert robot_problems({**READY, **TOOL}) == []


def test_each_tool_miss_is_named() -> None:
    cases = [
        ({"tcp_offset_set": [0.0, 0.0, 0.0, 0.0, 0.0, 0.0]}, "the controller took TCP"),
        ({"payload_set_kg": 0.0}, "payload reads 0 kg after setPayload"),
        ({"fk_tcp_mm": 3.4}, "3.4 mm from where the nominal kinematics put it"),
        ({"tool_error": "UR at x: setting the config's tool failed: no"}, "tool failed"),
    ]
    for change, words in cases:
        problems = robot_problems({**READY, **TOOL, **change})
        assert len(problems) == 1 and words in problems[0], (change, problems)
