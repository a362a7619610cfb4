"""Factors written in Python with dvio.CustomFactor, used by the tests and the benchmark
(python/benchmarks/custom_factor_bench.py) next to their C++ counterparts."""
import numpy as np

from . import _core


def python_between_se3(key_i, key_j, measured, noise_model, kernel=None):
    """BetweenFactor<SE3> written in Python: r = measured.local(T_w_i^-1 T_w_j), i.e.
    r = [Log(R_m^T R_i^T R_j), R_m^T (R_i^T (p_j - p_i) - p_m)], with the Jacobians for the
    retraction R <- R Exp(dtheta), p <- p + R dp (tangent [dtheta, dp]):
      d r / d T_i = [[-Jr^-1(r_R) R_j^T R_i, 0], [R_m^T [u]x, -R_m^T]],  u = R_i^T (p_j - p_i)
      d r / d T_j = [[ Jr^-1(r_R),           0], [0,           R_m^T R_i^T R_j]]
    """
    R_m_T = measured.rotation().matrix().T
    p_m = measured.translation()

    def between(this, values, jacobians):
        T_i, T_j = values.at(key_i), values.at(key_j)
        R_i, R_j = T_i.rotation().matrix(), T_j.rotation().matrix()
        u = R_i.T @ (T_j.translation() - T_i.translation())
        r_R = _core.SO3.from_matrix(R_m_T @ R_i.T @ R_j).log()
        r = np.concatenate([r_R, R_m_T @ (u - p_m)])
        if jacobians is not None:
            Jr_inv = _core.SO3.right_jacobian_inverse(r_R)
            J_i = np.zeros((6, 6))
            J_i[:3, :3] = -Jr_inv @ R_j.T @ R_i
            J_i[3:, :3] = R_m_T @ _core.SO3.hat(u)
            J_i[3:, 3:] = -R_m_T
            J_j = np.zeros((6, 6))
            J_j[:3, :3] = Jr_inv
            J_j[3:, 3:] = R_m_T @ R_i.T @ R_j
            jacobians[0] = J_i
            jacobians[1] = J_j
        return r

    return _core.CustomFactor(noise_model, [key_i, key_j], between, [6, 6], kernel=kernel,
                              name="PythonBetweenFactor<SE3>")
