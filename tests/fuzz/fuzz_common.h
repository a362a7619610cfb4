// Shared helpers for the libFuzzer targets (scripts/fuzz.sh). Every reader has a
// std::istream overload, so each input is parsed from memory (no temporary file: the old
// file-based targets ran at ~150 executions/s). Expected rejections (ParseError and other
// std::exception) are fine; sanitizer reports, crashes, leaks and broken output
// properties (Require) are findings.
#pragma once

#include <Eigen/Core>
#include <cmath>
#include <cstdint>
#include <cstdio>
#include <cstdlib>
#include <sstream>
#include <string>

#include "dvio/graph/se3.h"

namespace dvio::fuzz {

inline std::string Text(const uint8_t* data, size_t size) {
  return std::string(reinterpret_cast<const char*>(data), size);
}

// A property an accepted input must have; aborts (a libFuzzer finding) when it does not.
inline void Require(bool ok, const char* what) {
  if (!ok) {
    std::fprintf(stderr, "fuzz property violated: %s\n", what);
    std::abort();
  }
}

template <typename Derived>
bool Finite(const Eigen::MatrixBase<Derived>& m) {
  return m.allFinite();
}

inline bool FinitePose(const SE3& T) {
  return T.translation().allFinite() && T.rotation().quaternion().coeffs().allFinite() &&
         std::abs(T.rotation().quaternion().norm() - 1.0) < 1e-6;
}

// Runs f and swallows the readers' documented rejections.
template <typename F>
void Try(F&& f) {
  try {
    f();
  } catch (const std::exception&) {
  }
}

// Runs f, which loads text an accepted input's options were written as: the loaders
// document that their own output loads again, so any rejection is a finding.
template <typename F>
void MustLoad(F&& f) {
  try {
    f();
  } catch (const std::exception& e) {
    std::fprintf(stderr, "written options rejected: %s\n", e.what());
    Require(false, "the written options load again");
  }
}

}  // namespace dvio::fuzz
