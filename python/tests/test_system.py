"""Running the system on a dataset folder from Python (dvio.run, dvio.System)."""
import os
import pathlib
import subprocess

import numpy as np
import pytest

import dvio

pytestmark = pytest.mark.skipif(not dvio.HAS_SYSTEM, reason="this build has no system library (vio/)")


@pytest.fixture(scope="module")
def sequence(tmp_path_factory):
    """A 5 s EuRoC-replay sequence rendered by `dvio synth` (procedural flight, seed 1)."""
    bin_dir = os.environ.get("DVIO_BIN_DIR")
    dvio_bin = pathlib.Path(bin_dir) / "dvio" if bin_dir else None
    if dvio_bin is None or not dvio_bin.exists():
        pytest.skip("the dvio program is needed to render the test sequence (set DVIO_BIN_DIR)")
    out = tmp_path_factory.mktemp("seq") / "seq"
    run = subprocess.run([str(dvio_bin), "synth", "--seed", "1", "--duration", "5", "--out", str(out)],
                         capture_output=True, text=True, timeout=600)
    assert run.returncode == 0, run.stdout + run.stderr
    return out / "mav0"


def test_run_vo_on_a_folder_and_evaluate(sequence, tmp_path):
    out = tmp_path / "run"
    result = dvio.run(str(sequence), mode="vo", out=str(out))
    n_images = dvio.EurocSource(str(sequence)).num_images()
    assert len(result.frames) == n_images
    assert [f.id for f in result.frames] == list(range(n_images))
    traj = result.trajectory()
    assert len(traj) > 0.7 * n_images, result.summary.results
    assert result.summary.counts["frames"] == n_images
    assert result.map_points.shape[1] == 3 and len(result.map_points) > 100
    # the run folder holds the same trajectory
    written = dvio.read_trajectory(str(out / "trajectory.txt"))
    assert np.array_equal(written.t_ns, traj.t_ns)
    assert np.allclose(written.positions, traj.positions, atol=1e-9)
    for name in ["keyframes.txt", "map.ply", "timing.csv", "summary.yaml", "options.yaml"]:
        assert (out / name).exists(), name
    # keyframes(): the final keyframe poses, as keyframes.txt holds them (not the online ones)
    kf = result.keyframes()
    written_kf = dvio.read_trajectory(str(out / "keyframes.txt"))
    assert len(kf) > 3 and np.array_equal(written_kf.t_ns, kf.t_ns)
    assert np.allclose(written_kf.positions, kf.positions, atol=1e-6)
    online = {t: p for t, p in zip(traj.t_ns, traj.positions)}
    moved = max(np.linalg.norm(p - online[t]) for t, p in zip(kf.t_ns, kf.positions))
    assert moved > 0, "final keyframe poses equal the online ones: the BA moved nothing?"
    # final_trajectory(): every posed frame again, from the final keyframe poses (as
    # trajectory_final.txt); its keyframes sit exactly at the final keyframe poses
    fin = result.final_trajectory()
    written_fin = dvio.read_trajectory(str(out / "trajectory_final.txt"))
    assert np.array_equal(fin.t_ns, traj.t_ns) and np.array_equal(written_fin.t_ns, fin.t_ns)
    assert np.allclose(written_fin.positions, fin.positions, atol=1e-6)
    final_at = {t: p for t, p in zip(fin.t_ns, fin.positions)}
    assert max(np.linalg.norm(p - final_at[t]) for t, p in zip(kf.t_ns, kf.positions)) < 1e-6
    # monocular VO: Sim(3) alignment against the sequence's ground truth
    gt = dvio.read_trajectory(str(sequence / "state_groundtruth_estimate0" / "data.csv"))
    ev = dvio.evaluate(gt, traj, align="sim3")
    assert ev.ate_m.rmse < 0.05 * ev.gt_path_length_m, (ev.ate_m.rmse, ev.gt_path_length_m)


def test_streaming_system_matches_run(sequence):
    source = dvio.EurocSource(str(sequence), duration_s=3.0)
    system = dvio.System(dvio.SystemOptions("vo"), source.camera(), vignette=source.default_vignette())
    images = 0
    while (event := source.next()) is not None:
        kind, t_ns, payload, origin = event
        if kind == "imu":
            system.add_imu(payload)
        else:
            assert payload.dtype == np.uint8 and payload.ndim == 2
            system.add_image(t_ns, payload, origin)
            images += 1
    summary = system.finish()
    assert summary.counts["frames"] == images
    batch = dvio.run(str(sequence), duration_s=3.0)
    a, b = system.trajectory(), batch.trajectory()
    assert np.array_equal(a.t_ns, b.t_ns)
    assert len(a) > 0
    assert np.allclose(a.positions, b.positions, atol=1e-12)   # deterministic, same inputs


def test_bad_dataset_is_a_clear_error(tmp_path):
    with pytest.raises(Exception, match=str(tmp_path / "nothing")):
        dvio.run(str(tmp_path / "nothing"))
    with pytest.raises(Exception, match="mode"):
        dvio.SystemOptions("nonsense")


def test_run_vio_is_metric(sequence, tmp_path):
    """mode="vio" as `dvio run --mode vio`: the dataset's IMU noise, the visual-inertial
    alignment, a metric trajectory (SE(3), no scale) and the vio options written."""
    out = tmp_path / "vio"
    result = dvio.run(str(sequence), mode="vio", out=str(out))
    assert "vi_init_scale" in result.summary.results, result.summary.results
    traj = result.trajectory()
    gt = dvio.read_trajectory(str(sequence / "state_groundtruth_estimate0" / "data.csv"))
    ev = dvio.evaluate(gt, traj, align="se3")
    assert ev.ate_m.rmse < 0.01 * ev.gt_path_length_m, (ev.ate_m.rmse, ev.gt_path_length_m)
    options = (out / "options.yaml").read_text()
    assert "backend:" in options and "vio:" in options
    # the dataset's imu0 noise reached the backend (EuRoC-replay writes the ADIS16448 values)
    assert "gyro_noise_density: 0.00016968" in options
    with pytest.raises(Exception, match="needs an IMU stream"):
        _run_without_imu(sequence, tmp_path)


def _run_without_imu(sequence, tmp_path):
    """The same folder without imu0: mode vio is a clear error."""
    import shutil
    copy = tmp_path / "no_imu" / "mav0"
    shutil.copytree(sequence, copy, ignore=shutil.ignore_patterns("imu0"))
    dvio.run(str(copy), mode="vio", duration_s=1.0)
