#!/usr/bin/python3
"""Plots estimated against ground-truth IMU biases over time.

Usage: /usr/bin/python3 scripts/plot_biases.py OUT.png TITLE LABEL1 biases1.csv [LABEL2 biases2.csv ...]
       /usr/bin/python3 scripts/plot_biases.py --run OUT.png TITLE RUN_DIR GT.csv

--run: RUN_DIR is a `dvio run --mode vio` folder (biases.csv: t_ns, bg xyz, ba xyz) and GT.csv
an ASL ground truth with biases (17 columns, e.g. EuRoC's state_groundtruth_estimate0 or
../shared/data/euroc/groundtruth/V1_01_easy_vicon2gt.csv); the ground truth is drawn black and
the script prints, per axis, the mean absolute error over the run's second half
(`bias_error_second_half gyro [rad/s]: x y z` and `... accel [m/s^2]: x y z`).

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


def fail(msg):
    sys.stderr.write("plot_biases: %s\n" % msg)
    sys.exit(1)


def load(path, columns):
    try:
        with open(path) as f:
            first = f.readline()
        # A header row without '#' (dvio's biases.csv: t_ns,bg_x,...) is skipped.
        skip = 1 if first[:1].isalpha() else 0
        d = np.loadtxt(path, delimiter=",", comments="#", ndmin=2, skiprows=skip)
    except (OSError, ValueError) as e:
        fail("%s: %s" % (path, e))
    if d.shape[0] < 2 or d.shape[1] < columns:
        fail("%s: need at least 2 rows of %d columns, got %s" % (path, columns, d.shape))
    return d


NAMES = ["gyro x [rad/s]", "gyro y [rad/s]", "gyro z [rad/s]",
         "accel x [m/s^2]", "accel y [m/s^2]", "accel z [m/s^2]"]


def six_panels(out, title, draw):
    """Draws the six bias panels, draw(ax, k) for axis k (gyro xyz, accel xyz), and saves."""
    fig, axes = plt.subplots(2, 3, figsize=(15, 7), sharex=True)
    for k in range(6):
        ax = axes[k // 3][k % 3]
        draw(ax, k)
        ax.set_title(NAMES[k])
        ax.grid(True, alpha=0.3)
        if k >= 3:
            ax.set_xlabel("time [s]")
    axes[0][0].legend(fontsize=8)
    fig.suptitle(title)
    fig.tight_layout()
    fig.savefig(out, dpi=90)


def plot_run(out, title, run_dir, gt_path):
    est = load(run_dir + "/biases.csv", 7)
    gt = load(gt_path, 17)
    t0 = est[0, 0]
    span = (gt[:, 0] >= est[0, 0] - 1e9) & (gt[:, 0] <= est[-1, 0] + 1e9)
    half = est[:, 0] >= est[0, 0] + 0.5 * (est[-1, 0] - est[0, 0])
    errors = []

    def draw(ax, k):
        ax.plot((gt[span, 0] - t0) * 1e-9, gt[span, 11 + k], "k-", lw=2, label="ground truth")
        ax.plot((est[:, 0] - t0) * 1e-9, est[:, 1 + k], lw=1, label="dvio")
        truth = np.interp(est[half, 0], gt[:, 0], gt[:, 11 + k])
        errors.append(np.mean(np.abs(est[half, 1 + k] - truth)))

    six_panels(out, title, draw)
    print("bias_error_second_half gyro [rad/s]: %.5f %.5f %.5f" % tuple(errors[:3]))
    print("bias_error_second_half accel [m/s^2]: %.4f %.4f %.4f" % tuple(errors[3:]))
    return 0


def main(argv):
    if len(argv) == 6 and argv[1] == "--run":
        return plot_run(argv[2], argv[3], argv[4], argv[5])
    if len(argv) < 5 or (len(argv) - 3) % 2:
        sys.stderr.write(__doc__)
        return 2
    out, title = argv[1], argv[2]
    runs = [(argv[i], np.loadtxt(argv[i + 1], delimiter=",", comments="#", ndmin=2))
            for i in range(3, len(argv), 2)]
    t0 = runs[0][1][0, 0]
    gt = runs[0][1]

    def draw(ax, k):
        ax.plot((gt[:, 0] - t0) * 1e-9, gt[:, 7 + k], "k-", lw=2, label="ground truth")
        for label, d in runs:
            ax.plot((d[:, 0] - t0) * 1e-9, d[:, 1 + k], lw=1, label=label)

    six_panels(out, title, draw)
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv))
