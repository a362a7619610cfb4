"""Values, noise models, kernels, built-in factors, the graph and the Jacobian checker."""
import numpy as np
import pytest

import dvio


def random_pose(rng, scale=1.0):
    return dvio.SE3(dvio.SO3.exp(rng.normal(size=3) * scale), rng.normal(size=3) * 3 * scale)


def test_values_hold_every_type():
    v = dvio.Values()
    v.insert(dvio.X(0), dvio.SE3())
    v.insert(dvio.X(1), dvio.SE2(1.0, 2.0, 0.5))
    v.insert(dvio.V(0), np.array([1.0, 2.0, 3.0]))
    v.insert(dvio.B(0), dvio.ImuBias(np.zeros(3), np.ones(3)))
    v.insert(dvio.L(0), np.arange(5.0))
    assert len(v) == 5 and dvio.X(1) in v
    assert isinstance(v.at(dvio.X(0)), dvio.SE3)
    assert isinstance(v[dvio.X(1)], dvio.SE2)
    assert np.allclose(v[dvio.V(0)], [1, 2, 3])
    assert np.allclose(v[dvio.B(0)].accel, 1.0)
    assert v.dim(dvio.L(0)) == 5 and v.dim(dvio.X(0)) == 6 and v.dim(dvio.X(1)) == 3
    with pytest.raises(ValueError):
        v.insert(dvio.X(0), dvio.SE3())          # already present
    with pytest.raises(ValueError):
        v.update(dvio.X(0), np.zeros(3))         # another type
    with pytest.raises(IndexError):
        v.at(dvio.X(9))
    moved = v.retract(dvio.V(0), np.array([1.0, 0, 0]))
    assert np.allclose(moved[dvio.V(0)], [2, 2, 3]) and np.allclose(v[dvio.V(0)], [1, 2, 3])
    assert v.keys() == sorted(v.keys())


def test_noise_models():
    n = dvio.NoiseModel.diagonal(np.array([0.1, 0.2, 0.5]))
    assert np.allclose(n.whiten(np.array([1.0, 1.0, 1.0])), [10, 5, 2])
    assert np.allclose(n.covariance(), np.diag([0.01, 0.04, 0.25]))
    C = np.array([[2.0, 0.3], [0.3, 1.0]])
    full = dvio.NoiseModel.from_covariance(C)
    S = full.sqrt_information()
    assert np.allclose(S.T @ S, np.linalg.inv(C))
    with pytest.raises(ValueError):
        dvio.NoiseModel.from_covariance(np.array([[1.0, 2.0], [2.0, 1.0]]))  # indefinite


def test_robust_kernels():
    h = dvio.HuberKernel(1.345)
    inside, outside = h.evaluate(1.0), h.evaluate(16.0)
    assert inside.rho == pytest.approx(1.0) and inside.drho == pytest.approx(1.0)
    # outside: weight k/|x| with |x| = 4 (the corrected eq. 18)
    assert outside.drho == pytest.approx(1.345 / 4.0)
    assert dvio.make_robust_kernel("cauchy", 2.0).name() == "cauchy"
    assert dvio.make_robust_kernel("none", 1.0) is None


def test_builtin_factor_jacobians_at_large_residuals(rng):
    for seed in range(5):
        v = dvio.Values()
        v.insert(dvio.X(0), random_pose(rng))
        v.insert(dvio.X(1), random_pose(rng))
        v.insert(dvio.V(0), rng.normal(size=3))
        v.insert(dvio.V(1), rng.normal(size=3))
        v.insert(dvio.B(0), dvio.ImuBias(rng.normal(size=3) * 0.01, rng.normal(size=3) * 0.1))
        noise6 = dvio.NoiseModel.isotropic(6, 0.1)
        factors = [
            dvio.BetweenFactor(dvio.X(0), dvio.X(1), random_pose(rng), noise6),
            dvio.PriorFactor(dvio.X(0), random_pose(rng), noise6, dvio.HuberKernel(1.0)),
            dvio.BetweenFactor(dvio.V(0), dvio.V(1), rng.normal(size=3), dvio.NoiseModel.isotropic(3, 1.0)),
            dvio.RelativePoseFactor(dvio.X(0), dvio.X(1), random_pose(rng), np.eye(6) * 100.0, random_pose(rng, 0.2)),
        ]
        for f in factors:
            report = dvio.check_jacobians(f, v)
            assert report.ok, str(report)
            assert len(report.blocks) == len(f.keys())


def test_checker_names_a_wrong_block(rng):
    def wrong(this, values, jacobians):
        p = values[dvio.V(0)]
        if jacobians is not None:
            jacobians[0] = 2.0 * np.eye(3)   # the true Jacobian is the identity
        return p - 1.0

    f = dvio.CustomFactor(dvio.NoiseModel.unit(3), [dvio.V(0)], wrong, [3], name="Wrong")
    v = dvio.Values()
    v.insert(dvio.V(0), rng.normal(size=3))
    report = dvio.check_jacobians(f, v)
    assert not report.ok
    assert report.blocks[0].key == dvio.V(0) and not report.blocks[0].ok
    assert "v0" in str(report)
    assert np.allclose(report.blocks[0].numeric, np.eye(3), atol=1e-6)


def test_graph_error_is_sum_of_factor_costs(rng):
    g = dvio.FactorGraph()
    v = dvio.Values()
    v.insert(dvio.X(0), random_pose(rng))
    v.insert(dvio.X(1), random_pose(rng))
    g.add(dvio.PriorFactor(dvio.X(0), dvio.SE3(), dvio.NoiseModel.isotropic(6, 0.5)))
    g.add(dvio.BetweenFactor(dvio.X(0), dvio.X(1), dvio.SE3(), dvio.NoiseModel.isotropic(6, 0.5)))
    assert len(g) == 2 and g.keys() == [dvio.X(0), dvio.X(1)]
    manual = sum(0.5 * float(np.sum(g[i].whitened_residual(v) ** 2)) for i in range(len(g)))
    assert g.error(v) == pytest.approx(manual, rel=1e-12)
    with pytest.raises(ValueError):
        g.check_values_cover(dvio.Values())


def test_first_estimate_jacobians_leave_the_factor_unchanged(rng):
    x0_first, x0_now, x1 = random_pose(rng), random_pose(rng), random_pose(rng)
    f = dvio.BetweenFactor(dvio.X(0), dvio.X(1), random_pose(rng), dvio.NoiseModel.isotropic(6, 0.1))
    first = dvio.Values()
    first.insert(dvio.X(0), x0_first)
    now = dvio.Values()
    now.insert(dvio.X(0), x0_now)
    now.insert(dvio.X(1), x1)
    mixed = dvio.Values()
    mixed.insert(dvio.X(0), x0_first)
    mixed.insert(dvio.X(1), x1)
    fej = dvio.with_first_estimates(f, first)
    assert fej.name() == "FirstEstimate<" + f.name() + ">"
    r_fej, jac_fej = fej.evaluate(now)
    r_f, jac_now = f.evaluate(now)
    _, jac_mixed = f.evaluate(mixed)
    np.testing.assert_allclose(r_fej, r_f, atol=1e-14)
    for a, b in zip(jac_fej, jac_mixed):
        np.testing.assert_allclose(a, b, atol=1e-14)
    assert np.abs(jac_now[0] - jac_mixed[0]).max() > 1e-3  # f itself still uses the current values
    other = dvio.Values()
    other.insert(dvio.X(5), x1)
    assert dvio.with_first_estimates(f, other) is f
