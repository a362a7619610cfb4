// Pose-graph problems from g2o files: factor graphs under two costs, initializations and
// the evaluation metrics used by `dvio posegraph` and benchmarks/pose_graph_bench.
//
// Costs:
//  * kSeSync (default): exactly SE-Sync's objective (Rosen et al., IJRR 2019, eq. 12)
//      f = sum_ij kappa_ij |R_j - R_i R~_ij|_F^2 + tau_ij |t_j - t_i - R_i t~_ij|^2
//    as ONE ChordalBetweenFactor per edge (12 residuals in 3D, 6 in 2D) with whitening
//    sqrt(2 kappa), sqrt(2 tau), so the graph's cost 0.5 |e|^2 equals f (no factor 1/2).
//    kappa, tau from the information as SE-Sync's g2o reader does (see
//    ../shared/data/posegraph/sesync_objective_values.csv): 3D tau = 3 / tr(I_t^-1),
//    kappa = 3 / (2 tr(I_R^-1)); 2D tau = 2 / tr(I_t^-1), kappa = I_theta.
//  * kG2o: BetweenFactor<SE3/SE2> with the file's full information on the geodesic
//    residual measured.Local(T_i^-1 T_j) (g2o's chi2 up to the rotation parametrization).
// Gauge: the first vertex is held constant.
//
// Initializations: the file's vertices; odometry (compose edges along a breadth-first
// spanning tree from the first vertex; edges i -> i+1 come first, so a chain of odometry
// edges is followed when there is one); chordal (Carlone et al., ICRA 2015, "Initialization
// techniques for 3D SLAM": rotations from the linear least-squares relaxation of
// R_j = R_i R~_ij with weights kappa, projected onto SO(d) by SVD, then translations from
// linear least squares with the rotations fixed).
#pragma once

#include <memory>
#include <set>
#include <string>

#include "dvio/graph/factor.h"
#include "dvio/graph/factor_graph.h"
#include "dvio/graph/values.h"
#include "dvio/io/g2o.h"

namespace dvio {

enum class PoseGraphCost { kSeSync, kG2o };
enum class PoseGraphInit { kFile, kOdometry, kChordal };
// "sesync"/"g2o", "file"/"odometry"/"chordal"; throw std::invalid_argument otherwise.
PoseGraphCost ParsePoseGraphCost(const std::string& name);
PoseGraphInit ParsePoseGraphInit(const std::string& name);

// SE-Sync's edge weights.
struct SeSyncWeights {
  double kappa = 0;
  double tau = 0;
};
SeSyncWeights WeightsOf(const G2oEdge3& edge);
SeSyncWeights WeightsOf(const G2oEdge2& edge);

// r = [vec(R_i R~_ij - R_j); t_j - t_i - R_i t~_ij] (column-major vec), whitened by
// sqrt(2 kappa) and sqrt(2 tau): cost 0.5 |e|^2 = kappa |.|_F^2 + tau |.|^2.
class ChordalBetweenFactor3 final : public SizedFactor<12, SE3, SE3> {
 public:
  ChordalBetweenFactor3(Key i, Key j, const SE3& measured, SeSyncWeights weights);
  Residual Evaluate(const SE3& T_w_i, const SE3& T_w_j, Jacobian<SE3>* d_res_d_T_w_i,
                    Jacobian<SE3>* d_res_d_T_w_j) const override;
  std::string Name() const override { return "ChordalBetweenFactor<SE3>"; }

 private:
  Eigen::Matrix3d R_m_;
  Eigen::Vector3d t_m_;
};

class ChordalBetweenFactor2 final : public SizedFactor<6, SE2, SE2> {
 public:
  ChordalBetweenFactor2(Key i, Key j, const SE2& measured, SeSyncWeights weights);
  Residual Evaluate(const SE2& T_w_i, const SE2& T_w_j, Jacobian<SE2>* d_res_d_T_w_i,
                    Jacobian<SE2>* d_res_d_T_w_j) const override;
  std::string Name() const override { return "ChordalBetweenFactor<SE2>"; }

 private:
  Eigen::Matrix2d R_m_;
  Eigen::Vector2d t_m_;
};

struct PoseGraphProblem {
  FactorGraph graph;
  std::set<Key> constant_keys;   // the gauge: the first vertex
  Key anchor;
};
// Keys are X(vertex id).
PoseGraphProblem BuildPoseGraph(const G2oGraph& g2o, PoseGraphCost cost);

// Initial estimates (every vertex id). kFile throws std::runtime_error if the file has no
// vertices; kOdometry/kChordal throw if the graph is not connected.
Values InitialEstimate(const G2oGraph& g2o, PoseGraphInit init);

// SE-Sync's objective f (above) and g2o-style chi2 = sum r^T I r (geodesic residual, full
// information) at `values`.
double SeSyncObjective(const G2oGraph& g2o, const Values& values);
double G2oChi2(const G2oGraph& g2o, const Values& values);

// Copies the poses of `values` into the graph's vertices (for WriteG2o).
void StorePoses(const Values& values, G2oGraph* g2o);

}  // namespace dvio
