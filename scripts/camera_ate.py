#!/usr/bin/python3
"""Camera-frame Sim(3) ATE and local scale drift of a monocular dvio run (issue 13).

Usage: /usr/bin/python3 scripts/camera_ate.py RUN_DIR DATASET_MAV0 [--window S] [--plot OUT.png]
       [--label NAME]

RUN_DIR is a `dvio run --out` folder (trajectory.txt = online poses, keyframes.txt = final
keyframe poses, both TUM: t[s] x y z qx qy qz qw, body frame). DATASET_MAV0 is the EuRoC-layout
mav0 folder (state_groundtruth_estimate0/data.csv, cam0/sensor.yaml T_BS). A monocular run's
body pose carries the metric lever arm T_b_c under an arbitrary scale (docs/DESIGN.md), so both
estimate and truth are moved to the camera (T_w_b * T_b_c) before the Sim(3) (Umeyama) fit.

Prints one line per file: ATE RMSE [m], % of the ground-truth camera path over the aligned
span, and the local scale (Sim(3) scale of the poses in a sliding window of --window seconds,
default 3, divided by the global scale): min, max and max/min - 1 ("drift"). A run with
several segments (segments.csv: re-initializations) gets one line over all ([all], one
Sim(3), misleading) and one per segment, each aligned on its own. A segment whose
local scale leaves [0.9, 1.1] drifts by more than 10 %. --plot writes the local scale over time.
Exit 1 with a message naming the file on unreadable input. Needs Debian's python3-numpy.
"""
import os
import sys

import numpy as np


def fail(msg):
    sys.stderr.write("camera_ate: %s\n" % msg)
    sys.exit(1)


def quat_to_rot(qw, qx, qy, qz):
    n = np.sqrt(qw * qw + qx * qx + qy * qy + qz * qz)
    qw, qx, qy, qz = qw / n, qx / n, qy / n, qz / n
    return np.array([
        [1 - 2 * (qy * qy + qz * qz), 2 * (qx * qy - qz * qw), 2 * (qx * qz + qy * qw)],
        [2 * (qx * qy + qz * qw), 1 - 2 * (qx * qx + qz * qz), 2 * (qy * qz - qx * qw)],
        [2 * (qx * qz - qy * qw), 2 * (qy * qz + qx * qw), 1 - 2 * (qx * qx + qy * qy)]])


def load_tum(path):
    rows = []
    with open(path) as f:
        for lineno, line in enumerate(f, 1):
            s = line.strip()
            if not s or s.startswith("#"):
                continue
            v = s.split()
            if len(v) != 8:
                fail("%s:%d: expected 8 columns, got %d" % (path, lineno, len(v)))
            try:
                rows.append([float(x) for x in v])
            except ValueError:
                fail("%s:%d: not a number" % (path, lineno))
    if not rows:
        fail("%s: no poses" % path)
    a = np.array(rows)
    t = a[:, 0]
    R = np.array([quat_to_rot(r[7], r[4], r[5], r[6]) for r in a])
    return t, R, a[:, 1:4]


def load_asl_gt(path):
    try:
        a = np.loadtxt(path, delimiter=",", comments="#", ndmin=2)
    except (OSError, ValueError) as e:
        fail("%s: %s" % (path, e))
    if a.shape[0] == 0 or a.shape[1] < 8:
        fail("%s: expected ASL ground truth (t_ns, p xyz, q wxyz, ...)" % path)
    t = a[:, 0] * 1e-9
    R = np.array([quat_to_rot(r[4], r[5], r[6], r[7]) for r in a])
    return t, R, a[:, 1:4]


def load_T_bs(path):
    try:
        text = open(path).read()
    except OSError as e:
        fail("%s: %s" % (path, e))
    i = text.find("T_BS")
    j = text.find("data:", i) if i >= 0 else -1
    if j < 0:
        fail("%s: no T_BS data" % path)
    k, e = text.find("[", j), text.find("]", j)
    try:
        v = [float(x) for x in text[k + 1:e].replace("\n", " ").split(",")]
    except ValueError:
        fail("%s: T_BS data is not 16 numbers" % path)
    if len(v) != 16:
        fail("%s: T_BS data has %d numbers, need 16" % (path, len(v)))
    return np.array(v).reshape(4, 4)


def umeyama(src, dst):
    """s, R, t minimizing |dst - (s R src + t)|^2."""
    mu_s, mu_d = src.mean(0), dst.mean(0)
    xs, xd = src - mu_s, dst - mu_d
    C = xd.T @ xs / len(src)
    U, D, Vt = np.linalg.svd(C)
    S = np.eye(3)
    if np.linalg.det(U) * np.linalg.det(Vt) < 0:
        S[2, 2] = -1
    R = U @ S @ Vt
    var = (xs ** 2).sum() / len(src)
    s = np.trace(np.diag(D) @ S) / var if var > 0 else 1.0
    return s, R, mu_d - s * R @ mu_s


def camera_positions(R, p, T_bc):
    return p + np.einsum("nij,j->ni", R, T_bc[:3, 3])


def associate(t_est, t_gt, max_dt=0.02):
    idx = np.clip(np.searchsorted(t_gt, t_est), 1, len(t_gt) - 1)
    prev = idx - 1
    pick = np.where(np.abs(t_gt[prev] - t_est) < np.abs(t_gt[idx] - t_est), prev, idx)
    ok = np.abs(t_gt[pick] - t_est) <= max_dt
    return np.nonzero(ok)[0], pick[ok]


