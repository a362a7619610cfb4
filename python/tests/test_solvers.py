"""The optimizer and its summary, g2o files and pose graphs."""
import numpy as np
import pytest

import dvio
from conftest import require_data
from test_custom_factor import loop_problem


def test_lm_and_gauss_newton_agree_on_a_loop(rng):
    g, init, _ = loop_problem(rng)
    lm_opts = dvio.OptimizerOptions()
    res_lm, s_lm = dvio.optimize(g, init, lm_opts)
    gn_opts = dvio.OptimizerOptions()
    gn_opts.algorithm = dvio.OptimizerOptions.Algorithm.GAUSS_NEWTON
    gn_opts.linear_solver = "dense"
    res_gn, s_gn = dvio.optimize(g, init, gn_opts)
    assert s_lm.converged and s_gn.converged, (s_lm.termination, s_gn.termination)
    assert s_lm.final_cost == pytest.approx(s_gn.final_cost, rel=1e-8)
    for k in res_lm.keys():
        assert np.abs(res_lm[k].local(res_gn[k])).max() < 1e-6
    # the per-iteration summary
    its = s_lm.iterations
    assert len(its) >= 2 and its[0].cost == pytest.approx(s_lm.initial_cost)
    accepted = [it for it in its if it.step_accepted]
    assert all(a.cost >= b.cost for a, b in zip(accepted, accepted[1:]))
    assert str(s_lm) == s_lm.report() and s_lm.termination
    # the input values are untouched by dvio.optimize
    assert g.error(init) == pytest.approx(s_lm.initial_cost)


def test_constant_keys_stay_put(rng):
    g, init, _ = loop_problem(rng)
    opt = dvio.Optimizer(g, dvio.OptimizerOptions(), {dvio.X(3)})
    values = dvio.Values(init)
    opt.optimize(values)
    assert np.array_equal(values[dvio.X(3)].matrix(), init[dvio.X(3)].matrix())
    assert not np.array_equal(values[dvio.X(4)].matrix(), init[dvio.X(4)].matrix())


def test_intel_reaches_the_sesync_optimum():
    path = require_data("posegraph/intel.g2o")
    g2o = dvio.read_g2o(str(path))
    assert g2o.dim == 2 and g2o.num_vertices() == 1728 and g2o.num_edges() == 2512
    problem = dvio.build_pose_graph(g2o, "sesync")
    values = dvio.initial_estimate(g2o, "chordal")
    summary = dvio.Optimizer(problem.graph, dvio.OptimizerOptions(), problem.constant_keys).optimize(values)
    assert summary.converged
    objective = dvio.sesync_objective(g2o, values)
    # SE-Sync's certified optimum for intel: 5.235e1 (IJRR 2019, Table 1, 4 digits)
    assert objective == pytest.approx(52.35, abs=0.006)
    assert summary.final_cost == pytest.approx(objective, rel=1e-9)


def test_g2o_round_trip(tmp_path):
    path = require_data("posegraph/tinyGrid3D.g2o")
    g2o = dvio.read_g2o(str(path))
    values = dvio.initial_estimate(g2o, "file")
    out = tmp_path / "out.g2o"
    dvio.store_poses(values, g2o)
    dvio.write_g2o(g2o, str(out))
    again = dvio.read_g2o(str(out))
    assert again.num_edges() == g2o.num_edges() and again.num_vertices() == g2o.num_vertices()
    e0, e1 = g2o.edges3[0], again.edges3[0]
    assert np.allclose(e0.information, e1.information) and np.allclose(e0.measured.matrix(), e1.measured.matrix())
    bad = tmp_path / "bad.g2o"
    bad.write_text("VERTEX_SE3:QUAT 0 0 0 0 0 0 0 1\nEDGE_SE3:QUAT 0 1 0 0\n")
    with pytest.raises(RuntimeError, match="bad.g2o:2"):
        dvio.read_g2o(str(bad))
