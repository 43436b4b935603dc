"""Tests of the UR10e kinematics: FK against independent DH products, IK round trips,
nearest-solution choice, unreachable poses, singular wrists, Jacobian against finite
differences, pose conversions."""

from __future__ import annotations

import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from hardware import kinematics as kin
from hardware.interfaces import quat_from_euler, rotation_matrix

RNG_SEED = 20260512


# --------------------------------------------------------------------------- helpers


def _rz(t: float) -> np.ndarray:
    c, s = math.cos(t), math.sin(t)
    return np.array([[c, -s, 0, 0], [s, c, 0, 0], [0, 0, 1, 0], [0, 0, 0, 1.0]])


def _rx(t: float) -> np.ndarray:
    c, s = math.cos(t), math.sin(t)
    return np.array([[1.0, 0, 0, 0], [0, c, -s, 0], [0, s, c, 0], [0, 0, 0, 1]])


def _trans(x: float, y: float, z: float) -> np.ndarray:
    T = np.eye(4)
    T[:3, 3] = (x, y, z)
    return T


# The UR10e table written out again, independently of the module's arrays.
_TABLE = [
    (0.0, 0.1807, math.pi / 2),
    (-0.6127, 0.0, 0.0),
    (-0.57155, 0.0, 0.0),
    (0.0, 0.17415, math.pi / 2),
    (0.0, 0.11985, -math.pi / 2),
    (0.0, 0.11655, 0.0),
]


def _reference_fk(q: np.ndarray) -> np.ndarray:
    """Product of elementary transforms Rz(theta) Tz(d) Tx(a) Rx(alpha)."""
    T = np.eye(4)
    for (a, d, alpha), theta in zip(_TABLE, q, strict=True):
        T = T @ _rz(theta) @ _trans(0, 0, d) @ _trans(a, 0, 0) @ _rx(alpha)
    return T


def _same_angles(a: np.ndarray, b: np.ndarray, tol: float = 1e-6) -> bool:
    d = (np.asarray(a) - np.asarray(b) + math.pi) % (2 * math.pi) - math.pi
    return bool(np.abs(d).max() < tol)


def _random_qs(n: int, seed: int = RNG_SEED) -> np.ndarray:
    return np.random.default_rng(seed).uniform(-math.pi, math.pi, size=(n, 6))


def _down_pose(x: float, y: float, z: float, yaw: float = 0.0) -> np.ndarray:
    """A flange pose at (x, y, z) with the tool axis pointing down at the table."""
    T = np.eye(4)
    T[:3, :3] = (_rz(yaw) @ _rx(math.pi))[:3, :3]
    T[:3, 3] = (x, y, z)
    return T


# --------------------------------------------------------------------------- constants


def test_constants_match_the_ur10e_datasheet() -> None:
    assert (kin.D1, kin.A2, kin.A3, kin.D4, kin.D5, kin.D6) == (
        0.1807,
        -0.6127,
        -0.57155,
        0.17415,
        0.11985,
        0.11655,
    )
    assert kin.DH == tuple(_TABLE)
    np.testing.assert_allclose(kin.LINK_MASSES, [7.369, 13.051, 3.989, 2.1, 1.98, 0.615])
    np.testing.assert_allclose(kin.JOINT_LIMITS, [[-2 * math.pi, 2 * math.pi]] * 6)
    np.testing.assert_allclose(np.degrees(kin.MAX_JOINT_SPEED), [120, 120, 180, 180, 180, 180])


# --------------------------------------------------------------------------- forward


def test_fk_zero_configuration_by_hand() -> None:
    # All links along base -x; d4 and d6 offset along -y; d5 drops the flange.
    T = kin.fk(np.zeros(6))
    np.testing.assert_allclose(
        T[:3, 3], [kin.A2 + kin.A3, -(kin.D4 + kin.D6), kin.D1 - kin.D5], atol=1e-12
    )
    np.testing.assert_allclose(T[:3, :3], [[1, 0, 0], [0, 0, -1], [0, 1, 0]], atol=1e-12)


