"""Trajectory files and evaluation (ATE/RPE with alignment) through the bindings."""
import csv

import numpy as np
import pytest

import dvio
from conftest import require_data


def circle_trajectory(n=200):
    t_ns = (np.arange(n) * 50_000_000).astype(np.int64)
    a = np.linspace(0, 2 * np.pi, n)
    p = np.stack([2 * np.cos(a), 2 * np.sin(a), 0.3 * np.sin(3 * a)], axis=1)
    q = np.stack([np.cos(a / 2), np.zeros(n), np.zeros(n), np.sin(a / 2)], axis=1)
    return dvio.Trajectory.from_arrays(t_ns, p, q)


def test_tum_and_asl_round_trip(tmp_path):
    traj = circle_trajectory()
    for name, writer in [("t.txt", dvio.write_tum_trajectory), ("t.csv", dvio.write_asl_pose_csv)]:
        path = tmp_path / name
        writer(str(path), traj)
        back = dvio.read_trajectory(str(path))
        assert np.array_equal(back.t_ns, traj.t_ns)
        assert np.allclose(back.positions, traj.positions, atol=1e-12)
        assert np.allclose(np.abs(np.sum(back.quaternions * traj.quaternions, axis=1)), 1.0, atol=1e-12)
    bad = tmp_path / "bad.txt"
    bad.write_text("1.0 0 0 0 0 0 0 1\n2.0 0 0 nan 0 0 0 1\n")
    with pytest.raises(Exception, match="bad.txt:2"):
        dvio.read_trajectory(str(bad))


def test_sim3_alignment_recovers_a_known_transform():
    gt = circle_trajectory()
    R = dvio.SO3.exp(np.array([0.1, -0.4, 1.0]))
    s, t = 0.37, np.array([1.0, -2.0, 0.5])
    est_p = np.array([R.inverse().act((p - t) / s) for p in gt.positions])   # gt = s R est + t
    est = dvio.Trajectory.from_arrays(gt.t_ns, est_p, gt.quaternions)
    a = dvio.align_positions(est.positions, gt.positions, dvio.AlignMode.SIM3)
    assert a.scale == pytest.approx(s, rel=1e-10)
    assert np.allclose(a.T_gt_est.translation(), t, atol=1e-9)
    result = dvio.evaluate(gt, est, align="sim3")
    assert result.ate_m.rmse < 1e-9 and result.num_pairs == len(gt)
    assert result.sim3_scale == pytest.approx(s, rel=1e-10)
    se3 = dvio.evaluate(gt, est, align="se3")
    assert se3.ate_m.rmse > 0.1          # scale is not free under SE3
    assert result.p_gt.shape == (len(gt), 3)


def test_ate_matches_evo_on_vins_mono_v1_01():
    ref = require_data("estimates/vins_mono/evo_ape_reference.csv")
    est_path = require_data("estimates/vins_mono/V1_01.tum")
    gt_path = require_data("euroc/groundtruth/V1_01_easy.txt")
    rows = [r for r in csv.DictReader(l for l in open(ref) if not l.startswith("#"))]
    row = next(r for r in rows if r["sequence"] == "V1_01" and r["algorithm"] == "vins")
    result = dvio.evaluate(str(gt_path), str(est_path), align="se3")
    assert result.ate_m.rmse == pytest.approx(float(row["rmse_m"]), abs=1e-5)
    assert result.ate_m.max == pytest.approx(float(row["max_m"]), abs=1e-5)
    assert len(result.rpe_segments) == 5 and result.completion > 0.9
