// Windowed photometric bundle adjustment (DSO TPAMI 2018 sec. II-C / IV-A; see
// photometric_ba.h).
#include "dvio/frontend/photometric_ba.h"

#include <Eigen/Cholesky>
#include <algorithm>
#include <cmath>

namespace dvio {
namespace {

constexpr int kKf = 8;  // unknowns per keyframe: [dtheta (3), dp (3), a, b]

// Host intensities of a point's pattern.
std::array<float, kPatternSize> HostPattern(const PyramidLevel& image, const Eigen::Vector2d& pixel) {
  std::array<float, kPatternSize> out;
  for (int k = 0; k < kPatternSize; ++k) {
    out[k] = image.InterpolateIntensity(static_cast<float>(pixel.x() + kResidualPattern[k][0]),
                                        static_cast<float>(pixel.y() + kResidualPattern[k][1]));
  }
  return out;
}

// Frame-pair table, index h * n + t.
std::vector<PhotometricBAFramePair> FramePairs(const std::vector<PhotometricBAKeyframe>& k) {
  const size_t n = k.size();
  std::vector<PhotometricBAFramePair> out(n * n);
  for (size_t h = 0; h < n; ++h) {
    for (size_t t = 0; t < n; ++t) {
      if (h != t) out[h * n + t] = PhotometricBAFramePair(k[h].T_w_c, k[h].brightness, k[t].T_w_c, k[t].brightness);
    }
  }
  return out;
}

double HuberEnergy(double r, double k) {
  const double a = std::abs(r);
  return a <= k ? r * r : k * (2.0 * a - k);
}

// Tangent of `current` relative to `initial` in the update's convention
// (current = initial (Exp(dtheta), dp)).
Eigen::Matrix<double, 6, 1> PoseDelta(const SE3& initial, const SE3& current) {
  const SE3 d = initial.inverse() * current;
  Eigen::Matrix<double, 6, 1> x;
  x.head<3>() = d.rotation().Log();
  x.tail<3>() = d.translation();
  return x;
}

}  // namespace

PhotometricBASummary RunPhotometricBA(const PinholeCamera& camera, const PhotometricBAOptions& options,
                                      std::vector<PhotometricBAKeyframe>* keyframes_io,
                                      std::vector<PhotometricBAPoint>* points_io) {
  PhotometricBASummary summary;
  std::vector<PhotometricBAKeyframe>& kfs = *keyframes_io;
  std::vector<PhotometricBAPoint>& pts = *points_io;
  const int nk = static_cast<int>(kfs.size());
  const int fixed = std::clamp(options.fixed_keyframes, 1, std::max(1, nk));
  const int nfree = nk - fixed;
  if (nk < 2 || pts.empty()) return summary;
  const int dim = kKf * nfree;
  const double k_huber = options.huber_threshold;
  std::vector<std::array<float, kPatternSize>> host_pattern(pts.size());
  for (size_t i = 0; i < pts.size(); ++i) host_pattern[i] = HostPattern(*kfs[pts[i].host].image, pts[i].pixel);

  // Pair states, decided at every linearization: 0 out of view, 1 used, 2 outlier.
  std::vector<uint8_t> pair(pts.size() * nk, 0);
  std::vector<SE3> initial_T;  // the values before this call (for the priors)
  std::vector<AffineBrightness> initial_ab;
  for (const PhotometricBAKeyframe& k : kfs) {
    initial_T.push_back(k.T_w_c);
    initial_ab.push_back(k.brightness);
  }

  auto prior_energy = [&](const std::vector<PhotometricBAKeyframe>& k) {
    double e = 0.0;
    for (int f = fixed; f < nk; ++f) {
      e += options.pose_prior_weight * PoseDelta(initial_T[f], k[f].T_w_c).squaredNorm();
      const double da = k[f].brightness.a - initial_ab[f].a, db = k[f].brightness.b - initial_ab[f].b;
      e += options.brightness_prior_weight * (da * da + db * db);
    }
    return e;
  };
  // Energy over the used pairs (leaving the image costs outlier_energy).
  auto energy_of = [&](const std::vector<PhotometricBAKeyframe>& k, const std::vector<double>& rho) {
    const std::vector<PhotometricBAFramePair> fps = FramePairs(k);
    double e = 0.0;
    for (size_t i = 0; i < pts.size(); ++i) {
      for (int t = 0; t < nk; ++t) {
        if (pair[i * nk + t] != 1) continue;
        double ep = 0.0;
        const bool in = EvaluatePhotometricBAPattern(
            camera, fps[pts[i].host * nk + t], *k[t].image, pts[i].pixel, rho[i], host_pattern[i], nullptr, nullptr,
            [&](int, double r, const Eigen::Vector2d&, double) { ep += HuberEnergy(r, k_huber); });
        e += in ? ep : options.outlier_energy;
      }
    }
    return e + prior_energy(k);
  };

  Eigen::MatrixXd H(dim, dim), Hcr(dim, static_cast<Eigen::Index>(pts.size()));
  Eigen::VectorXd g(dim);
  std::vector<double> Hrr(pts.size()), gr(pts.size());
  std::vector<double> point_energy(pts.size());  // over the used pairs, last linearization
  auto free_of = [&](int k) { return k - fixed; };  // < 0: fixed
  // Linearizes at the current keyframes / depths and decides the pairs again (DSO
  // re-evaluates its residuals' in/outlier state at every linearization); returns the
  // energy over the used pairs plus the priors.
  using Matrix8d = Eigen::Matrix<double, 8, 8>;
  using Vector8d = Eigen::Matrix<double, 8, 1>;
  std::vector<Matrix8d> M_pair(static_cast<size_t>(nk * nk));
  std::vector<Vector8d> v_pair(static_cast<size_t>(nk * nk));
  auto linearize = [&]() {
    H.setZero();
    g.setZero();
    Hcr.setZero();
    const std::vector<PhotometricBAFramePair> fps = FramePairs(kfs);
    for (int q = 0; q < nk * nk; ++q) {
      M_pair[q].setZero();
      v_pair[q].setZero();
    }
    double e = 0.0;
    for (size_t i = 0; i < pts.size(); ++i) {
      const PhotometricBAPoint& p = pts[i];
      double hrr = 0.0, grr = 0.0, e_point = 0.0;
      for (int t = 0; t < nk; ++t) {
        if (t == p.host) continue;
        uint8_t& state = pair[i * nk + t];
        const PhotometricBAFramePair& fp = fps[p.host * nk + t];
        // Factored accumulation (DSO): with j = [grad^T D (6), ea ih, 1] (D = d u / d xi
        // shared by the pattern) the residual's Jacobian is J_host = P j, J_target = -j,
        // P = diag(Adj(T_t_h)^T, 1, ea); sums over the pattern are kept in the image
        // gradient space and mapped through D once per (point, target).
        Matrix26 D;
        Eigen::Vector2d e_rho;
        Eigen::Matrix2d gg = Eigen::Matrix2d::Zero();
        Eigen::Vector2d gI = Eigen::Vector2d::Zero(), g1 = Eigen::Vector2d::Zero(), g_res = Eigen::Vector2d::Zero();
        double II = 0.0, I1 = 0.0, S1 = 0.0, Ir = 0.0, r1 = 0.0, ep = 0.0;
        const bool in = EvaluatePhotometricBAPattern(
            camera, fp, *kfs[t].image, p.pixel, p.idepth, host_pattern[i], &D, &e_rho,
            [&](int, double r, const Eigen::Vector2d& grad, double ih) {
              const double a = std::abs(r);
              const double w = a <= k_huber ? 1.0 : k_huber / a;
              ep += HuberEnergy(r, k_huber);
              const double eih = fp.ea * ih;
              const Eigen::Vector2d wg = w * grad;
              gg.noalias() += wg * grad.transpose();
              gI += wg * eih;
              g1 += wg;
              g_res += wg * r;
              II += w * eih * eih;
              I1 += w * eih;
              S1 += w;
              Ir += w * r * eih;
              r1 += w * r;
            });
        state = !in ? 0 : (ep > options.outlier_energy ? 2 : 1);
        if (state != 1) continue;
        e_point += ep;
        // j-space normal equations of this (point, target).
        const Eigen::Matrix<double, 6, 2> Dt = D.transpose();
        Matrix8d M;
        M.topLeftCorner<6, 6>().noalias() = Dt * gg * D;
        M.block<6, 1>(0, 6).noalias() = Dt * gI;
        M.block<6, 1>(0, 7).noalias() = Dt * g1;
        M(6, 6) = II;
        M(6, 7) = I1;
        M(7, 7) = S1;
        M.bottomLeftCorner<2, 6>() = M.topRightCorner<6, 2>().transpose();
        M(7, 6) = I1;
        Vector8d v;
        v.head<6>().noalias() = Dt * g_res;
        v[6] = Ir;
        v[7] = r1;
        Vector8d c;  // sum w J_rho j
        const Eigen::Vector2d gg_e = gg * e_rho;
        c.head<6>().noalias() = Dt * gg_e;
        c[6] = gI.dot(e_rho);
        c[7] = g1.dot(e_rho);
        M_pair[p.host * nk + t] += M;
        v_pair[p.host * nk + t] += v;
        const int bh = free_of(p.host), bt = free_of(t);
        auto col = Hcr.col(static_cast<Eigen::Index>(i));
        if (bh >= 0) {
          col.segment<6>(kKf * bh).noalias() += fp.adj.transpose() * c.head<6>();
          col[kKf * bh + 6] += c[6];
          col[kKf * bh + 7] += fp.ea * c[7];
        }
        if (bt >= 0) col.segment<kKf>(kKf * bt) -= c;
        hrr += e_rho.dot(gg_e);
        grr += g_res.dot(e_rho);
      }
      Hrr[i] = hrr;
      gr[i] = grr;
      point_energy[i] = e_point;
      e += e_point;
    }
    // Keyframe blocks, once per (host, target): H_hh += P M P^T, H_ht += -P M, H_tt += M.
    for (int h = 0; h < nk; ++h) {
      for (int t = 0; t < nk; ++t) {
        if (h == t) continue;
        const Matrix8d& M = M_pair[h * nk + t];
        const Vector8d& v = v_pair[h * nk + t];
        const PhotometricBAFramePair& fp = fps[h * nk + t];
        Matrix8d P = Matrix8d::Zero();
        P.topLeftCorner<6, 6>() = fp.adj.transpose();
        P(6, 6) = 1.0;
        P(7, 7) = fp.ea;
        const int bh = free_of(h), bt = free_of(t);
        if (bh >= 0) {
          const Matrix8d PM = P * M;
          H.block<kKf, kKf>(kKf * bh, kKf * bh).noalias() += PM * P.transpose();
          g.segment<kKf>(kKf * bh).noalias() += P * v;
          if (bt >= 0) {
            H.block<kKf, kKf>(kKf * bh, kKf * bt) -= PM;
            H.block<kKf, kKf>(kKf * bt, kKf * bh) -= PM.transpose();
          }
        }
        if (bt >= 0) {
          H.block<kKf, kKf>(kKf * bt, kKf * bt) += M;
          g.segment<kKf>(kKf * bt) -= v;
        }
      }
    }
    // Priors towards the values before this call.
    for (int f = fixed; f < nk; ++f) {
      const int o = kKf * free_of(f);
      const Eigen::Matrix<double, 6, 1> d = PoseDelta(initial_T[f], kfs[f].T_w_c);
      for (int j = 0; j < 6; ++j) {
        H(o + j, o + j) += options.pose_prior_weight;
        g[o + j] += options.pose_prior_weight * d[j];
      }
      H(o + 6, o + 6) += options.brightness_prior_weight;
      H(o + 7, o + 7) += options.brightness_prior_weight;
      g[o + 6] += options.brightness_prior_weight * (kfs[f].brightness.a - initial_ab[f].a);
      g[o + 7] += options.brightness_prior_weight * (kfs[f].brightness.b - initial_ab[f].b);
    }
    return e + prior_energy(kfs);
  };

  double E = linearize();
  summary.initial_energy = E;
  double lambda = options.lambda_initial;
  bool relinearize = false;
  for (int it = 0; it < options.max_iterations; ++it) {
    if (relinearize) E = linearize();
    relinearize = false;
    ++summary.iterations;
    // Schur complement of the (damped) inverse depths.
    Eigen::MatrixXd S = H;
    Eigen::VectorXd gs = g;
    for (int d = 0; d < dim; ++d) S(d, d) *= 1.0 + lambda;
    std::vector<double> hrr_d(pts.size());
    for (size_t i = 0; i < pts.size(); ++i) {
      hrr_d[i] = Hrr[i] * (1.0 + lambda) + 1e-9;
      if (Hrr[i] <= 0.0) continue;
      const auto c = Hcr.col(static_cast<Eigen::Index>(i));
      S.selfadjointView<Eigen::Lower>().rankUpdate(c, -1.0 / hrr_d[i]);
      gs -= c * (gr[i] / hrr_d[i]);
    }
    S = S.selfadjointView<Eigen::Lower>();
    Eigen::VectorXd dx = Eigen::VectorXd::Zero(dim);
    if (dim > 0) dx = -S.ldlt().solve(gs);
    if (!dx.allFinite()) break;
    // Trial state.
    std::vector<PhotometricBAKeyframe> trial = kfs;
    for (int f = fixed; f < nk; ++f) {
      const auto x = dx.segment<kKf>(kKf * free_of(f));
      trial[f].T_w_c = kfs[f].T_w_c * SE3(SO3::Exp(x.head<3>()), x.segment<3>(3));
      trial[f].brightness.a += x[6];
      trial[f].brightness.b += x[7];
    }
    std::vector<double> rho(pts.size());
    for (size_t i = 0; i < pts.size(); ++i) {
      const double dr = Hrr[i] > 0.0 ? -(gr[i] + Hcr.col(static_cast<Eigen::Index>(i)).dot(dx)) / hrr_d[i] : 0.0;
      rho[i] = std::clamp(pts[i].idepth + dr, 1e-4, 1e4);
    }
    const double E_new = energy_of(trial, rho);
    if (E_new < E) {
      const double gain = (E - E_new) / std::max(E, 1e-12);
      kfs.swap(trial);
      for (size_t i = 0; i < pts.size(); ++i) pts[i].idepth = rho[i];
      E = E_new;
      ++summary.accepted;
      lambda = std::max(1e-7, 0.5 * lambda);
      relinearize = true;
      if (gain < options.min_relative_decrease) break;
    } else {
      lambda *= 4.0;
      if (lambda > 1e4) break;
    }
  }
  // Per-point outputs at the solution.
  if (relinearize) linearize();
  for (size_t i = 0; i < pts.size(); ++i) {
    PhotometricBAPoint& p = pts[i];
    p.hessian = Hrr[i];
    p.energy = point_energy[i];
    p.num_pairs = 0;
    p.num_outlier_pairs = 0;
    for (int t = 0; t < nk; ++t) {
      p.num_pairs += pair[i * nk + t] == 1;
      p.num_outlier_pairs += pair[i * nk + t] == 2;
    }
    summary.num_pairs += p.num_pairs;
    summary.num_outlier_pairs += p.num_outlier_pairs;
  }
  summary.final_energy = E;
  return summary;
}

}  // namespace dvio