def test_fk_upright_and_stretched_forward_by_hand() -> None:
    up = kin.fk([0, -math.pi / 2, 0, -math.pi / 2, 0, 0])
    np.testing.assert_allclose(
        up[:3, 3], [0, -(kin.D4 + kin.D6), kin.D1 - kin.A2 - kin.A3 + kin.D5], atol=1e-12
    )
    # Base turned -90 deg: the stretched arm reaches along +y, over the table.
    fwd = kin.fk([-math.pi / 2, 0, 0, 0, 0, 0])
    np.testing.assert_allclose(
        fwd[:3, 3], [-(kin.D4 + kin.D6), -(kin.A2 + kin.A3), kin.D1 - kin.D5], atol=1e-12
    )


def test_fk_matches_independent_dh_product() -> None:
    for q in _random_qs(200):
        np.testing.assert_allclose(kin.fk(q), _reference_fk(q), atol=1e-12)


def test_fk_batched_equals_single() -> None:
    qs = _random_qs(50)
    batch = kin.fk(qs)
    assert batch.shape == (50, 4, 4)
    for q, T in zip(qs, batch, strict=True):
        np.testing.assert_allclose(T, kin.fk(q), atol=1e-14)


def test_fk_all_frames() -> None:
    q = _random_qs(1)[0]
    frames = kin.fk_all(q)
    assert len(frames) == 7
    np.testing.assert_allclose(frames[0], np.eye(4))
    np.testing.assert_allclose(frames[-1], kin.fk(q), atol=1e-14)
    prefix = np.eye(4)
    for i, (a, d, alpha) in enumerate(_TABLE):
        prefix = prefix @ _rz(q[i]) @ _trans(0, 0, d) @ _trans(a, 0, 0) @ _rx(alpha)
        np.testing.assert_allclose(frames[i + 1], prefix, atol=1e-12)
    # Link lengths show up between frame origins.
    p = [f[:3, 3] for f in frames]
    assert np.linalg.norm(p[2] - p[1]) == pytest.approx(abs(kin.A2))
    assert np.linalg.norm(p[3] - p[2]) == pytest.approx(abs(kin.A3))
    assert np.linalg.norm(p[1] - p[0]) == pytest.approx(kin.D1)


def test_fk_with_tool() -> None:
    q = _random_qs(1)[0]
    tool = _trans(0, 0, 0.2) @ _rz(0.3)
    np.testing.assert_allclose(kin.fk(q, tool), kin.fk(q) @ tool, atol=1e-14)
    frames = kin.fk_all(q, tool)
    assert len(frames) == 8
    np.testing.assert_allclose(frames[-1], kin.fk(q) @ tool, atol=1e-14)


def test_bad_inputs_are_clear_errors() -> None:
    with pytest.raises(ValueError, match="6 joint values"):
        kin.fk([0.0, 1.0])
    with pytest.raises(ValueError, match="4x4"):
        kin.ik_all(np.eye(3))
    with pytest.raises(ValueError, match="non-finite"):
        kin.ik(np.full((4, 4), np.nan))
    with pytest.raises(ValueError, match="q_near"):
        kin.ik(kin.fk(np.zeros(6)), q_near=np.zeros(5))
    with pytest.raises(ValueError, match="tool"):
        kin.fk(np.zeros(6), tool=np.eye(3))


# --------------------------------------------------------------------------- inverse


def test_ik_round_trip_random_reachable_poses() -> None:
    """600 random configurations: every solution reproduces T, the source is among them."""
    total = 0
    for q in _random_qs(600):
        T = kin.fk(q)
        sols = kin.ik_all(T)
        assert 1 <= len(sols) <= 8
        assert any(_same_angles(s, q) for s in sols), q
        for s in sols:
            assert np.all(np.abs(s) <= math.pi)
            np.testing.assert_allclose(kin.fk(s), T, atol=1e-6)
        # no two solutions are the same configuration
        for i in range(len(sols)):
            for j in range(i):
                assert not _same_angles(sols[i], sols[j], 1e-9)
        total += len(sols)
    assert total > 600 * 6  # generic poses have 8 solutions


