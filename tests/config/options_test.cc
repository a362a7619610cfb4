// The declarative options pattern (config/options.h, config/options_yaml.h) on a test struct
// that uses every kind of field, and the two checks of tests/support/options_checks.h shown
// to fail when they should.
#include <gtest/gtest-spi.h>
#include <gtest/gtest.h>

#include <Eigen/Core>
#include <array>
#include <cmath>
#include <stdexcept>
#include <string>
#include <vector>

#include "dvio/config/options.h"
#include "dvio/config/options_yaml.h"
#include "dvio/config/parse_error.h"
#include "tests/support/options_checks.h"

namespace dvio {
namespace {

enum class Color { kRed, kGreen, kBlue };

struct Inner {
  double gain = 1.5;
  int count = 3;
  template <typename V>
  void VisitFields(V& v) {
    v("gain", gain, "-", "a gain", opt::Above(0));
    v("count", count, "items", "a count", opt::Min(1), opt::Max(10));
  }
};
void ValidateOptions(const Inner& inner) {
  if (inner.gain * inner.count > 40) throw std::invalid_argument("gain x count must be <= 40");
}

struct Base {
  bool verbose = false;
  template <typename V>
  void VisitFields(V& v) {
    v("verbose", verbose, "", "print more");
  }
};

struct Outer : Base {
  double tolerance = 1e-6;
  uint64_t seed = 7;
  Color color = Color::kGreen;
  std::string name = "dvio";
  std::string solver = "dense";
  Eigen::Vector3d gravity = Eigen::Vector3d(0, 0, -9.81);
  std::vector<int> per_level = {10, 20};
  Inner inner;
  int grouped_a = 1;
  double grouped_b = 2.0;
  int derived = 0;  // not an option
  template <typename V>
  void VisitFields(V& v) {
    v.Inline(static_cast<Base&>(*this));
    v("tolerance", tolerance, "-", "relative", opt::Min(0));
    v("seed", seed, "", "");
    v("color", color, "", "which",
      opt::Names<Color>{{{"red", Color::kRed}, {"green", Color::kGreen}, {"blue", Color::kBlue}}});
    v("name", name, "", "free text");
    v("solver", solver, "", "", opt::OneOf{{"dense", "sparse"}});
    v("gravity", gravity, "m/s^2", "");
    v("per_level", per_level, "iterations", "per level", opt::Min(0));
    v.Section("inner", inner, "the inner options");
    v.Group("group", "two of this struct's fields", [&](auto& g) {
      g("a", grouped_a, "", "");
      g("b", grouped_b, "", "");
    });
    v.Skip(derived);
  }
};

// Loads `text`; returns the ParseError's what() ("" if it loaded).
std::string LoadError(const std::string& text, Outer* out = nullptr) {
  try {
    Outer o = LoadOptionsText<Outer>(text, "opts.yaml");
    if (out) *out = o;
    return "";
  } catch (const ParseError& e) {
    return e.what();
  }
}

TEST(Options, EveryKindOfFieldLoads) {
  Outer o;
  ASSERT_EQ(LoadError("verbose: true\ntolerance: 1e-3\nseed: 18446744073709551615\ncolor: blue\nname: \"a b\"\n"
                      "solver: sparse\ngravity: [1, 2, 3]\nper_level: [1, 2, 3]\ninner: {gain: 2, count: 4}\n"
                      "group: {a: 5, b: 6.5}\n",
                      &o),
            "");
  EXPECT_TRUE(o.verbose);
  EXPECT_EQ(o.tolerance, 1e-3);
  EXPECT_EQ(o.seed, 18446744073709551615ull);
  EXPECT_EQ(o.color, Color::kBlue);
  EXPECT_EQ(o.name, "a b");
  EXPECT_EQ(o.solver, "sparse");
  EXPECT_EQ(o.gravity, Eigen::Vector3d(1, 2, 3));
  EXPECT_EQ(o.per_level, (std::vector<int>{1, 2, 3}));
  EXPECT_EQ(o.inner.gain, 2.0);
  EXPECT_EQ(o.inner.count, 4);
  EXPECT_EQ(o.grouped_a, 5);
  EXPECT_EQ(o.grouped_b, 6.5);
  // Absent keys keep the base's values.
  Outer base;
  base.tolerance = 0.25;
  EXPECT_EQ(LoadOptionsText<Outer>("seed: 3\n", "opts.yaml", base).tolerance, 0.25);
}

TEST(Options, ErrorsNameFileLineAndKey) {
  EXPECT_EQ(LoadError("seed: 1\nbogus: 2\n"), "opts.yaml:2: key 'bogus': unknown key");
  EXPECT_EQ(LoadError("inner:\n  gain: 2\n  cuont: 3\n"), "opts.yaml:3: key 'inner.cuont': unknown key");
  EXPECT_EQ(LoadError("\ninner: {gain: -1}\n"), "opts.yaml:2: key 'inner.gain': must be > 0, not -1");
  EXPECT_EQ(LoadError("inner: {count: 11}\n"), "opts.yaml:1: key 'inner.count': must be <= 10, not 11");
  EXPECT_EQ(LoadError("inner: {count: 2.5}\n"), "opts.yaml:1: key 'inner.count': expected an integer, not '2.5'");
  EXPECT_EQ(LoadError("seed: -1\n"), "opts.yaml:1: key 'seed': expected an integer, not '-1'");
  EXPECT_EQ(LoadError("seed: 18446744073709551616\n"),
            "opts.yaml:1: key 'seed': integer out of range: '18446744073709551616'");
  EXPECT_EQ(LoadError("tolerance: .inf\n"), "opts.yaml:1: key 'tolerance': must be a finite number, not '.inf'");
  EXPECT_EQ(LoadError("tolerance: abc\n"), "opts.yaml:1: key 'tolerance': expected a number, not 'abc'");
  EXPECT_EQ(LoadError("verbose: 2\n"), "opts.yaml:1: key 'verbose': expected true or false, not '2'");
  EXPECT_EQ(LoadError("color: pink\n"), "opts.yaml:1: key 'color': must be one of red, green, blue, not 'pink'");
  EXPECT_EQ(LoadError("solver: ceres\n"), "opts.yaml:1: key 'solver': must be one of dense, sparse, not 'ceres'");
  EXPECT_EQ(LoadError("name: \"a\\tb\"\n"), "opts.yaml:1: key 'name': control character in a string value");
  EXPECT_EQ(LoadError("name: \"\\xff\"\n"), "");  // an escape YAML decodes to U+00FF, valid UTF-8
  EXPECT_EQ(LoadError("name: [1]\n"), "opts.yaml:1: key 'name': expected a single value");
  EXPECT_EQ(LoadError("gravity: [1, 2]\n"), "opts.yaml:1: key 'gravity': expected a list of 3 numbers [x, y, z]");
  EXPECT_EQ(LoadError("per_level: [1, -2]\n"), "opts.yaml:1: key 'per_level': must be >= 0, not -2");
  EXPECT_EQ(LoadError("inner: 3\n"), "opts.yaml:1: key 'inner': expected a map of options");
  EXPECT_EQ(LoadError("inner: {gain: 5, count: 9}\n"), "opts.yaml:1: key 'inner': gain x count must be <= 40");
  EXPECT_EQ(LoadError("[1, 2]\n"), "opts.yaml:1: options must be a YAML map of keys");
  EXPECT_EQ(LoadError("seed: [\n").rfind("opts.yaml:", 0), 0u);
  // Nothing changes when loading fails.
  Outer o;
  o.seed = 99;
  EXPECT_THROW(ApplyOptionsYaml(ParseYamlText("seed: 5\nbogus: 1\n", "m"), "m", &o), ParseError);
  EXPECT_EQ(o.seed, 99u);
  EXPECT_THROW(LoadOptionsFile<Outer>("/nonexistent/dvio_options.yaml"), ParseError);
}

TEST(Options, InvalidUtf8IsRefused) {
  for (const std::string& bad : {std::string("\xc3"), std::string("\xe2\x82"), std::string("\xc0\xaf"),
                                std::string("\xed\xa0\x80"), std::string("\xf8\x88\x80\x80\x80")}) {
    EXPECT_NE(options_detail::StringProblem(bad), "") << "accepted " << bad.size() << " bytes";
  }
  EXPECT_EQ(options_detail::StringProblem("h\xc3\xa9llo \xe2\x82\xac \xf0\x9f\x98\x80"), "");
}

TEST(Options, WrittenTextIsDocumentedAndLoadsBack) {
  Outer o;
  o.name = "quote \" backslash \\ hash # colon: x";
  o.tolerance = 0.1;
  const std::string text = OptionsToYaml(o, "header line");
  EXPECT_EQ(text.rfind("# header line\n", 0), 0u) << text;
  EXPECT_NE(text.find("tolerance: 0.1  # [-] relative (>= 0)\n"), std::string::npos) << text;
  EXPECT_NE(text.find("color: green  # which (one of red, green, blue)\n"), std::string::npos) << text;
  EXPECT_NE(text.find("inner:  # the inner options\n  gain: 1.5  # [-] a gain (> 0)\n"), std::string::npos) << text;
  EXPECT_NE(text.find("group:  # two of this struct's fields\n  a: 1\n"), std::string::npos) << text;
  EXPECT_EQ(text.find("derived"), std::string::npos) << text;
  const Outer back = LoadOptionsText<Outer>(text, "written.yaml");
  EXPECT_EQ(back.name, o.name);
  EXPECT_EQ(OptionsToYaml(back, "header line"), text);
  EXPECT_NE(OptionsHelp<Outer>("dvio test").find("the values shown are the defaults"), std::string::npos);
}

TEST(Options, EveryMemberListedAndRoundTrips) {
  testing::ExpectEveryMemberListed<Inner>("Inner");
  testing::ExpectEveryMemberListed<Outer>("Outer");
  testing::ExpectEveryFieldRoundTrips<Outer>();
}

// The checks fail where they should: a member missing from the list, a field whose value
// does not survive the text (a type written with float precision only).
struct Forgetful {
  int listed = 1;
  int forgotten = 2;
  template <typename V>
  void VisitFields(V& v) {
    v("listed", listed, "", "");
  }
};

struct FloatOnly {
  double value = 0.1;
};

}  // namespace

template <>
struct OptionTraits<FloatOnly> {
  static constexpr int kSize = 1;
  static constexpr const char* kShape = "[x]";
  // Writes float precision only: the smallest change of the value is lost in the text.
  static std::array<double, 1> ToNumbers(const FloatOnly& f) { return {static_cast<float>(f.value)}; }
  static FloatOnly FromNumbers(const std::array<double, 1>& a) { return {a[0]}; }
};

namespace {

struct Lossy {
  FloatOnly f;
  template <typename V>
  void VisitFields(V& v) {
    v("f", f, "", "");
  }
};

TEST(Options, ChecksCanFail) {
  EXPECT_EQ(ListedMemberCount<Forgetful>(), 1u);
  EXPECT_EQ(AggregateMemberCount<Forgetful>(), 2u);
  EXPECT_NONFATAL_FAILURE(testing::ExpectEveryMemberListed<Forgetful>("Forgetful"), "does not name every member");
  EXPECT_NONFATAL_FAILURE(testing::ExpectEveryFieldRoundTrips<Lossy>(), "does not change the written options");
  static_assert(AggregateMemberCount<Outer>() == 12);  // the base, 10 members, `derived`
}

}  // namespace
}  // namespace dvio
