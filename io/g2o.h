// g2o pose-graph files (Kuemmerle et al. 2011, "g2o: A general framework for graph
// optimization"; format as used by SE-Sync's and Carlone's benchmark collections):
//
//   VERTEX_SE3:QUAT id x y z qx qy qz qw
//   EDGE_SE3:QUAT   i j x y z qx qy qz qw  I11 I12 .. I16 I22 .. I66   (upper triangle, 21)
//   VERTEX_SE2      id x y theta
//   EDGE_SE2        i j dx dy dtheta  I11 I12 I13 I22 I23 I33              (upper triangle, 6)
//
// The file's information matrices are ordered [translation, rotation]; this reader returns
// them PERMUTED to dvio's tangent order [rotation, translation] (graph/conventions.h), as
// information on the residual measured.Local(T_i^-1 T_j) (factors/pose_residuals.h; the
// rotation block is taken as information on the rotation vector, as SE-Sync does).
// Quaternions are normalized (a norm off by more than 1e-3 is an error).
//
// Errors (std::runtime_error "<file>:<line>: ..."): unknown tag, wrong field count, a field
// that is not a number, NaN/inf, a non-positive-definite information matrix, an edge naming
// an undeclared vertex (when the file declares vertices), a duplicate vertex, self-loops,
// mixing 2D and 3D. Files without VERTEX lines are allowed (then no initial estimate).
#pragma once

#include <Eigen/Core>
#include <istream>
#include <map>
#include <string>
#include <vector>

#include "dvio/graph/se2.h"
#include "dvio/graph/se3.h"

namespace dvio {

struct G2oEdge3 {
  int i = 0, j = 0;
  SE3 measured;                           // T_i_j
  Eigen::Matrix<double, 6, 6> information;  // [rotation, translation] order
  int line = 0;                           // line in the file
};

struct G2oEdge2 {
  int i = 0, j = 0;
  SE2 measured;
  Eigen::Matrix3d information;            // [theta, x, y] order
  int line = 0;
};

struct G2oGraph {
  int dim = 0;                            // 2 or 3 (0 if empty)
  std::map<int, SE3> poses3;              // vertices as read (may be empty)
  std::map<int, SE2> poses2;
  std::vector<G2oEdge3> edges3;
  std::vector<G2oEdge2> edges2;
  std::string path;                       // for messages
  int num_indefinite_information = 0;     // accepted under allow_indefinite_information
  std::vector<int> indefinite_lines;      // their line numbers
  size_t num_edges() const { return dim == 3 ? edges3.size() : edges2.size(); }
  size_t num_vertices() const { return dim == 3 ? poses3.size() : poses2.size(); }
  // Every vertex id named by a vertex or an edge, sorted.
  std::vector<int> VertexIds() const;
};

struct G2oReadOptions {
  // Accept information matrices that are not positive definite (cubicle.g2o has such edges;
  // SE-Sync's reader uses only traces of inverses and accepts them). Default: an error.
  bool allow_indefinite_information = false;
};

G2oGraph ReadG2o(const std::string& path, const G2oReadOptions& options = {});
// The same from a stream (e.g. in-memory text); `name` stands for the file in messages.
G2oGraph ReadG2o(std::istream& in, const std::string& name, const G2oReadOptions& options = {});
// Writes the vertices in `graph.poses3/poses2` and all edges (information back in g2o's
// [translation, rotation] order), 17 significant digits.
void WriteG2o(const G2oGraph& graph, const std::string& path);

}  // namespace dvio