def test_ik_generic_pose_has_eight_solutions() -> None:
    q = np.array([0.4, -1.1, 1.3, -1.8, -1.4, 0.7])
    sols = kin.ik_all(kin.fk(q))
    assert len(sols) == 8


def test_ik_round_trip_with_tool() -> None:
    tool = _trans(0.0, 0.01, 0.21) @ _rz(math.pi / 4)
    for q in _random_qs(100, seed=7):
        T = kin.fk(q, tool)
        sols = kin.ik_all(T, tool)
        assert any(_same_angles(s, q) for s in sols)
        for s in sols:
            np.testing.assert_allclose(kin.fk(s, tool), T, atol=1e-6)
        np.testing.assert_allclose(kin.ik(T, q, tool=tool), q, atol=1e-6)


def test_ik_nearest_recovers_the_configuration_it_came_from() -> None:
    """Seeded from a small perturbation of q, ik returns q, or (near a singularity, where
    two branches nearly meet) another exact solution that is at least as near."""
    rng = np.random.default_rng(3)
    exact = 0
    for _ in range(300):
        q = rng.uniform(-2 * math.pi, 2 * math.pi, 6)
        q_near = q + rng.normal(0, 0.05, 6)
        T = kin.fk(q)
        sol = kin.ik(T, q_near)
        assert sol is not None
        np.testing.assert_allclose(kin.fk(sol), T, atol=1e-6)
        assert np.linalg.norm(sol - q_near) <= np.linalg.norm(q - q_near) + 1e-9
        exact += bool(np.abs(sol - q).max() < 1e-6)
    assert exact >= 290


def test_ik_nearest_is_minimal_over_all_equivalents() -> None:
    """Brute force: no 2 pi shift of any solution inside the limits is nearer q_near."""
    rng = np.random.default_rng(11)
    shifts = np.array(np.meshgrid(*[[-2 * math.pi, 0, 2 * math.pi]] * 6)).reshape(6, -1).T
    for _ in range(40):
        T = kin.fk(rng.uniform(-math.pi, math.pi, 6))
        q_near = rng.uniform(-2 * math.pi, 2 * math.pi, 6)
        best = kin.ik(T, q_near)
        assert best is not None
        np.testing.assert_allclose(kin.fk(best), T, atol=1e-6)
        assert np.all(np.abs(best) <= 2 * math.pi)
        d_best = np.linalg.norm(best - q_near)
        for s in kin.ik_all(T):
            cands = s + shifts
            cands = cands[np.all(np.abs(cands) <= 2 * math.pi, axis=1)]
            assert np.linalg.norm(cands - q_near, axis=1).min() >= d_best - 1e-9


def test_ik_uses_two_pi_equivalents_within_limits() -> None:
    q = np.array([0.5, -1.2, 1.0, -1.4, -1.57, 0.3])
    q_near = q + np.array([-2 * math.pi, 0, 0, 2 * math.pi, 0, -2 * math.pi])
    np.testing.assert_allclose(kin.ik(kin.fk(q), q_near), q_near, atol=1e-6)
    # Without q_near: the solution nearest zero.
    home = kin.ik(kin.fk(q))
    assert home is not None
    np.testing.assert_allclose(kin.fk(home), kin.fk(q), atol=1e-6)
    norms = [np.linalg.norm(s) for s in kin.ik_all(kin.fk(q))]
    assert np.linalg.norm(home) == pytest.approx(min(norms))


def test_ik_respects_custom_limits() -> None:
    q = np.array([0.5, -1.2, 1.0, -1.4, -1.57, 0.3])
    T = kin.fk(q)
    limits = kin.JOINT_LIMITS.copy()
    limits[2] = (-math.pi, 0.0)  # forbid the elbow branch q came from
    sol = kin.ik(T, q, q_limits=limits)
    assert sol is not None and sol[2] <= 0.0
    np.testing.assert_allclose(kin.fk(sol), T, atol=1e-6)
    limits[0] = (-0.01, 0.01)  # no shoulder branch has theta1 near 0
    assert kin.ik(T, q, q_limits=limits) is None