def load_segment_starts(path):
    """First t [s] of every segment from a run's segments.csv (empty if absent)."""
    if not os.path.exists(path):
        return []
    starts = []
    with open(path) as f:
        for lineno, line in enumerate(f, 1):
            v = line.strip().split(",")
            if lineno == 1 or len(v) < 3:
                continue
            try:
                starts.append(int(v[2]) * 1e-9)
            except ValueError:
                fail("%s:%d: first_t_ns is not an integer" % (path, lineno))
    return starts


def evaluate(est_path, gt, T_bc, window, span=None):
    t_gt, R_gt, p_gt = gt
    t, R, p = load_tum(est_path)
    if span is not None:
        keep = (t >= span[0] - 1e-6) & (t < span[1] - 1e-6)
        if keep.sum() < 3:
            return None
        t, R, p = t[keep], R[keep], p[keep]
    ie, ig = associate(t, t_gt)
    if len(ie) < 3:
        fail("%s: only %d poses match the ground truth in time" % (est_path, len(ie)))
    c_est = camera_positions(R[ie], p[ie], T_bc)
    c_gt = camera_positions(R_gt[ig], p_gt[ig], T_bc)
    s, Ra, ta = umeyama(c_est, c_gt)
    err = np.linalg.norm(c_gt - (s * (Ra @ c_est.T).T + ta), axis=1)
    rmse = float(np.sqrt((err ** 2).mean()))
    # Path of the ground-truth camera over the aligned span (all ground-truth samples).
    span = (t_gt >= t[ie[0]]) & (t_gt <= t[ie[-1]])
    cg = camera_positions(R_gt[span], p_gt[span], T_bc)
    path = float(np.linalg.norm(np.diff(cg, axis=0), axis=1).sum())
    tt = t[ie]
    ts, scales = [], []
    for k in range(len(tt)):
        m = (tt >= tt[k] - window / 2) & (tt <= tt[k] + window / 2)
        if m.sum() < 4:
            continue
        xs = c_est[m]
        if np.linalg.norm(c_gt[m] - c_gt[m].mean(0), axis=1).max() < 0.05:
            continue  # too little motion in the window for a scale
        s_loc, _, _ = umeyama(xs, c_gt[m])
        ts.append(tt[k] - tt[0])
        scales.append(s_loc / s)
    return rmse, path, np.array(ts), np.array(scales)


def main(argv):
    args = argv[1:]
    window, plot, label = 3.0, None, None
    pos = []
    i = 0
    while i < len(args):
        if args[i] == "--window":
            window = float(args[i + 1]); i += 2
        elif args[i] == "--plot":
            plot = args[i + 1]; i += 2
        elif args[i] == "--label":
            label = args[i + 1]; i += 2
        elif args[i] in ("-h", "--help"):
            sys.stdout.write(__doc__); return 0
        else:
            pos.append(args[i]); i += 1
    if len(pos) != 2:
        sys.stderr.write(__doc__)
        return 2
    run, mav0 = pos
    gt = load_asl_gt(os.path.join(mav0, "state_groundtruth_estimate0", "data.csv"))
    T_bc = load_T_bs(os.path.join(mav0, "cam0", "sensor.yaml"))
    curves = []
    starts = load_segment_starts(os.path.join(run, "segments.csv"))
    spans = [None]
    if len(starts) > 1:  # each segment has its own scale and gauge: aligned on its own
        spans += [(a, b) for a, b in zip(starts, starts[1:] + [float("inf")])]
    for name, span in [(n, sp) for n in ("trajectory.txt", "keyframes.txt") for sp in spans]:
        path = os.path.join(run, name)
        if not os.path.exists(path):
            print("%-14s missing" % name)
            continue
        res = evaluate(path, gt, T_bc, window, span)
        if res is None:
            continue
        rmse, length, ts, sc = res
        if span is not None:
            name = "%s[seg %d]" % (name, spans.index(span) - 1)
        elif len(spans) > 1:
            name = "%s[all]" % name
        pct = 100.0 * rmse / length if length > 0 else float("nan")
        if len(sc):
            drift = sc.max() / sc.min() - 1.0
            print("%-22s ate_m %.4f path_m %.2f ate_pct %.4f scale_min %.3f scale_max %.3f drift %.3f" %
                  (name, rmse, length, pct, sc.min(), sc.max(), drift))
        else:
            print("%-22s ate_m %.4f path_m %.2f ate_pct %.4f (no scale windows)" % (name, rmse, length, pct))
        curves.append((name, ts, sc))
    if plot and curves:
        import matplotlib
        matplotlib.use("Agg")
        import matplotlib.pyplot as plt
        fig, ax = plt.subplots(figsize=(9, 4))
        for name, ts, sc in curves:
            ax.plot(ts, sc, label=name)
        ax.axhspan(0.9, 1.1, color="0.9", zorder=0)
        ax.set_xlabel("time in segment [s]")
        ax.set_ylabel("local / global Sim(3) scale (%.1f s window)" % window)
        ax.set_title(label or run)
        ax.legend()
        fig.tight_layout()
        fig.savefig(plot, dpi=90)
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv))
