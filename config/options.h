// One declarative field list per Options struct (issue 18): every tunable is listed once,
// with its YAML key, unit, documentation and validation rules, and everything else comes
// from that list: loading (config/options_yaml.h: ApplyOptionsYaml, LoadOptionsFile), the
// documented YAML written next to every result (OptionsToYaml), the `--print-config` text of
// the commands (OptionsHelp), and the tests (tests/support/options_checks.h: every member
// listed, every field survives a save/load round trip).
//
// An Options struct stays a plain aggregate with default member initializers (the defaults
// live there, nowhere else) and gains one member template:
//
//   struct TrackerOptions {
//     int max_iterations = 20;   // per pyramid level
//     double huber_threshold = 9.0;
//     Mode mode = Mode::kFast;
//     SubOptions sub;
//     template <typename V>
//     void VisitFields(V& v) {
//       v("max_iterations", max_iterations, "iterations", "LM iterations per level", opt::Min(1));
//       v("huber_threshold", huber_threshold, "intensity", "Huber threshold", opt::Above(0));
//       v("mode", mode, "", "fast or exact", opt::Names<Mode>{{{"fast", Mode::kFast}, {"exact", Mode::kExact}}});
//       v.Section("sub", sub, "what sub does");   // nested map `sub: {...}` (SubOptions lists its own)
//     }
//   };
//
// The calls a field list may make (V is any of the visitors: reader, writer, counter, ...):
//   v(key, field, unit, doc, rules...)   one field. Types: bool, integers, floating point (always
//                                        finite), std::string (UTF-8, no control characters),
//                                        enums (with an opt::Names rule), and types with an
//                                        OptionTraits specialization (fixed-size number lists:
//                                        Eigen vectors here, SE3 in graph/se3_options.h).
//                                        unit: "" for bool/enum/string, "-" for dimensionless.
//   v.Section(key, member, doc)          a member struct with its own VisitFields, as a nested map.
//   v.Group(key, doc, fn)                some of this struct's own fields as a nested map:
//                                        fn(g) calls g(...) like v(...).
//   v.Inline(member)                     a member struct (or base class) whose fields sit at this level.
//   v.Skip(member)                       a member that is not an option (derived or set by a loader).
// Rules (checked on load, printed in the documentation): opt::Min / Max (inclusive), opt::Above /
// Below (exclusive), opt::Names<E> (enum names), opt::OneOf (allowed strings), opt::Check<T>
// (any test of one value). Checks across
// fields: a free function `void ValidateOptions(const X&)` (found by ADL) throwing
// std::invalid_argument; the reader calls it after the struct (or section) is read.
#pragma once

#include <Eigen/Core>

#include <array>
#include <cstddef>
#include <initializer_list>
#include <string>
#include <type_traits>
#include <utility>

namespace dvio {
namespace opt {

struct Min {
  double value;
};
struct Max {
  double value;
};
struct Above {
  double value;
};
struct Below {
  double value;
};
// Names of an enum's values, in the order the documentation lists them.
template <typename E>
struct Names {
  std::initializer_list<std::pair<const char*, E>> names;
};
// The allowed values of a string option.
struct OneOf {
  std::initializer_list<const char*> values;
};
// Any other check of one value: `problem` returns why the value is unusable, or "" if it is
// fine; `text` documents the rule.
template <typename T>
struct Check {
  std::string (*problem)(const T&);
  const char* text = "";
  // A valid value, for tests that change every field (tests/support/options_checks.h).
  const char* example = "";
};

}  // namespace opt

// A fixed-size list of numbers stored as another type: specialize with
//   static constexpr int kSize; static constexpr const char* kShape;   // e.g. "[x, y, z]"
//   static std::array<double, kSize> ToNumbers(const T&);
//   static T FromNumbers(const std::array<double, kSize>&);   // std::invalid_argument if unusable
template <typename T>
struct OptionTraits;

template <int N>
struct OptionTraits<Eigen::Matrix<double, N, 1>> {
  static constexpr int kSize = N;
  static constexpr const char* kShape = N == 3 ? "[x, y, z]" : "[numbers]";
  static std::array<double, N> ToNumbers(const Eigen::Matrix<double, N, 1>& v) {
    std::array<double, N> a{};
    for (int i = 0; i < N; ++i) a[i] = v[i];
    return a;
  }
  static Eigen::Matrix<double, N, 1> FromNumbers(const std::array<double, N>& a) {
    Eigen::Matrix<double, N, 1> v;
    for (int i = 0; i < N; ++i) v[i] = a[i];
    return v;
  }
};

template <typename T>
concept NumberListOption = requires { OptionTraits<T>::kSize; };

// Counts the members a field list names (each field, section, inline struct and skipped
// member once; a group's fields one each): ListedMemberCount<T>() must equal
// AggregateMemberCount<T>(), so a member added to the struct but not to its list is caught.
class MemberCounter {
 public:
  template <typename T, typename... R>
  void operator()(const char*, T&, const char*, const char*, const R&...) { ++count_; }
  template <typename S>
  void Section(const char*, S&, const char* = "") { ++count_; }
  template <typename F>
  void Group(const char*, const char*, F&& fn) { fn(*this); }
  template <typename S>
  void Inline(S&) { ++count_; }
  template <typename T>
  void Skip(T&) { ++count_; }
  std::size_t count() const { return count_; }

 private:
  std::size_t count_ = 0;
};

template <typename T>
std::size_t ListedMemberCount() {
  T options;  // (not T{}: GCC 12 warns maybe-uninitialized on vector members of big aggregates)
  MemberCounter counter;
  options.VisitFields(counter);
  return counter.count();
}

namespace options_detail {
struct AnyMember {
  template <typename T>
  operator T() const;  // never defined: used in unevaluated brace initialization only
};
template <std::size_t>
using AnyMemberAt = AnyMember;
template <typename T, std::size_t... I>
constexpr bool BraceInitializable(std::index_sequence<I...>) {
  return requires { T{AnyMemberAt<I>{}...}; };
}
template <typename T, std::size_t N>
constexpr std::size_t CountMembers() {
  if constexpr (N >= 200 || !BraceInitializable<T>(std::make_index_sequence<N + 1>{})) {
    return N;
  } else {
    return CountMembers<T, N + 1>();
  }
}
}  // namespace options_detail

// The number of direct members (and base classes) of the aggregate T, by the largest brace
// initializer it accepts.
template <typename T>
constexpr std::size_t AggregateMemberCount() {
  static_assert(std::is_aggregate_v<T>, "an Options struct must be an aggregate");
  return options_detail::CountMembers<T, 0>();
}

}  // namespace dvio