def test_nearest_equivalent() -> None:
    q = np.array([3.0, -3.0, 0.1, 6.0, -6.0, 0.0])
    near = np.array([-3.0, 3.0, 6.3, 0.0, 0.0, -6.2])
    out = kin.nearest_equivalent(q, near)
    np.testing.assert_allclose(
        out,
        [
            3.0 - 2 * math.pi,
            -3.0 + 2 * math.pi,
            0.1,  # 0.1 + 2 pi is nearer 6.3 but beyond the +2 pi limit
            6.0 - 2 * math.pi,
            -6.0 + 2 * math.pi,
            -2 * math.pi,
        ],
    )
    narrow = np.tile([-1.0, 1.0], (6, 1))
    assert kin.nearest_equivalent(np.full(6, 2.0), np.zeros(6), narrow) is None


def test_unreachable_poses() -> None:
    far = _down_pose(0.0, 2.0, 0.3)
    assert kin.ik_all(far) == []
    assert kin.ik(far) is None
    # Just beyond the reach, stretched: the elbow cannot straighten that far.
    stretched = kin.fk([-math.pi / 2, 0, 0, 0, 0, 0])
    beyond = stretched.copy()
    beyond[1, 3] += 0.01
    assert kin.ik(beyond) is None
    assert kin.ik(stretched) is not None
    # Wrist centre on the base axis: closer than d4 to the shoulder axis.
    T = _down_pose(0.0, 0.0, 0.8)
    T[:3, 3] += kin.D6 * T[:3, 2]  # put the wrist centre (not the flange) at the axis
    assert kin.ik(T) is None


def test_singular_wrist_keeps_q_near_theta6() -> None:
    q = np.array([0.3, -1.3, 1.5, -0.9, 0.0, 1.1])  # theta5 = 0: joints 4 and 6 coaxial
    T = kin.fk(q)
    for q6 in (1.1, -0.4, 2.5):
        q_near = q.copy()
        q_near[5] = q6
        sol = kin.ik(T, q_near)
        assert sol is not None
        assert sol[5] == pytest.approx(q6)
        assert abs(sol[4]) < 1e-6
        np.testing.assert_allclose(kin.fk(sol), T, atol=1e-6)
    sols = kin.ik_all(T, q6_default=0.0)
    assert 1 <= len(sols) <= 8
    for s in sols:
        np.testing.assert_allclose(kin.fk(s), T, atol=1e-6)


def test_workspace_is_reachable_with_tool_down() -> None:
    """The paper's grid and clutter positions and the scan heights, gripper pointing down."""
    tool = _trans(0, 0, 0.2)
    q = np.array([-math.pi / 2, -1.6, 1.8, -1.8, -math.pi / 2, 0.0])
    for x in np.linspace(-0.3, 0.3, 7):
        for y in np.linspace(0.3, 0.9, 7):
            for z in (0.05, 0.3, 0.5):
                T = _down_pose(x, y, z)
                sol = kin.ik(T, q, tool=tool)
                assert sol is not None, (x, y, z)
                np.testing.assert_allclose(kin.fk(sol, tool), T, atol=1e-6)
                q = sol


@settings(max_examples=60, deadline=None)
@given(
    x=st.floats(-0.3, 0.3),
    y=st.floats(0.3, 0.9),
    z=st.floats(0.02, 0.6),
    yaw=st.floats(-math.pi, math.pi),
)
def test_property_table_poses_round_trip(x: float, y: float, z: float, yaw: float) -> None:
    T = _down_pose(x, y, z, yaw)
    sols = kin.ik_all(T)
    assert sols
    for s in sols:
        np.testing.assert_allclose(kin.fk(s), T, atol=1e-6)


# --------------------------------------------------------------------------- jacobian


def _vee_rate(Rp: np.ndarray, Rm: np.ndarray, R: np.ndarray, h: float) -> np.ndarray:
    W = (Rp - Rm) / (2 * h) @ R.T
    return np.array([W[2, 1] - W[1, 2], W[0, 2] - W[2, 0], W[1, 0] - W[0, 1]]) / 2


