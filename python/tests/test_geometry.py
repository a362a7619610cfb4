"""Lie groups and keys through the bindings: numpy in and out, the C++ conventions."""
import math

import numpy as np
import pytest

import dvio


def test_so3_exp_log_round_trip(rng):
    for _ in range(20):
        phi = rng.normal(size=3) * 1.2
        if np.linalg.norm(phi) > math.pi - 1e-3:
            continue
        R = dvio.SO3.exp(phi)
        assert np.allclose(R.log(), phi, atol=1e-12)
        M = R.matrix()
        assert M.shape == (3, 3)
        assert np.allclose(M.T @ M, np.eye(3), atol=1e-12)
        assert np.isclose(np.linalg.det(M), 1.0)


def test_so3_matches_rodrigues():
    phi = np.array([0.3, -0.2, 0.5])
    angle = np.linalg.norm(phi)
    K = dvio.SO3.hat(phi / angle)
    rodrigues = np.eye(3) + math.sin(angle) * K + (1 - math.cos(angle)) * K @ K
    assert np.allclose(dvio.SO3.exp(phi).matrix(), rodrigues, atol=1e-14)
    # quaternion [w, x, y, z] of a rotation about z by 90 degrees
    q = dvio.SO3.exp(np.array([0, 0, math.pi / 2])).quaternion()
    assert np.allclose(q, [math.cos(math.pi / 4), 0, 0, math.sin(math.pi / 4)])
    assert np.allclose(dvio.SO3.from_quaternion(q).matrix(), [[0, -1, 0], [1, 0, 0], [0, 0, 1]], atol=1e-15)


def test_se3_compose_act_inverse(rng):
    A = dvio.SE3(dvio.SO3.exp(rng.normal(size=3)), rng.normal(size=3))
    B = dvio.SE3(dvio.SO3.exp(rng.normal(size=3)), rng.normal(size=3))
    p = rng.normal(size=3)
    assert np.allclose((A * B).matrix(), A.matrix() @ B.matrix(), atol=1e-12)
    assert np.allclose(A.compose(B).act(p), A.act(B.act(p)), atol=1e-12)
    assert np.allclose((A * p), A.matrix()[:3, :3] @ p + A.matrix()[:3, 3], atol=1e-12)
    assert np.allclose((A * A.inverse()).matrix(), np.eye(4), atol=1e-12)
    pts = rng.normal(size=(5, 3))
    assert np.allclose(A.act_points(pts), np.array([A.act(x) for x in pts]), atol=1e-12)


def test_se3_retraction_is_body_frame_product(rng):
    T = dvio.SE3(dvio.SO3.exp(rng.normal(size=3)), rng.normal(size=3))
    d = rng.normal(size=6) * 0.1
    U = T.retract(d)
    R = T.rotation().matrix()
    # R <- R Exp(dtheta), p <- p + R dp (graph/conventions.h)
    assert np.allclose(U.rotation().matrix(), R @ dvio.SO3.exp(d[:3]).matrix(), atol=1e-12)
    assert np.allclose(U.translation(), T.translation() + R @ d[3:], atol=1e-12)
    assert np.allclose(T.local(U), d, atol=1e-10)
    # the group exponential is a different tangent (twist)
    xi = rng.normal(size=6) * 0.5
    assert np.allclose(dvio.SE3.exp(xi).log(), xi, atol=1e-10)
    assert not np.allclose(dvio.SE3().retract(xi).matrix(), dvio.SE3.exp(xi).matrix(), atol=1e-6)


def test_se3_constructors_and_pickle():
    import pickle
    T = dvio.SE3.from_quaternion(np.array([1.0, 0, 0, 0]), np.array([1.0, 2.0, 3.0]))
    assert np.allclose(T.translation(), [1, 2, 3])
    M = T.matrix()
    assert np.allclose(dvio.SE3.from_matrix(M).matrix(), M)
    assert np.allclose(pickle.loads(pickle.dumps(T)).matrix(), M)
    with pytest.raises(TypeError):
        dvio.SE3(np.eye(3), np.zeros(4))


def test_se2():
    T = dvio.SE2(1.0, 2.0, math.pi / 2)
    assert np.allclose(T.act(np.array([1.0, 0.0])), [1.0, 3.0])
    assert np.allclose((T * T.inverse()).matrix(), np.eye(3), atol=1e-15)
    xi = np.array([0.3, 1.0, -2.0])
    assert np.allclose(dvio.SE2.exp(xi).log(), xi, atol=1e-12)


def test_keys():
    k = dvio.X(12)
    assert str(k) == "x12"
    assert k.letter == "x" and k.index == 12
    assert dvio.Key("x", 12) == k and dvio.V(12) != k
    assert len({dvio.X(1), dvio.X(1), dvio.B(1)}) == 2
    assert sorted([dvio.X(3), dvio.X(1)]) == [dvio.X(1), dvio.X(3)]
    with pytest.raises(Exception):
        dvio.Key("?", 1)
