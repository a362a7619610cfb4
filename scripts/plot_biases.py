#!/usr/bin/python3
"""Plots estimated against ground-truth IMU biases over time (dvio backend-replay).

Usage: /usr/bin/python3 scripts/plot_biases.py OUT.png TITLE LABEL1 biases1.csv [LABEL2 biases2.csv ...]

Each biases.csv is written by `dvio backend-replay` (app/backend_replay_command.cc):
t_ns, est_bg xyz [rad/s], est_ba xyz [m/s^2], gt_bg xyz, gt_ba xyz. The ground truth of the
first file is drawn black; each estimate in its own colour. Six panels: gyro x/y/z and
accel x/y/z. Needs python3-numpy and python3-matplotlib.
"""
import sys

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402


def main(argv):
    if len(argv) < 5 or (len(argv) - 3) % 2:
        sys.stderr.write(__doc__)
        return 2
    out, title = argv[1], argv[2]
    runs = [(argv[i], np.loadtxt(argv[i + 1], delimiter=",", comments="#", ndmin=2))
            for i in range(3, len(argv), 2)]
    fig, axes = plt.subplots(2, 3, figsize=(15, 7), sharex=True)
    names = ["gyro x [rad/s]", "gyro y [rad/s]", "gyro z [rad/s]",
             "accel x [m/s^2]", "accel y [m/s^2]", "accel z [m/s^2]"]
    t0 = runs[0][1][0, 0]
    for k in range(6):
        ax = axes[k // 3][k % 3]
        gt = runs[0][1]
        ax.plot((gt[:, 0] - t0) * 1e-9, gt[:, 7 + k], "k-", lw=2, label="ground truth")
        for label, d in runs:
            ax.plot((d[:, 0] - t0) * 1e-9, d[:, 1 + k], lw=1, label=label)
        ax.set_title(names[k])
        ax.grid(True, alpha=0.3)
        if k >= 3:
            ax.set_xlabel("time [s]")
    axes[0][0].legend(fontsize=8)
    fig.suptitle(title)
    fig.tight_layout()
    fig.savefig(out, dpi=90)
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv))