@pytest.mark.parametrize("with_tool", [False, True])
def test_jacobian_matches_finite_differences(with_tool: bool) -> None:
    tool = _trans(0.02, 0.0, 0.2) @ _rx(0.3) if with_tool else None
    h = 1e-6
    for q in _random_qs(30, seed=5):
        J = kin.jacobian(q, tool)
        T = kin.fk(q, tool)
        for j in range(6):
            dq = np.zeros(6)
            dq[j] = h
            Tp, Tm = kin.fk(q + dq, tool), kin.fk(q - dq, tool)
            np.testing.assert_allclose(J[:3, j], (Tp[:3, 3] - Tm[:3, 3]) / (2 * h), atol=1e-6)
            np.testing.assert_allclose(
                J[3:, j], _vee_rate(Tp[:3, :3], Tm[:3, :3], T[:3, :3], h), atol=1e-6
            )


def test_jacobian_rejects_batches() -> None:
    with pytest.raises(ValueError, match="one configuration"):
        kin.jacobian(np.zeros((2, 6)))


# --------------------------------------------------------------------------- poses


def test_pose_matrix_round_trip_and_convention() -> None:
    rng = np.random.default_rng(9)
    for _ in range(200):
        quat = rng.normal(size=4)
        quat /= np.linalg.norm(quat)
        pos = rng.uniform(-1, 1, 3)
        T = kin.pose_to_matrix(pos, quat)
        np.testing.assert_allclose(T[:3, :3], rotation_matrix(quat), atol=1e-12)
        np.testing.assert_allclose(T[:3, :3] @ T[:3, :3].T, np.eye(3), atol=1e-12)
        p2, q2 = kin.matrix_to_pose(T)
        np.testing.assert_allclose(p2, pos)
        assert q2[3] >= 0
        np.testing.assert_allclose(q2, quat if quat[3] >= 0 else -quat, atol=1e-12)
    # 90 degrees about z, the (x, y, z, w) order
    T = kin.pose_to_matrix([0, 0, 0], quat_from_euler(0, 0, math.pi / 2))
    np.testing.assert_allclose(T[:3, :3], [[0, -1, 0], [1, 0, 0], [0, 0, 1]], atol=1e-12)
    # 180 degrees (trace -1) goes through Shepperd's other branches
    for R in (_rx(math.pi), _rz(math.pi), _rz(math.pi) @ _rx(math.pi / 2) @ _rz(math.pi)):
        _, quat = kin.matrix_to_pose(R)
        np.testing.assert_allclose(kin.pose_to_matrix([0, 0, 0], quat), R, atol=1e-12)


def test_pose_errors() -> None:
    with pytest.raises(ValueError, match="position must have 3"):
        kin.pose_to_matrix([0, 0], [0, 0, 0, 1])
    with pytest.raises(ValueError, match="zero"):
        kin.pose_to_matrix([0, 0, 0], [0, 0, 0, 0])


def test_one_transforms_module_round_trips_rotations():
    """hardware.transforms: quaternion <-> matrix, one rotation or a batch, w >= 0."""
    from hardware.transforms import matrix_to_quat, pose_matrix, quat_to_matrix

    rng = np.random.default_rng(3)
    qs = rng.normal(size=(50, 4))
    qs /= np.linalg.norm(qs, axis=1, keepdims=True)
    batch = quat_to_matrix(qs)
    assert batch.shape == (50, 3, 3)
    for q, R in zip(qs, batch, strict=True):
        assert np.array_equal(quat_to_matrix(q), R)  # the batch is the single path, to the bit
        assert np.allclose(R @ R.T, np.eye(3)) and np.isclose(np.linalg.det(R), 1.0)
        back = matrix_to_quat(R)
        assert back[3] >= 0 and np.allclose(back, q if q[3] >= 0 else -q)
    T = pose_matrix((0.1, 0.2, 0.3), qs[0])
    assert np.array_equal(T[:3, :3], batch[0]) and np.array_equal(T[:3, 3], [0.1, 0.2, 0.3])
    # A half turn about (1, 1, 0)/sqrt(2): two diagonal terms tie, one rotation either way.
    R = np.array([[0.0, 1.0, 0.0], [1.0, 0.0, 0.0], [0.0, 0.0, -1.0]])
    assert np.allclose(quat_to_matrix(matrix_to_quat(R)), R)
