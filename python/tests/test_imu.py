"""IMU preintegration and the IMU factors through the bindings."""
import csv

import numpy as np
import pytest

import dvio
from conftest import require_data


def constant_motion_samples(omega, accel, rate_hz=200.0, seconds=1.0):
    n = int(rate_hz * seconds) + 1
    t_ns = (np.arange(n) * (1e9 / rate_hz)).astype(np.int64)
    return t_ns, np.tile(omega, (n, 1)), np.tile(accel, (n, 1))


def test_preintegration_of_constant_rotation_rate_and_force():
    omega = np.array([0.1, -0.2, 0.3])
    accel = np.array([0.5, 0.0, 9.81])
    t, g, a = constant_motion_samples(omega, accel)
    params = dvio.ImuParams()
    params.scheme = dvio.ImuIntegrationScheme.EULER
    pim = dvio.ImuPreintegration.integrate_arrays(params, dvio.ImuBias(), t, g, a, int(t[0]), int(t[-1]))
    assert pim.dt == pytest.approx(1.0)
    assert pim.num_steps == len(t) - 1
    assert np.allclose(pim.delta_R().log(), omega * 1.0, atol=1e-12)
    # dv = sum_k dR_k a dt (Euler): compare with the same sum in numpy
    dt = 1.0 / 200.0
    dv = sum(dvio.SO3.exp(omega * dt * k).matrix() @ accel * dt for k in range(len(t) - 1))
    assert np.allclose(pim.delta_v(), dv, atol=1e-9)
    cov = pim.covariance()
    assert cov.shape == (9, 9)
    assert np.allclose(cov, cov.T, atol=1e-18)
    assert np.all(np.linalg.eigvalsh(cov) > 0)
    # rotation block grows like sigma_g^2 t (white gyro noise)
    sigma_g = params.gyro_noise_density
    assert np.trace(cov[:3, :3]) / 3 == pytest.approx(sigma_g ** 2 * 1.0, rel=1e-2)


def test_same_result_from_sample_objects_and_from_arrays():
    t, g, a = constant_motion_samples(np.array([0.0, 0.1, 0.0]), np.array([0.2, 0.0, 9.7]), seconds=0.2)
    params = dvio.ImuParams()
    samples = dvio.imu_samples_from_arrays(t, g, a)
    p1 = dvio.ImuPreintegration.integrate(params, dvio.ImuBias(), samples, int(t[0]), int(t[-1]))
    p2 = dvio.ImuPreintegration.integrate_arrays(params, dvio.ImuBias(), t, g, a, int(t[0]), int(t[-1]))
    assert np.array_equal(p1.delta_p(), p2.delta_p())
    assert np.array_equal(p1.covariance(), p2.covariance())


def test_bad_imu_input_is_an_error_naming_the_sample():
    t, g, a = constant_motion_samples(np.zeros(3), np.array([0, 0, 9.81]), seconds=0.1)
    g[5, 1] = np.nan
    with pytest.raises(ValueError, match="NaN|nan|finite"):
        dvio.ImuPreintegration.integrate_arrays(dvio.ImuParams(), dvio.ImuBias(), t, g, a, int(t[0]), int(t[-1]))


def test_imu_params_fields_and_yaml(tmp_path):
    p = dvio.ImuParams()
    p.gyro_noise_inflation = 10.0
    p.max_sample_gap_ns = 123
    path = tmp_path / "imu.yaml"
    path.write_text(p.to_yaml())
    q = dvio.ImuParams.from_options_yaml(str(path))
    assert q.gyro_noise_inflation == 10.0 and q.max_sample_gap_ns == 123
    assert q.accel_noise_density == p.accel_noise_density


def test_imu_factor_jacobians_and_prediction(rng):
    t, g, a = constant_motion_samples(np.array([0.2, 0.1, -0.3]), np.array([1.0, -0.5, 9.9]), seconds=0.5)
    params = dvio.ImuParams()
    bias = dvio.ImuBias(np.array([0.01, 0.0, -0.01]), np.array([0.05, 0.0, 0.0]))
    pim = dvio.ImuPreintegration.integrate_arrays(params, bias, t, g, a, int(t[0]), int(t[-1]))
    state_i = dvio.NavState(dvio.SO3.exp(rng.normal(size=3)), rng.normal(size=3), rng.normal(size=3))
    state_j = pim.predict(state_i, bias)
    v = dvio.Values()
    v.insert(dvio.X(0), dvio.SE3(state_i.R_w_b, state_i.p_w_b))
    v.insert(dvio.V(0), state_i.v_w_b)
    v.insert(dvio.X(1), dvio.SE3(state_j.R_w_b, state_j.p_w_b))
    v.insert(dvio.V(1), state_j.v_w_b)
    v.insert(dvio.B(0), bias)
    f = dvio.ImuFactor(dvio.X(0), dvio.V(0), dvio.X(1), dvio.V(1), dvio.B(0), pim)
    assert np.abs(f.unwhitened_residual(v)).max() < 1e-9   # the prediction satisfies the factor
    moved = dvio.randomly_perturbed(v, 0.3, 7)               # large residuals
    assert dvio.check_jacobians(f, moved).ok
    rw = dvio.BiasRandomWalkFactor(dvio.B(0), dvio.B(1), 0.5, params)
    moved.insert(dvio.B(1), dvio.ImuBias(np.ones(3) * 0.1, np.ones(3)))
    assert dvio.check_jacobians(rw, moved).ok


def test_agrees_with_gtsam_on_real_v1_01():
    vectors = require_data("euroc/imu_test_vectors/gtsam_preintegration_V1_01.csv")
    imu_path = require_data("euroc/V1_01_easy_head/mav0/imu0/data.csv")
    samples = dvio.read_imu_csv(str(imu_path))
    params = dvio.ImuParams()
    params.scheme = dvio.ImuIntegrationScheme.EULER      # GTSAM holds each sample constant
    rows = [r for r in csv.reader(l for l in open(vectors) if not l.startswith("#"))][1:]
    assert len(rows) == 32
    for r in rows:
        d = [float(x) for x in r]
        bias = dvio.ImuBias(np.array(d[3:6]), np.array(d[6:9]))
        pim = dvio.ImuPreintegration.integrate(params, bias, samples, int(r[0]), int(r[1]))
        assert pim.num_steps == int(r[2])
        dR = dvio.SO3.from_quaternion(np.array(d[10:14]))
        assert np.linalg.norm((dR.inverse() * pim.delta_R()).log()) < 1e-5
        assert np.linalg.norm(pim.delta_v() - d[14:17]) < 1e-5 * max(1.0, np.linalg.norm(d[14:17]))
        assert np.linalg.norm(pim.delta_p() - d[17:20]) < 1e-5 * max(1.0, np.linalg.norm(d[17:20]))
        # covariance: GTSAM order [dtheta, dp, dv], rotation in its own tangent (Jr away)
        cov_g = np.array(d[20:101]).reshape(9, 9)
        P = np.zeros((9, 9))
        P[0:3, 0:3] = dvio.SO3.right_jacobian(dR.log())
        P[3:6, 6:9] = np.eye(3)
        P[6:9, 3:6] = np.eye(3)
        expected = P @ cov_g @ P.T
        assert np.linalg.norm(pim.covariance() - expected) / np.linalg.norm(expected) < 1e-4
