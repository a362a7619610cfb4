#!/usr/bin/python3
"""Plots an estimated trajectory against ground truth (dvio eval --plot, dvio bench).

Usage: /usr/bin/python3 scripts/plot_trajectory.py PAIRS.csv OUT.png [TITLE]

PAIRS.csv is written by dvio (benchmarks/harness/eval_report.cc): one row per
associated pose, columns t_s, gt_x, gt_y, gt_z, est_x, est_y, est_z, ate_m, with the
estimate already aligned to the ground truth. The PNG has four panels: top view (x-y),
3D view, ATE over time, and x/y/z over time (ground truth solid, estimate dashed).
Needs Debian's python3-numpy and python3-matplotlib (scripts/install_deps.sh).
"""
import sys

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402


def main(argv):
    if len(argv) < 3:
        sys.stderr.write(__doc__)
        return 2
    pairs_path, png_path = argv[1], argv[2]
    title = argv[3] if len(argv) > 3 else pairs_path
    try:
        data = np.loadtxt(pairs_path, delimiter=",", comments="#", ndmin=2)
    except (OSError, ValueError) as e:
        sys.stderr.write("plot_trajectory: cannot read %s: %s\n" % (pairs_path, e))
        return 1
    if data.shape[0] == 0 or data.shape[1] != 8:
        sys.stderr.write("plot_trajectory: %s: expected 8 columns and at least one row\n" % pairs_path)
        return 1
    t = data[:, 0] - data[0, 0]
    gt, est, err = data[:, 1:4], data[:, 4:7], data[:, 7]

    fig = plt.figure(figsize=(14, 10))
    fig.suptitle(title)
    ax = fig.add_subplot(2, 2, 1)
    ax.plot(gt[:, 0], gt[:, 1], "k-", lw=1, label="ground truth")
    ax.plot(est[:, 0], est[:, 1], "r--", lw=1, label="estimate (aligned)")
    ax.plot(gt[0, 0], gt[0, 1], "go", label="start")
    ax.set_xlabel("x [m]")
    ax.set_ylabel("y [m]")
    ax.set_title("top view")
    ax.axis("equal")
    ax.legend(loc="best", fontsize="small")

    ax = fig.add_subplot(2, 2, 2, projection="3d")
    ax.plot(gt[:, 0], gt[:, 1], gt[:, 2], "k-", lw=1)
    ax.plot(est[:, 0], est[:, 1], est[:, 2], "r--", lw=1)
    ax.set_xlabel("x [m]")
    ax.set_ylabel("y [m]")
    ax.set_zlabel("z [m]")
    ax.set_title("3D")

    ax = fig.add_subplot(2, 2, 3)
    ax.plot(t, err, "b-", lw=1)
    rmse = float(np.sqrt(np.mean(err ** 2)))
    ax.axhline(rmse, color="b", ls=":", label="rmse %.4f m" % rmse)
    ax.set_xlabel("t [s]")
    ax.set_ylabel("ATE [m]")
    ax.set_title("translation error over time")
    ax.legend(loc="best", fontsize="small")

    ax = fig.add_subplot(2, 2, 4)
    for i, (name, color) in enumerate(zip("xyz", ("r", "g", "b"))):
        ax.plot(t, gt[:, i], color + "-", lw=1, label=name + " gt")
        ax.plot(t, est[:, i], color + "--", lw=1, label=name + " est")
    ax.set_xlabel("t [s]")
    ax.set_ylabel("position [m]")
    ax.set_title("per axis")
    ax.legend(loc="best", fontsize="small", ncol=3)

    fig.tight_layout()
    fig.savefig(png_path, dpi=100)
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv))
