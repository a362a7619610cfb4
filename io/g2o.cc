// g2o reader/writer (g2o.h).
#include "dvio/io/g2o.h"

#include <Eigen/Cholesky>
#include <Eigen/Geometry>
#include <cmath>
#include <fstream>
#include <iomanip>
#include <set>
#include <sstream>
#include <stdexcept>

#include "dvio/io/text_parsing.h"

namespace dvio {
namespace {

[[noreturn]] void Fail(const std::string& path, int line, const std::string& what) {
  throw std::runtime_error(path + ":" + std::to_string(line) + ": " + what);
}

std::vector<double> ParseNumbers(const std::vector<std::string_view>& fields, size_t first,
                                 const std::string& path, int line, const std::string& tag) {
  std::vector<double> out;
  for (size_t k = first; k < fields.size(); ++k) {
    double v;
    if (!ParseDouble(fields[k], &v)) {
      Fail(path, line, tag + ": field " + std::to_string(k + 1) + " '" + std::string(fields[k]) +
                           "' is not a number");
    }
    if (!std::isfinite(v)) {
      Fail(path, line, tag + ": field " + std::to_string(k + 1) + " is " + std::string(fields[k]) +
                           " (expected a finite number)");
    }
    out.push_back(v);
  }
  return out;
}

int ParseId(std::string_view token, const std::string& path, int line, const std::string& tag) {
  ParsedNumber n;
  if (!ParseScaledDecimal(token, 0, &n) || n.had_fraction || n.had_exponent || n.value < 0 ||
      n.value > 2147483647) {
    Fail(path, line, tag + ": vertex id '" + std::string(token) +
                         "' is not a non-negative integer");
  }
  return static_cast<int>(n.value);
}

Eigen::Quaterniond ParseQuaternion(const double* q, const std::string& path, int line) {
  Eigen::Quaterniond quat(q[3], q[0], q[1], q[2]);
  const double norm = quat.norm();
  if (std::abs(norm - 1.0) > 1e-3) {
    std::ostringstream os;
    os << "quaternion (qx qy qz qw) has norm " << norm << ", expected a unit quaternion";
    Fail(path, line, os.str());
  }
  quat.normalize();
  return quat;
}

// Upper-triangle values of an n x n matrix (row-major) into a full symmetric matrix.
Eigen::MatrixXd UpperToFull(const double* v, int n) {
  Eigen::MatrixXd m(n, n);
  int k = 0;
  for (int r = 0; r < n; ++r) {
    for (int c = r; c < n; ++c) {
      m(r, c) = v[k];
      m(c, r) = v[k];
      ++k;
    }
  }
  return m;
}

void CheckPositiveDefinite(const Eigen::MatrixXd& info, const std::string& path, int line,
                           const G2oReadOptions& options, G2oGraph* g) {
  Eigen::LLT<Eigen::MatrixXd> llt(info);
  if (llt.info() != Eigen::Success) {
    if (options.allow_indefinite_information) {
      ++g->num_indefinite_information;
      g->indefinite_lines.push_back(line);
      return;
    }
    Fail(path, line, "information matrix is not positive definite (expected a symmetric "
                     "positive-definite upper triangle)");
  }
}

}  // namespace

std::vector<int> G2oGraph::VertexIds() const {
  std::set<int> ids;
  for (const auto& [id, p] : poses3) ids.insert(id);
  for (const auto& [id, p] : poses2) ids.insert(id);
  for (const auto& e : edges3) ids.insert({e.i, e.j});
  for (const auto& e : edges2) ids.insert({e.i, e.j});
  return {ids.begin(), ids.end()};
}

G2oGraph ReadG2o(const std::string& path, const G2oReadOptions& options) {
  std::ifstream in(path);
  if (!in) throw std::runtime_error(path + ": cannot open g2o file");
  return ReadG2o(in, path, options);
}

G2oGraph ReadG2o(std::istream& in, const std::string& path, const G2oReadOptions& options) {
  G2oGraph g;
  g.path = path;
  std::string text;
  int line = 0;
  auto set_dim = [&](int d) {
    if (g.dim != 0 && g.dim != d) {
      Fail(path, line, "mixes 2D (SE2) and 3D (SE3:QUAT) records");
    }
    g.dim = d;
  };
  while (std::getline(in, text)) {
    ++line;
    const std::string_view trimmed = Trim(text);
    if (trimmed.empty() || trimmed[0] == '#') continue;
    const auto fields = SplitFields(trimmed, Delimiter::kWhitespace);
    const std::string tag(fields[0]);
    auto expect_fields = [&](size_t n, const char* layout) {
      if (fields.size() != n) {
        Fail(path, line, tag + ": " + std::to_string(fields.size()) + " fields, expected " +
                             std::to_string(n) + " (" + layout + ")");
      }
    };
    if (tag == "VERTEX_SE3:QUAT") {
      set_dim(3);
      expect_fields(9, "VERTEX_SE3:QUAT id x y z qx qy qz qw");
      const int id = ParseId(fields[1], path, line, tag);
      const auto v = ParseNumbers(fields, 2, path, line, tag);
      const SE3 pose(ParseQuaternion(v.data() + 3, path, line), Eigen::Vector3d(v[0], v[1], v[2]));
      if (!g.poses3.emplace(id, pose).second) Fail(path, line, "duplicate vertex " + std::to_string(id));
    } else if (tag == "VERTEX_SE2") {
      set_dim(2);
      expect_fields(5, "VERTEX_SE2 id x y theta");
      const int id = ParseId(fields[1], path, line, tag);
      const auto v = ParseNumbers(fields, 2, path, line, tag);
      if (!g.poses2.emplace(id, SE2(v[2], Eigen::Vector2d(v[0], v[1]))).second) {
        Fail(path, line, "duplicate vertex " + std::to_string(id));
      }
    } else if (tag == "EDGE_SE3:QUAT") {
      set_dim(3);
      expect_fields(3 + 7 + 21, "EDGE_SE3:QUAT i j x y z qx qy qz qw and 21 information values");
      G2oEdge3 e;
      e.i = ParseId(fields[1], path, line, tag);
      e.j = ParseId(fields[2], path, line, tag);
      if (e.i == e.j) Fail(path, line, "edge from vertex " + std::to_string(e.i) + " to itself");
      const auto v = ParseNumbers(fields, 3, path, line, tag);
      e.measured = SE3(ParseQuaternion(v.data() + 3, path, line), Eigen::Vector3d(v[0], v[1], v[2]));
      const Eigen::MatrixXd info = UpperToFull(v.data() + 7, 6);
      CheckPositiveDefinite(info, path, line, options, &g);
      // [t, r] -> [r, t]
      Eigen::Matrix<double, 6, 6> p = Eigen::Matrix<double, 6, 6>::Zero();
      p.block<3, 3>(0, 3).setIdentity();
      p.block<3, 3>(3, 0).setIdentity();
      e.information = p * info * p.transpose();
      e.line = line;
      g.edges3.push_back(e);
    } else if (tag == "EDGE_SE2") {
      set_dim(2);
      expect_fields(3 + 3 + 6, "EDGE_SE2 i j dx dy dtheta and 6 information values");
      G2oEdge2 e;
      e.i = ParseId(fields[1], path, line, tag);
      e.j = ParseId(fields[2], path, line, tag);
      if (e.i == e.j) Fail(path, line, "edge from vertex " + std::to_string(e.i) + " to itself");
      const auto v = ParseNumbers(fields, 3, path, line, tag);
      e.measured = SE2(v[2], Eigen::Vector2d(v[0], v[1]));
      const Eigen::MatrixXd info = UpperToFull(v.data() + 3, 3);
      CheckPositiveDefinite(info, path, line, options, &g);
      Eigen::Matrix3d p;
      p << 0, 0, 1, 1, 0, 0, 0, 1, 0;  // [x, y, theta] -> [theta, x, y]
      e.information = p * info * p.transpose();
      e.line = line;
      g.edges2.push_back(e);
    } else {
      Fail(path, line, "unknown record '" + tag +
                           "' (expected VERTEX_SE3:QUAT, EDGE_SE3:QUAT, VERTEX_SE2 or EDGE_SE2)");
    }
  }
  if (g.dim == 0) throw std::runtime_error(path + ": no vertices or edges (empty g2o file)");
  const bool has_vertices = !g.poses3.empty() || !g.poses2.empty();
  if (has_vertices) {
    auto check = [&](int id, int l) {
      const bool known = g.dim == 3 ? g.poses3.count(id) > 0 : g.poses2.count(id) > 0;
      if (!known) Fail(path, l, "edge names vertex " + std::to_string(id) + ", which no VERTEX line declares");
    };
    for (const auto& e : g.edges3) { check(e.i, e.line); check(e.j, e.line); }
    for (const auto& e : g.edges2) { check(e.i, e.line); check(e.j, e.line); }
  }
  return g;
}

void WriteG2o(const G2oGraph& g, const std::string& path) {
  std::ofstream out(path);
  if (!out) throw std::runtime_error(path + ": cannot open for writing");
  out << std::setprecision(17);
  for (const auto& [id, T] : g.poses3) {
    const Eigen::Quaterniond& q = T.rotation().quaternion();
    const Eigen::Vector3d& t = T.translation();
    out << "VERTEX_SE3:QUAT " << id << " " << t.x() << " " << t.y() << " " << t.z() << " " << q.x()
        << " " << q.y() << " " << q.z() << " " << q.w() << "\n";
  }
  for (const auto& [id, T] : g.poses2) {
    out << "VERTEX_SE2 " << id << " " << T.translation().x() << " " << T.translation().y() << " "
        << T.theta() << "\n";
  }
  for (const auto& e : g.edges3) {
    const Eigen::Quaterniond& q = e.measured.rotation().quaternion();
    const Eigen::Vector3d& t = e.measured.translation();
    out << "EDGE_SE3:QUAT " << e.i << " " << e.j << " " << t.x() << " " << t.y() << " " << t.z()
        << " " << q.x() << " " << q.y() << " " << q.z() << " " << q.w();
    Eigen::Matrix<double, 6, 6> p = Eigen::Matrix<double, 6, 6>::Zero();
    p.block<3, 3>(0, 3).setIdentity();
    p.block<3, 3>(3, 0).setIdentity();
    const Eigen::Matrix<double, 6, 6> info = p * e.information * p.transpose();
    for (int r = 0; r < 6; ++r) for (int c = r; c < 6; ++c) out << " " << info(r, c);
    out << "\n";
  }
  for (const auto& e : g.edges2) {
    out << "EDGE_SE2 " << e.i << " " << e.j << " " << e.measured.translation().x() << " "
        << e.measured.translation().y() << " " << e.measured.theta();
    Eigen::Matrix3d p;
    p << 0, 1, 0, 0, 0, 1, 1, 0, 0;  // [theta, x, y] -> [x, y, theta]
    const Eigen::Matrix3d info = p * e.information * p.transpose();
    for (int r = 0; r < 3; ++r) for (int c = r; c < 3; ++c) out << " " << info(r, c);
    out << "\n";
  }
  if (!out) throw std::runtime_error(path + ": write failed");
}

}  // namespace dvio
