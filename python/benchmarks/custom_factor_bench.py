#!/usr/bin/env python3
"""Benchmark (not a test): a factor written in Python (dvio.CustomFactor) next to the same
factor in C++ (BetweenFactor<SE3>) on a real pose graph.

    PYTHONPATH=build/python /usr/bin/python3 python/benchmarks/custom_factor_bench.py \
        [../shared/data/posegraph/sphere2500.g2o] [--repeats 20000]

Both graphs have the same edges, noise models (the file's information), order, initial
estimate (odometry) and gauge; both are solved by the same LM. Prints
  * the largest pose difference between the two solutions (tangent norm; target <= 1e-9)
    and the two final costs,
  * the cost of one evaluation (residual + both 6x6 Jacobians) of each factor, timed in C++
    by dvio.time_factor_evaluation (what the optimizer pays per factor and linearization;
    for the Python factor that includes the call into the interpreter), and their ratio,
  * the wall time of each solve.
Timings are wall clock on whatever else the machine runs: compare the ratio, not the
absolute numbers.
"""
import argparse
import os
import pathlib
import sys
import time

import numpy as np

import dvio
from dvio.custom_factors import python_between_se3


def default_g2o():
    data = os.environ.get("DVIO_DATA_DIR") or str(pathlib.Path(__file__).resolve().parents[2] / ".." / "shared" / "data")
    return str(pathlib.Path(data) / "posegraph" / "sphere2500.g2o")


def main(argv=None):
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("input", nargs="?", default=default_g2o(), help="3D g2o file (default sphere2500)")
    parser.add_argument("--repeats", type=int, default=20000, help="evaluations timed per factor (C++)")
    args = parser.parse_args(argv)

    g2o = dvio.read_g2o(args.input, allow_indefinite_information=True)
    if g2o.dim != 3:
        raise SystemExit("a 3D graph is needed (EDGE_SE3:QUAT)")
    cpp = dvio.build_pose_graph(g2o, "g2o")          # BetweenFactor<SE3>, the file's information
    py_graph = dvio.FactorGraph()
    for e in g2o.edges3:
        py_graph.add(python_between_se3(dvio.X(e.i), dvio.X(e.j), e.measured,
                                        dvio.NoiseModel.from_information(e.information)))
    initial = dvio.initial_estimate(g2o, "odometry")
    options = dvio.OptimizerOptions()

    t0 = time.perf_counter()
    sol_cpp, sum_cpp = dvio.optimize(cpp.graph, initial, options, cpp.constant_keys)
    t1 = time.perf_counter()
    sol_py, sum_py = dvio.optimize(py_graph, initial, options, cpp.constant_keys)
    t2 = time.perf_counter()
    diff = max(float(np.linalg.norm(sol_cpp[k].local(sol_py[k]))) for k in sol_cpp.keys())

    f_cpp, f_py = cpp.graph[0], py_graph[0]
    py_repeats = max(100, args.repeats // 20)
    per_cpp = dvio.time_factor_evaluation(f_cpp, sol_cpp, args.repeats)
    per_py = dvio.time_factor_evaluation(f_py, sol_cpp, py_repeats)

    print(f"graph: {g2o.path}, {g2o.num_vertices()} poses, {g2o.num_edges()} BetweenFactor<SE3> edges")
    print(f"C++ factor:    {len(sum_cpp.iterations)} iterations, final cost {sum_cpp.final_cost:.12g}, "
          f"{sum_cpp.termination}, solve {t1 - t0:.3f} s")
    print(f"Python factor: {len(sum_py.iterations)} iterations, final cost {sum_py.final_cost:.12g}, "
          f"{sum_py.termination}, solve {t2 - t1:.3f} s")
    print(f"max_pose_difference: {diff:.3e}  ({'same to 1e-9' if diff <= 1e-9 else 'DIFFERS beyond 1e-9'})")
    print(f"relative_cost_difference: {abs(sum_cpp.final_cost - sum_py.final_cost) / sum_cpp.final_cost:.3e}")
    print(f"cpp_evaluation_ns: {per_cpp * 1e9:.1f}   (residual + 2 Jacobians, {args.repeats} calls)")
    print(f"python_evaluation_ns: {per_py * 1e9:.1f}   ({py_repeats} calls)")
    print(f"python_over_cpp: {per_py / per_cpp:.1f}")
    print(f"solve_time_ratio: {(t2 - t1) / (t1 - t0):.2f}")
    return 0 if diff <= 1e-9 else 1


if __name__ == "__main__":
    sys.exit(main())
