#!/usr/bin/env python3
"""Load a g2o pose graph, solve it with dvio's Levenberg-Marquardt, plot before and after.

    PYTHONPATH=build/python /usr/bin/python3 python/examples/pose_graph.py \
        ../shared/data/posegraph/intel.g2o --init odometry --plot intel.png

Uses Debian's /usr/bin/python3 (numpy, matplotlib: python3-numpy, python3-matplotlib). 2D
graphs are drawn in the plane, 3D graphs as their x-y projection. Prints the objective
before and after (SE-Sync's objective for --cost sesync, g2o's chi2 for --cost g2o).
"""
import argparse
import sys

import numpy as np

import dvio


def positions(values, g2o):
    ids = g2o.vertex_ids()
    return np.array([values[dvio.X(i)].translation()[:2] for i in ids])


def main(argv=None):
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("input", help="g2o file (VERTEX_SE2/EDGE_SE2 or VERTEX_SE3:QUAT/EDGE_SE3:QUAT)")
    parser.add_argument("--init", default="odometry", choices=["file", "odometry", "chordal"],
                        help="initial estimate (default odometry: compose the edges along a spanning tree)")
    parser.add_argument("--cost", default="sesync", choices=["sesync", "g2o"])
    parser.add_argument("--plot", default="pose_graph.png", help="output PNG (before/after)")
    parser.add_argument("--output", help="write the solved graph as g2o")
    parser.add_argument("--max-iterations", type=int, default=100)
    args = parser.parse_args(argv)

    g2o = dvio.read_g2o(args.input, allow_indefinite_information=True)
    problem = dvio.build_pose_graph(g2o, args.cost)
    initial = dvio.initial_estimate(g2o, args.init)
    objective = dvio.sesync_objective if args.cost == "sesync" else dvio.g2o_chi2
    options = dvio.OptimizerOptions()
    options.max_iterations = args.max_iterations
    solved, summary = dvio.optimize(problem.graph, initial, options, problem.constant_keys)
    print(f"{g2o.path}: {g2o.num_vertices()} poses, {g2o.num_edges()} edges ({g2o.dim}D)")
    print(f"LM: {len(summary.iterations)} iterations, {summary.termination}, {summary.total_time_s:.3f} s")
    print(f"objective before: {objective(g2o, initial):.10g}")
    print(f"objective: {objective(g2o, solved):.10g}")

    if args.output:
        dvio.store_poses(solved, g2o)
        dvio.write_g2o(g2o, args.output)

    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    before, after = positions(initial, g2o), positions(solved, g2o)
    fig, axes = plt.subplots(1, 2, figsize=(12, 6))
    for ax, xy, title in [(axes[0], before, f"initial ({args.init})"), (axes[1], after, "after LM")]:
        ax.plot(xy[:, 0], xy[:, 1], "-", lw=0.6, color="tab:blue")
        ax.set_title(f"{title}: objective {objective(g2o, initial if xy is before else solved):.4g}")
        ax.set_aspect("equal", adjustable="datalim")
        ax.set_xlabel("x [m]")
        ax.set_ylabel("y [m]")
    fig.suptitle(g2o.path)
    fig.tight_layout()
    fig.savefig(args.plot, dpi=110)
    print(f"plot: {args.plot}")
    return 0 if summary.converged else 1


if __name__ == "__main__":
    sys.exit(main())
