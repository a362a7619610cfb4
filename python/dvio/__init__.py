"""dvio: direct visual-inertial odometry research framework, from Python.

The compiled core (dvio._core, pybind11) exposes dvio's C++ library with numpy in and out:

* Lie groups SO3, SE3, SE2: exp/log, compose (``*``), act, retract/local (the optimizer's
  right-perturbation retraction), quaternions as [w, x, y, z].
* Keys (``X(i)``, ``V(i)``, ``B(i)``, ``L(i)``) and ``Values``.
* ``NoiseModel``, robust kernels (``HuberKernel``, ``CauchyKernel``, ``TukeyKernel``).
* Factors: ``PriorFactor``/``BetweenFactor`` (SE3, SE2, Vector3, ImuBias), ``ImuFactor``,
  ``BiasRandomWalkFactor``, ``RelativePoseFactor``, and ``CustomFactor``: a factor whose
  residual and Jacobians come from a Python function (as GTSAM's CustomFactor).
* ``ImuParams``, ``ImuPreintegration`` (Forster et al. 2017) with its 9x9 covariance.
* ``FactorGraph``, ``Optimizer`` (Levenberg-Marquardt / Gauss-Newton) with a per-iteration
  summary, ``check_jacobians`` (central differences through the retraction).
* g2o pose graphs (``read_g2o``, ``build_pose_graph``, ``initial_estimate``).
* Trajectory files (``read_trajectory``, ``write_tum_trajectory``), IMU csv, and
  evo-compatible evaluation (``evaluate_trajectory``: ATE/RPE after SE3/Sim3/posyaw alignment).
* The system on an EuRoC ASL folder: ``run(dataset, mode="vo" | "vio", out=None)`` returns the frames,
  trajectory, map and summary (and writes the run folder as ``dvio run`` with ``out``);
  ``EurocSource`` and ``System`` feed it event by event (``HAS_SYSTEM`` says the build has it).

Conventions: T_a_b maps frame b to frame a; tangent of a pose is [dtheta, dp] with
R <- R Exp(dtheta), p <- p + R dp; time in integer nanoseconds. See docs/DESIGN.md.
"""

from . import _core
from ._core import *  # noqa: F401,F403

__version__ = "0.1.0"

_PRIORS = {SE3: PriorFactorSE3, SE2: PriorFactorSE2, ImuBias: PriorFactorImuBias}
_BETWEENS = {SE3: BetweenFactorSE3, SE2: BetweenFactorSE2, ImuBias: BetweenFactorImuBias}


def _vector_class(value, table, vector_class):
    cls = table.get(type(value))
    if cls is not None:
        return cls
    try:
        import numpy as np
        if np.asarray(value).shape == (3,):
            return vector_class
    except ImportError:
        pass
    raise TypeError(f"no factor for a value of type {type(value).__name__} (SE3, SE2, ImuBias or a 3-vector)")


def PriorFactor(key, prior, noise_model, kernel=None):
    """PriorFactorSE3/SE2/ImuBias/Vector3, chosen from the type of ``prior``."""
    return _vector_class(prior, _PRIORS, PriorFactorVector3)(key, prior, noise_model, kernel)


def BetweenFactor(key_i, key_j, measured, noise_model, kernel=None):
    """BetweenFactorSE3/SE2/ImuBias/Vector3, chosen from the type of ``measured``."""
    return _vector_class(measured, _BETWEENS, BetweenFactorVector3)(key_i, key_j, measured, noise_model, kernel)


def optimize(graph, values, options=None, constant_keys=()):
    """Optimizes a copy of ``values``; returns (result Values, OptimizerSummary)."""
    result = Values(values)
    summary = Optimizer(graph, options or OptimizerOptions(), set(constant_keys)).optimize(result)
    return result, summary


def evaluate(gt, est, align="se3", max_dt_s=0.01, rpe_segment_lengths_m=None):
    """ATE/RPE of ``est`` against ``gt`` (Trajectory objects or file paths), evo's conventions.

    align: 'none', 'se3', 'sim3' or 'posyaw'. Returns an EvaluationResult.
    """
    if isinstance(gt, str):
        gt = read_trajectory(gt)
    if isinstance(est, str):
        est = read_trajectory(est)
    options = EvaluationOptions()
    options.align = parse_align_mode(align) if isinstance(align, str) else align
    options.max_dt_ns = int(round(max_dt_s * 1e9))
    if rpe_segment_lengths_m is not None:
        options.rpe_segment_lengths_m = list(rpe_segment_lengths_m)
    return evaluate_trajectory(gt, est, options)
