"""A factor defined in Python (CustomFactor): the same checker, the same optimizer, the
same answer as the C++ factor it re-implements (BetweenFactor<SE3>)."""
import numpy as np
import pytest

import dvio
from dvio.custom_factors import python_between_se3

from test_graph import random_pose


def loop_problem(rng, n=12, python=False):
    """A noisy odometry loop with one loop closure; returns graph, initial values, truth."""
    truth = [dvio.SE3(dvio.SO3.exp(np.array([0, 0, 2 * np.pi * i / n])),
                      np.array([3 * np.cos(2 * np.pi * i / n), 3 * np.sin(2 * np.pi * i / n), 0.05 * i]))
             for i in range(n)]
    noise = dvio.NoiseModel.diagonal(np.array([0.02, 0.02, 0.02, 0.05, 0.05, 0.05]))
    make = python_between_se3 if python else dvio.BetweenFactorSE3
    g = dvio.FactorGraph()
    values = dvio.Values()
    values.insert(dvio.X(0), truth[0])
    pose = truth[0]
    edges = [(i, i + 1) for i in range(n - 1)] + [(n - 1, 0)]
    for i, j in edges:
        rel = truth[i].inverse() * truth[j]
        measured = dvio.SE3(rel.rotation() * dvio.SO3.exp(rng.normal(size=3) * 0.02),
                            rel.translation() + rng.normal(size=3) * 0.05)
        g.add(make(dvio.X(i), dvio.X(j), measured, noise))
        if j == i + 1:
            pose = pose * measured
            values.insert(dvio.X(j), pose)
    g.add(dvio.PriorFactor(dvio.X(0), truth[0], dvio.NoiseModel.isotropic(6, 1e-3)))
    return g, values, truth


def test_python_factor_equals_cpp_factor(rng):
    noise = dvio.NoiseModel.isotropic(6, 0.1)
    for _ in range(5):
        v = dvio.Values()
        v.insert(dvio.X(0), random_pose(rng))
        v.insert(dvio.X(1), random_pose(rng))
        measured = random_pose(rng)
        cpp = dvio.BetweenFactorSE3(dvio.X(0), dvio.X(1), measured, noise)
        py = python_between_se3(dvio.X(0), dvio.X(1), measured, noise)
        r_cpp, J_cpp = cpp.evaluate(v)
        r_py, J_py = py.evaluate(v)
        assert np.allclose(r_py, r_cpp, atol=1e-12)
        for a, b in zip(J_py, J_cpp):
            assert np.allclose(a, b, atol=1e-10)
        report = dvio.check_jacobians(py, v)
        assert report.ok, str(report)
        assert py.error(v) == pytest.approx(cpp.error(v), rel=1e-12)


def test_python_factor_solves_like_cpp(rng):
    seed = int(rng.integers(1 << 30))
    g_cpp, init_cpp, truth = loop_problem(np.random.default_rng(seed), python=False)
    g_py, init_py, _ = loop_problem(np.random.default_rng(seed), python=True)
    assert g_cpp.error(init_cpp) == pytest.approx(g_py.error(init_py), rel=1e-12)
    res_cpp, sum_cpp = dvio.optimize(g_cpp, init_cpp)
    res_py, sum_py = dvio.optimize(g_py, init_py)
    assert sum_cpp.converged and sum_py.converged
    assert len(sum_py.iterations) == len(sum_cpp.iterations)
    assert sum_py.final_cost < 0.1 * sum_py.initial_cost
    worst = max(np.abs(res_cpp[k].local(res_py[k])).max() for k in res_cpp.keys())
    assert worst < 1e-9
    # and the solution is near the truth
    err = max(np.linalg.norm(res_py[dvio.X(i)].translation() - t.translation()) for i, t in enumerate(truth))
    assert err < 0.3


def test_python_factor_with_robust_kernel_and_vector_variables(rng):
    def range_factor(this, values, jacobians):
        a, b = values[dvio.V(0)], values[dvio.V(1)]
        d = b - a
        dist = np.linalg.norm(d)
        if jacobians is not None:
            u = (d / dist).reshape(1, 3)
            jacobians[0] = -u
            jacobians[1] = u
        return np.array([dist - 2.0])

    f = dvio.CustomFactor(dvio.NoiseModel.isotropic(1, 0.1), [dvio.V(0), dvio.V(1)], range_factor, [3, 3],
                          kernel=dvio.CauchyKernel(1.0), name="Range")
    v = dvio.Values()
    v.insert(dvio.V(0), rng.normal(size=3))
    v.insert(dvio.V(1), rng.normal(size=3) + 5)
    assert dvio.check_jacobians(f, v).ok
    assert f.name() == "Range" and f.robust_kernel() == "cauchy"
    g = dvio.FactorGraph()
    g.add(f)
    g.add(dvio.PriorFactor(dvio.V(0), np.zeros(3), dvio.NoiseModel.isotropic(3, 1e-3)))
    g.add(dvio.PriorFactor(dvio.V(1), np.array([1.0, 1.0, 1.0]), dvio.NoiseModel.isotropic(3, 10.0)))
    out, summary = dvio.optimize(g, v)
    assert summary.converged
    assert np.linalg.norm(out[dvio.V(1)] - out[dvio.V(0)]) == pytest.approx(2.0, abs=1e-3)


def test_bad_python_factors_give_clear_errors(rng):
    v = dvio.Values()
    v.insert(dvio.V(0), rng.normal(size=3))
    unit = dvio.NoiseModel.unit(3)
    short = dvio.CustomFactor(unit, [dvio.V(0)], lambda this, values, J: np.zeros(2), [3], name="Short")
    with pytest.raises(RuntimeError, match="Short: the function returned a residual of size 2"):
        short.error(v)
    lazy = dvio.CustomFactor(unit, [dvio.V(0)], lambda this, values, J: values[dvio.V(0)], [3], name="Lazy")
    with pytest.raises(RuntimeError, match=r"Lazy: the function did not fill jacobians\[0\]"):
        lazy.evaluate(v)

    def raises(this, values, J):
        raise ZeroDivisionError("inside the factor")

    bad = dvio.CustomFactor(unit, [dvio.V(0)], raises, [3])
    with pytest.raises(ZeroDivisionError, match="inside the factor"):
        bad.error(v)
    g = dvio.FactorGraph()
    g.add(bad)
    with pytest.raises(ZeroDivisionError):
        dvio.optimize(g, v)
    with pytest.raises(ValueError):
        dvio.CustomFactor(unit, [dvio.V(0)], raises, [3, 3])
