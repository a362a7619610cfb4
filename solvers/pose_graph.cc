// Pose-graph problems, initializations and metrics (pose_graph.h).
#include "dvio/solvers/pose_graph.h"

#include <Eigen/LU>
#include <Eigen/SVD>
#include <Eigen/SparseCholesky>
#include <cmath>
#include <deque>
#include <map>
#include <stdexcept>

#include "dvio/factors/between_factor.h"
#include "dvio/factors/pose_residuals.h"

namespace dvio {
namespace {

Eigen::Matrix2d J2() {
  Eigen::Matrix2d j;
  j << 0, -1, 1, 0;
  return j;
}

// Projection of a d x d matrix onto SO(d) (nearest rotation in Frobenius norm).
template <int D>
Eigen::Matrix<double, D, D> ProjectToSO(const Eigen::Matrix<double, D, D>& m) {
  Eigen::JacobiSVD<Eigen::Matrix<double, D, D>> svd(m, Eigen::ComputeFullU | Eigen::ComputeFullV);
  Eigen::Matrix<double, D, D> s = Eigen::Matrix<double, D, D>::Identity();
  s(D - 1, D - 1) = (svd.matrixU() * svd.matrixV().transpose()).determinant() < 0 ? -1 : 1;
  return svd.matrixU() * s * svd.matrixV().transpose();
}

// An edge in a dimension-independent form.
template <int D>
struct GenericEdge {
  int i, j;
  Eigen::Matrix<double, D, D> R;
  Eigen::Matrix<double, D, 1> t;
  SeSyncWeights w;
};

template <int D>
std::vector<GenericEdge<D>> Generic(const G2oGraph& g) {
  std::vector<GenericEdge<D>> out;
  if constexpr (D == 3) {
    for (const auto& e : g.edges3) {
      out.push_back({e.i, e.j, e.measured.rotation().matrix(), e.measured.translation(), WeightsOf(e)});
    }
  } else {
    for (const auto& e : g.edges2) {
      out.push_back({e.i, e.j, e.measured.rotation_matrix(), e.measured.translation(), WeightsOf(e)});
    }
  }
  return out;
}

// Chordal relaxation: rotations then translations (Carlone et al. 2015).
template <int D>
void Chordal(const G2oGraph& g, std::vector<int>& ids, std::map<int, Eigen::Matrix<double, D, D>>* R_out,
             std::map<int, Eigen::Matrix<double, D, 1>>* t_out) {
  using MatD = Eigen::Matrix<double, D, D>;
  using VecD = Eigen::Matrix<double, D, 1>;
  const auto edges = Generic<D>(g);
  std::map<int, int> index;  // anchor ids[0] excluded
  for (size_t k = 1; k < ids.size(); ++k) index[ids[k]] = static_cast<int>(k - 1);
  const int n = static_cast<int>(ids.size()) - 1;
  const int anchor = ids[0];
  auto idx = [&](int id) { return id == anchor ? -1 : index.at(id); };

  // Rotation rows u = R^T e_k: u_j - R_m^T u_i = 0, weight kappa.
  std::vector<Eigen::Triplet<double>> trip;
  Eigen::MatrixXd rhs = Eigen::MatrixXd::Zero(n * D, D);
  auto add_block = [&](int a, int b, const MatD& m) {
    for (int r = 0; r < D; ++r)
      for (int c = 0; c < D; ++c) trip.emplace_back(a * D + r, b * D + c, m(r, c));
  };
  const MatD I = MatD::Identity();
  for (const auto& e : edges) {
    const double k = e.w.kappa;
    const int a = idx(e.i), b = idx(e.j);
    // J_i = -R_m^T, J_j = I; anchor u_0^(k) = e_k, i.e. U_0 = I.
    if (a >= 0) add_block(a, a, k * I);
    if (b >= 0) add_block(b, b, k * I);
    if (a >= 0 && b >= 0) {
      add_block(a, b, -k * e.R);
      add_block(b, a, -k * e.R.transpose());
    } else if (a < 0 && b >= 0) {
      rhs.middleRows(b * D, D) += k * e.R.transpose() * I;
    } else if (b < 0 && a >= 0) {
      rhs.middleRows(a * D, D) += k * e.R * I;
    }
  }
  Eigen::SparseMatrix<double> H(n * D, n * D);
  H.setFromTriplets(trip.begin(), trip.end());
  Eigen::SimplicialLDLT<Eigen::SparseMatrix<double>> ldlt(H);
  if (ldlt.info() != Eigen::Success) throw std::runtime_error(g.path + ": chordal initialization: rotation system is singular (graph not connected?)");
  const Eigen::MatrixXd U = ldlt.solve(rhs);
  (*R_out)[anchor] = I;
  for (const auto& [id, k] : index) {
    const MatD Ui = U.middleRows(k * D, D);  // columns u^(k)
    (*R_out)[id] = ProjectToSO<D>(Ui.transpose());
  }

  // Translations: t_j - t_i = R_i t_m, weight tau.
  trip.clear();
  Eigen::VectorXd b_t = Eigen::VectorXd::Zero(n * D);
  for (const auto& e : edges) {
    const double w = e.w.tau;
    const int a = idx(e.i), b = idx(e.j);
    const VecD c = (*R_out)[e.i] * e.t;
    if (a >= 0) { add_block(a, a, w * I); b_t.segment(a * D, D) -= w * c; }
    if (b >= 0) { add_block(b, b, w * I); b_t.segment(b * D, D) += w * c; }
    if (a >= 0 && b >= 0) {
      add_block(a, b, -w * I);
      add_block(b, a, -w * I);
    }
  }
  Eigen::SparseMatrix<double> Ht(n * D, n * D);
  Ht.setFromTriplets(trip.begin(), trip.end());
  Eigen::SimplicialLDLT<Eigen::SparseMatrix<double>> ldlt_t(Ht);
  if (ldlt_t.info() != Eigen::Success) throw std::runtime_error(g.path + ": chordal initialization: translation system is singular");
  const Eigen::VectorXd t = ldlt_t.solve(b_t);
  (*t_out)[anchor] = VecD::Zero();
  for (const auto& [id, k] : index) (*t_out)[id] = t.segment(k * D, D);
}

void RequireConnected(const G2oGraph& g, const std::vector<int>& ids) {
  std::map<int, std::vector<int>> adj;
  for (const auto& e : g.edges3) { adj[e.i].push_back(e.j); adj[e.j].push_back(e.i); }
  for (const auto& e : g.edges2) { adj[e.i].push_back(e.j); adj[e.j].push_back(e.i); }
  std::set<int> seen{ids[0]};
  std::deque<int> q{ids[0]};
  while (!q.empty()) {
    const int v = q.front();
    q.pop_front();
    for (int w : adj[v]) if (seen.insert(w).second) q.push_back(w);
  }
  if (seen.size() != ids.size()) {
    throw std::runtime_error(g.path + ": pose graph is not connected (" + std::to_string(seen.size()) +
                             " of " + std::to_string(ids.size()) + " vertices reachable from vertex " +
                             std::to_string(ids[0]) + ")");
  }
}

}  // namespace

PoseGraphCost ParsePoseGraphCost(const std::string& name) {
  if (name == "sesync") return PoseGraphCost::kSeSync;
  if (name == "g2o") return PoseGraphCost::kG2o;
  throw std::invalid_argument("unknown pose-graph cost '" + name + "' (expected sesync or g2o)");
}

PoseGraphInit ParsePoseGraphInit(const std::string& name) {
  if (name == "file") return PoseGraphInit::kFile;
  if (name == "odometry") return PoseGraphInit::kOdometry;
  if (name == "chordal") return PoseGraphInit::kChordal;
  throw std::invalid_argument("unknown initialization '" + name + "' (expected file, odometry or chordal)");
}

namespace {
SeSyncWeights Checked(SeSyncWeights w, int line) {
  if (!(w.kappa > 0) || !(w.tau > 0) || !std::isfinite(w.kappa) || !std::isfinite(w.tau)) {
    throw std::runtime_error("edge on line " + std::to_string(line) +
                             ": SE-Sync weights kappa/tau are not positive (information matrix "
                             "unusable)");
  }
  return w;
}
}  // namespace

SeSyncWeights WeightsOf(const G2oEdge3& e) {
  const Eigen::Matrix3d cov_r = e.information.block<3, 3>(0, 0).inverse();
  const Eigen::Matrix3d cov_t = e.information.block<3, 3>(3, 3).inverse();
  return Checked({3.0 / (2.0 * cov_r.trace()), 3.0 / cov_t.trace()}, e.line);
}

SeSyncWeights WeightsOf(const G2oEdge2& e) {
  const Eigen::Matrix2d cov_t = e.information.block<2, 2>(1, 1).inverse();
  return Checked({e.information(0, 0), 2.0 / cov_t.trace()}, e.line);
}

namespace {
NoiseModel ChordalNoise(int rot_dim, int trans_dim, SeSyncWeights w) {
  Eigen::VectorXd sigmas(rot_dim + trans_dim);
  sigmas.head(rot_dim).setConstant(1.0 / std::sqrt(2.0 * w.kappa));
  sigmas.tail(trans_dim).setConstant(1.0 / std::sqrt(2.0 * w.tau));
  return NoiseModel::Diagonal(sigmas);
}
}  // namespace

ChordalBetweenFactor3::ChordalBetweenFactor3(Key i, Key j, const SE3& measured, SeSyncWeights w)
    : SizedFactor({i, j}, ChordalNoise(9, 3, w)),
      R_m_(measured.rotation().matrix()),
      t_m_(measured.translation()) {}

ChordalBetweenFactor3::Residual ChordalBetweenFactor3::Evaluate(
    const SE3& T_w_i, const SE3& T_w_j, Jacobian<SE3>* d_res_d_T_w_i,
    Jacobian<SE3>* d_res_d_T_w_j) const {
  const Eigen::Matrix3d R_i = T_w_i.rotation().matrix();
  const Eigen::Matrix3d R_j = T_w_j.rotation().matrix();
  const Eigen::Matrix3d R_im = R_i * R_m_;
  Residual r;
  Eigen::Map<Eigen::Matrix3d>(r.data()) = R_im - R_j;
  r.tail<3>() = T_w_j.translation() - T_w_i.translation() - R_i * t_m_;
  // d(R_i Exp(d) R_m)/d_k = R_i E_k R_m = hat(r_k) R_i R_m with r_k = R_i e_k (rotations
  // preserve cross products), so column c of it is r_k x (R_i R_m) e_c;
  // d(-R_j Exp(d))/d_k = -R_j E_k, whose column c is -R_j (e_k x e_c) (E_k = hat(e_k)).
  if (d_res_d_T_w_i) {
    auto& J = *d_res_d_T_w_i;
    for (int k = 0; k < 3; ++k) {
      const Eigen::Vector3d r_k = R_i.col(k);
      for (int c = 0; c < 3; ++c) J.block<3, 1>(3 * c, k) = r_k.cross(R_im.col(c));
    }
    J.block<9, 3>(0, 3).setZero();
    J.block<3, 3>(9, 0) = R_i * SO3::Hat(t_m_);
    J.block<3, 3>(9, 3) = -R_i;
  }
  if (d_res_d_T_w_j) {
    auto& J = *d_res_d_T_w_j;
    J.setZero();
    // e_0 x e_1 = e_2, e_1 x e_2 = e_0, e_2 x e_0 = e_1.
    for (int k = 0; k < 3; ++k) {
      const int a = (k + 1) % 3, b = (k + 2) % 3;
      J.block<3, 1>(3 * a, k) = -R_j.col(b);  // -R_j (e_k x e_a) = -R_j e_b
      J.block<3, 1>(3 * b, k) = R_j.col(a);   // -R_j (e_k x e_b) = R_j e_a
    }
    J.block<3, 3>(9, 3) = R_j;
  }
  return r;
}

ChordalBetweenFactor2::ChordalBetweenFactor2(Key i, Key j, const SE2& measured, SeSyncWeights w)
    : SizedFactor({i, j}, ChordalNoise(4, 2, w)),
      R_m_(measured.rotation_matrix()),
      t_m_(measured.translation()) {}

ChordalBetweenFactor2::Residual ChordalBetweenFactor2::Evaluate(
    const SE2& T_w_i, const SE2& T_w_j, Jacobian<SE2>* d_res_d_T_w_i,
    Jacobian<SE2>* d_res_d_T_w_j) const {
  const Eigen::Matrix2d R_i = T_w_i.rotation_matrix();
  const Eigen::Matrix2d R_j = T_w_j.rotation_matrix();
  Residual r;
  Eigen::Map<Eigen::Matrix2d>(r.data()) = R_i * R_m_ - R_j;
  r.tail<2>() = T_w_j.translation() - T_w_i.translation() - R_i * t_m_;
  if (d_res_d_T_w_i) {
    auto& J = *d_res_d_T_w_i;
    J.setZero();
    const Eigen::Matrix2d d = R_i * J2() * R_m_;
    J.block<4, 1>(0, 0) = Eigen::Map<const Eigen::Vector4d>(d.data());
    J.block<2, 1>(4, 0) = -R_i * J2() * t_m_;
    J.block<2, 2>(4, 1) = -R_i;
  }
  if (d_res_d_T_w_j) {
    auto& J = *d_res_d_T_w_j;
    J.setZero();
    const Eigen::Matrix2d d = -R_j * J2();
    J.block<4, 1>(0, 0) = Eigen::Map<const Eigen::Vector4d>(d.data());
    J.block<2, 2>(4, 1) = R_j;
  }
  return r;
}

PoseGraphProblem BuildPoseGraph(const G2oGraph& g, PoseGraphCost cost) {
  PoseGraphProblem p;
  const std::vector<int> ids = g.VertexIds();
  if (ids.empty()) throw std::runtime_error(g.path + ": no vertices");
  p.anchor = X(ids[0]);
  p.constant_keys.insert(p.anchor);
  for (const auto& e : g.edges3) {
    if (cost == PoseGraphCost::kSeSync) {
      p.graph.Emplace<ChordalBetweenFactor3>(X(e.i), X(e.j), e.measured, WeightsOf(e));
    } else {
      p.graph.Emplace<BetweenFactor<SE3>>(X(e.i), X(e.j), e.measured,
                                          NoiseModel::FromInformation(e.information));
    }
  }
  for (const auto& e : g.edges2) {
    if (cost == PoseGraphCost::kSeSync) {
      p.graph.Emplace<ChordalBetweenFactor2>(X(e.i), X(e.j), e.measured, WeightsOf(e));
    } else {
      p.graph.Emplace<BetweenFactor<SE2>>(X(e.i), X(e.j), e.measured,
                                          NoiseModel::FromInformation(e.information));
    }
  }
  return p;
}

Values InitialEstimate(const G2oGraph& g, PoseGraphInit init) {
  std::vector<int> ids = g.VertexIds();
  Values values;
  if (init == PoseGraphInit::kFile) {
    if (g.num_vertices() == 0) {
      throw std::runtime_error(g.path + ": has no VERTEX lines; use --init odometry or chordal");
    }
    for (const auto& [id, T] : g.poses3) values.Insert(X(id), T);
    for (const auto& [id, T] : g.poses2) values.Insert(X(id), T);
    return values;
  }
  RequireConnected(g, ids);
  if (init == PoseGraphInit::kOdometry) {
    // Breadth-first spanning tree in edge order.
    std::map<int, std::vector<std::pair<size_t, bool>>> adj;  // edge index, forward
    const size_t ne = g.num_edges();
    for (size_t k = 0; k < ne; ++k) {
      const int i = g.dim == 3 ? g.edges3[k].i : g.edges2[k].i;
      const int j = g.dim == 3 ? g.edges3[k].j : g.edges2[k].j;
      adj[i].push_back({k, true});
      adj[j].push_back({k, false});
    }
    std::map<int, SE3> p3;
    std::map<int, SE2> p2;
    if (g.dim == 3) p3[ids[0]] = SE3(); else p2[ids[0]] = SE2();
    std::deque<int> q{ids[0]};
    while (!q.empty()) {
      const int v = q.front();
      q.pop_front();
      for (const auto& [k, forward] : adj[v]) {
        if (g.dim == 3) {
          const auto& e = g.edges3[k];
          const int w = forward ? e.j : e.i;
          if (p3.count(w)) continue;
          p3[w] = forward ? p3[v] * e.measured : p3[v] * e.measured.inverse();
          q.push_back(w);
        } else {
          const auto& e = g.edges2[k];
          const int w = forward ? e.j : e.i;
          if (p2.count(w)) continue;
          p2[w] = forward ? p2[v] * e.measured : p2[v] * e.measured.inverse();
          q.push_back(w);
        }
      }
    }
    for (const auto& [id, T] : p3) values.Insert(X(id), T);
    for (const auto& [id, T] : p2) values.Insert(X(id), T);
    return values;
  }
  if (g.dim == 3) {
    std::map<int, Eigen::Matrix3d> R;
    std::map<int, Eigen::Vector3d> t;
    Chordal<3>(g, ids, &R, &t);
    for (int id : ids) values.Insert(X(id), SE3(SO3::FromMatrix(R[id]), t[id]));
  } else {
    std::map<int, Eigen::Matrix2d> R;
    std::map<int, Eigen::Vector2d> t;
    Chordal<2>(g, ids, &R, &t);
    for (int id : ids) values.Insert(X(id), SE2(std::atan2(R[id](1, 0), R[id](0, 0)), t[id]));
  }
  return values;
}

double SeSyncObjective(const G2oGraph& g, const Values& values) {
  double f = 0;
  for (const auto& e : g.edges3) {
    const SE3& Ti = values.at<SE3>(X(e.i));
    const SE3& Tj = values.at<SE3>(X(e.j));
    const SeSyncWeights w = WeightsOf(e);
    const Eigen::Matrix3d Ri = Ti.rotation().matrix();
    f += w.kappa * (Tj.rotation().matrix() - Ri * e.measured.rotation().matrix()).squaredNorm() +
         w.tau * (Tj.translation() - Ti.translation() - Ri * e.measured.translation()).squaredNorm();
  }
  for (const auto& e : g.edges2) {
    const SE2& Ti = values.at<SE2>(X(e.i));
    const SE2& Tj = values.at<SE2>(X(e.j));
    const SeSyncWeights w = WeightsOf(e);
    const Eigen::Matrix2d Ri = Ti.rotation_matrix();
    f += w.kappa * (Tj.rotation_matrix() - Ri * e.measured.rotation_matrix()).squaredNorm() +
         w.tau * (Tj.translation() - Ti.translation() - Ri * e.measured.translation()).squaredNorm();
  }
  return f;
}

double G2oChi2(const G2oGraph& g, const Values& values) {
  double chi2 = 0;
  for (const auto& e : g.edges3) {
    const Vector6d r = PoseBetweenResidual(e.measured, values.at<SE3>(X(e.i)), values.at<SE3>(X(e.j)),
                                           nullptr, nullptr);
    chi2 += r.dot(e.information * r);
  }
  for (const auto& e : g.edges2) {
    const Eigen::Vector3d r = PoseBetweenResidual(e.measured, values.at<SE2>(X(e.i)),
                                                  values.at<SE2>(X(e.j)), nullptr, nullptr);
    chi2 += r.dot(e.information * r);
  }
  return chi2;
}

void StorePoses(const Values& values, G2oGraph* g) {
  for (int id : g->VertexIds()) {
    if (g->dim == 3) g->poses3[id] = values.at<SE3>(X(id));
    else g->poses2[id] = values.at<SE2>(X(id));
  }
}

}  // namespace dvio
