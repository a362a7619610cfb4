// YAML load and save of any Options struct with a field list (config/options.h).
//
// Loading (ApplyOptionsYaml / LoadOptionsFile / LoadOptionsText): the keys present are read
// over the given options (every key is optional: an absent one keeps its value); an unknown
// key, a value of the wrong type or shape, a non-finite number, a broken rule or a failed
// ValidateOptions throws ParseError naming the file, the line and the key ("tracker.lambda_min").
// Nothing is changed when loading fails.
// Saving (OptionsToYaml): every field, one per line, "key: value  # [unit] doc (rule)";
// numbers in their shortest exact form, so loading the text gives the same options.
#pragma once

#include <yaml-cpp/yaml.h>

#include <array>
#include <charconv>
#include <cmath>
#include <cstdint>
#include <istream>
#include <limits>
#include <set>
#include <sstream>
#include <string>
#include <type_traits>
#include <vector>

#include "dvio/config/options.h"
#include "dvio/config/parse_error.h"

namespace dvio {

// Parses YAML text (`name` stands for the file in messages) or a file; a syntax error or an
// unreadable file throws ParseError.
YAML::Node ParseYamlText(const std::string& text, const std::string& name);
YAML::Node ParseYamlFile(const std::string& path);

namespace options_detail {

inline int LineOf(const YAML::Node& node) { return node.Mark().line >= 0 ? node.Mark().line + 1 : 0; }

// "1e-06" style shortest round-trip text of a number.
template <typename T>
std::string FormatNumber(T v) {
  char buf[64];
  const auto r = std::to_chars(buf, buf + sizeof(buf), v);
  return std::string(buf, r.ptr);
}
std::string QuoteString(const std::string& s);
// Empty if `s` is a valid option string, else why not.
std::string StringProblem(const std::string& s);

template <typename... R>
std::string RuleText(const R&... rules);

template <typename T>
struct IsNames : std::false_type {};
template <typename E>
struct IsNames<opt::Names<E>> : std::true_type {};

template <typename T>
struct IsNumberVector : std::false_type {};
template <typename E, typename A>
struct IsNumberVector<std::vector<E, A>> : std::bool_constant<std::is_arithmetic_v<E> && !std::is_same_v<E, bool>> {};

template <typename T>
struct IsCheck : std::false_type {};
template <typename T>
struct IsCheck<opt::Check<T>> : std::true_type {};

template <typename E, typename... R>
const opt::Names<E>* FindNames(const R&... rules) {
  const opt::Names<E>* found = nullptr;
  (
      [&] {
        if constexpr (std::is_same_v<R, opt::Names<E>>) found = &rules;
      }(),
      ...);
  return found;
}
template <typename... R>
const opt::OneOf* FindOneOf(const R&... rules) {
  const opt::OneOf* found = nullptr;
  (
      [&] {
        if constexpr (std::is_same_v<R, opt::OneOf>) found = &rules;
      }(),
      ...);
  return found;
}

template <typename E>
std::string NameList(const opt::Names<E>& names) {
  std::string s;
  for (const auto& [name, value] : names.names) s += (s.empty() ? "" : ", ") + std::string(name);
  return s;
}
inline std::string ValueList(const opt::OneOf& one_of) {
  std::string s;
  for (const char* value : one_of.values) s += (s.empty() ? "" : ", ") + std::string(value);
  return s;
}

template <typename... R>
std::string RuleText(const R&... rules) {
  std::string s;
  [[maybe_unused]] auto add = [&](const std::string& t) { s += (s.empty() ? "" : ", ") + t; };
  (
      [&] {
        using Rule = std::decay_t<R>;
        if constexpr (std::is_same_v<Rule, opt::Min>) add(">= " + FormatNumber(rules.value));
        else if constexpr (std::is_same_v<Rule, opt::Max>) add("<= " + FormatNumber(rules.value));
        else if constexpr (std::is_same_v<Rule, opt::Above>) add("> " + FormatNumber(rules.value));
        else if constexpr (std::is_same_v<Rule, opt::Below>) add("< " + FormatNumber(rules.value));
        else if constexpr (IsNames<Rule>::value) add("one of " + NameList(rules));
        else if constexpr (std::is_same_v<Rule, opt::OneOf>) add("one of " + ValueList(rules));
        else if constexpr (IsCheck<Rule>::value) {
          if (*rules.text) add(rules.text);
        }
      }(),
      ...);
  return s;
}

// Validation across fields, where the struct has it (ADL: void ValidateOptions(const S&)).
template <typename S>
void ValidateIfAny(const S& options, const std::string& file, int line, const std::string& key) {
  if constexpr (requires { ValidateOptions(options); }) {
    try {
      ValidateOptions(options);
    } catch (const std::invalid_argument& e) {
      throw ParseError(file, line, key, e.what());
    }
  }
}

class YamlReader {
 public:
  YamlReader(const YAML::Node& node, const std::string& file, std::string prefix)
      : node_(node), file_(file), prefix_(std::move(prefix)) {}

  template <typename T, typename... R>
  void operator()(const char* key, T& field, const char*, const char*, const R&... rules) {
    used_.insert(key);
    const YAML::Node v = node_[key];
    if (!v) return;
    T value = field;
    Parse(v, Path(key), &value, rules...);
    (
        [&] {
          if constexpr (std::is_same_v<std::decay_t<R>, opt::Check<T>>) {
            const std::string problem = rules.problem(value);
            if (!problem.empty()) Fail(v, Path(key), problem);
          }
        }(),
        ...);
    field = value;
  }

  template <typename S>
  void Section(const char* key, S& member, const char* = "") {
    Group(key, "", [&](YamlReader& child) { member.VisitFields(child); });
    const YAML::Node v = node_[key];
    if (v) ValidateIfAny(member, file_, LineOf(v), Path(key));
  }

  template <typename F>
  void Group(const char* key, const char*, F&& fn) {
    used_.insert(key);
    const YAML::Node v = node_[key];
    if (!v || v.IsNull()) return;
    if (!v.IsMap()) throw ParseError(file_, LineOf(v), Path(key), "expected a map of options");
    YamlReader child(v, file_, Path(key) + ".");
    fn(child);
    child.CheckUnknownKeys({});
  }

  template <typename S>
  void Inline(S& member) {
    member.VisitFields(*this);
    ValidateIfAny(member, file_, LineOf(node_), prefix_.empty() ? "" : prefix_.substr(0, prefix_.size() - 1));
  }

  template <typename T>
  void Skip(T&) {}

  void CheckUnknownKeys(const std::set<std::string>& ignored) const {
    for (const auto& kv : node_) {
      if (!kv.first.IsScalar()) throw ParseError(file_, LineOf(kv.first), "a key must be a plain name");
      const std::string key = kv.first.Scalar();
      if (!used_.count(key) && !ignored.count(key)) {
        throw ParseError(file_, LineOf(kv.first), prefix_ + key, "unknown key");
      }
    }
  }

 private:
  std::string Path(const char* key) const { return prefix_ + key; }

  [[noreturn]] void Fail(const YAML::Node& v, const std::string& key, const std::string& message) const {
    throw ParseError(file_, LineOf(v), key, message);
  }

  template <typename T, typename... R>
  void Parse(const YAML::Node& v, const std::string& key, T* value, const R&... rules) const {
    if constexpr (IsNumberVector<T>::value) {
      if (!v.IsSequence()) Fail(v, key, "expected a list of numbers [a, b, ...]");
      T list;
      for (std::size_t i = 0; i < v.size(); ++i) {
        list.push_back(Number<typename T::value_type>(v[i], key));
        CheckRanges(v[i], key, static_cast<double>(list.back()), rules...);
      }
      *value = std::move(list);
    } else if constexpr (NumberListOption<T>) {
      using Traits = OptionTraits<T>;
      constexpr int n = Traits::kSize;
      if (!v.IsSequence() || static_cast<int>(v.size()) != n) {
        Fail(v, key, "expected a list of " + std::to_string(n) + " numbers " + Traits::kShape);
      }
      std::array<double, n> numbers{};
      for (int i = 0; i < n; ++i) numbers[i] = Number<double>(v[i], key);
      try {
        *value = Traits::FromNumbers(numbers);
      } catch (const std::invalid_argument& e) {
        Fail(v, key, e.what());
      }
    } else {
      if (!v.IsScalar()) Fail(v, key, "expected a single value");
      const std::string& text = v.Scalar();
      if constexpr (std::is_same_v<T, bool>) {
        bool b = false;
        if (!YAML::convert<bool>::decode(v, b)) Fail(v, key, "expected true or false, not '" + text + "'");
        *value = b;
      } else if constexpr (std::is_enum_v<T>) {
        static_assert((std::is_same_v<R, opt::Names<T>> || ...), "an enum option needs an opt::Names rule");
        const opt::Names<T>* names = FindNames<T>(rules...);
        for (const auto& [name, e] : names->names) {
          if (text == name) {
            *value = e;
            return;
          }
        }
        Fail(v, key, "must be one of " + NameList(*names) + ", not '" + text + "'");
      } else if constexpr (std::is_same_v<T, std::string>) {
        const std::string problem = StringProblem(text);
        if (!problem.empty()) Fail(v, key, problem);
        if (const opt::OneOf* one_of = FindOneOf(rules...)) {
          bool ok = false;
          for (const char* allowed : one_of->values) ok = ok || text == allowed;
          if (!ok) Fail(v, key, "must be one of " + ValueList(*one_of) + ", not '" + text + "'");
        }
        *value = text;
      } else {
        static_assert(std::is_arithmetic_v<T>, "unsupported option type: add an OptionTraits specialization");
        *value = Number<T>(v, key);
        CheckRanges(v, key, static_cast<double>(*value), rules...);
      }
    }
  }

  template <typename T>
  T Number(const YAML::Node& v, const std::string& key) const {
    if (!v.IsScalar()) Fail(v, key, "expected a number");
    const std::string& text = v.Scalar();
    if constexpr (std::is_floating_point_v<T>) {
      double x = 0;
      if (!YAML::convert<double>::decode(v, x)) Fail(v, key, "expected a number, not '" + text + "'");
      if (!std::isfinite(x)) Fail(v, key, "must be a finite number, not '" + text + "'");
      return static_cast<T>(x);
    } else {
      const char* begin = text.data();
      const char* end = text.data() + text.size();
      if (begin != end && *begin == '+') ++begin;
      T x{};
      const auto r = std::from_chars(begin, end, x);
      if (r.ec == std::errc::result_out_of_range) Fail(v, key, "integer out of range: '" + text + "'");
      if (r.ec != std::errc() || r.ptr != end || begin == end) Fail(v, key, "expected an integer, not '" + text + "'");
      return x;
    }
  }

  template <typename... R>
  void CheckRanges(const YAML::Node& v, const std::string& key, [[maybe_unused]] double x, const R&... rules) const {
    (
        [&] {
          using Rule = std::decay_t<R>;
          bool ok = true;
          if constexpr (std::is_same_v<Rule, opt::Min>) ok = x >= rules.value;
          else if constexpr (std::is_same_v<Rule, opt::Max>) ok = x <= rules.value;
          else if constexpr (std::is_same_v<Rule, opt::Above>) ok = x > rules.value;
          else if constexpr (std::is_same_v<Rule, opt::Below>) ok = x < rules.value;
          if (!ok) Fail(v, key, "must be " + RuleText(rules) + ", not " + v.Scalar());
        }(),
        ...);
  }

  const YAML::Node node_;
  const std::string& file_;
  std::string prefix_;
  std::set<std::string> used_;
};

class YamlWriter {
 public:
  YamlWriter(std::ostringstream* out, std::string indent) : out_(out), indent_(std::move(indent)) {}

  template <typename T, typename... R>
  void operator()(const char* key, const T& field, const char* unit, const char* doc, const R&... rules) {
    *out_ << indent_ << key << ": " << Value(field, rules...) << Comment(unit, doc, RuleText(rules...)) << "\n";
  }
  template <typename S>
  void Section(const char* key, S& member, const char* doc = "") {
    Group(key, doc, [&](YamlWriter& child) { member.VisitFields(child); });
  }
  template <typename F>
  void Group(const char* key, const char* doc, F&& fn) {
    *out_ << indent_ << key << ":" << Comment("", doc, "") << "\n";
    YamlWriter child(out_, indent_ + "  ");
    fn(child);
  }
  template <typename S>
  void Inline(S& member) {
    member.VisitFields(*this);
  }
  template <typename T>
  void Skip(T&) {}

 private:
  static std::string Comment(const std::string& unit, const std::string& doc, const std::string& rules) {
    std::string c;
    if (!unit.empty()) c += "[" + unit + "]";
    if (!doc.empty()) c += (c.empty() ? "" : " ") + doc;
    if (!rules.empty()) c += (c.empty() ? "(" : " (") + rules + ")";
    return c.empty() ? "" : "  # " + c;
  }

  template <typename T, typename... R>
  static std::string Value(const T& v, const R&... rules) {
    if constexpr (IsNumberVector<T>::value) {
      std::string s = "[";
      for (std::size_t i = 0; i < v.size(); ++i) s += (i ? ", " : "") + FormatNumber(v[i]);
      return s + "]";
    } else if constexpr (NumberListOption<T>) {
      std::string s = "[";
      const auto numbers = OptionTraits<T>::ToNumbers(v);
      for (std::size_t i = 0; i < numbers.size(); ++i) s += (i ? ", " : "") + FormatNumber(numbers[i]);
      return s + "]";
    } else if constexpr (std::is_same_v<T, bool>) {
      return v ? "true" : "false";
    } else if constexpr (std::is_enum_v<T>) {
      for (const auto& [name, e] : FindNames<T>(rules...)->names) {
        if (e == v) return name;
      }
      return "\"<unnamed value " + std::to_string(static_cast<long long>(v)) + ">\"";
    } else if constexpr (std::is_same_v<T, std::string>) {
      return QuoteString(v);
    } else {
      return FormatNumber(v);
    }
  }

  std::ostringstream* out_;
  std::string indent_;
};

}  // namespace options_detail

// Reads the keys present in `root` over `*options` (see above). `ignored`: top-level keys
// accepted and not read (e.g. recorded input paths in a run's options.yaml).
template <typename T>
void ApplyOptionsYaml(const YAML::Node& root, const std::string& file, T* options,
                      const std::set<std::string>& ignored = {}) {
  if (!root || root.IsNull()) return;
  if (!root.IsMap()) throw ParseError(file, options_detail::LineOf(root), "options must be a YAML map of keys");
  T read = *options;
  try {
    options_detail::YamlReader reader(root, file, "");
    read.VisitFields(reader);
    reader.CheckUnknownKeys(ignored);
    options_detail::ValidateIfAny(read, file, 0, "");
  } catch (const YAML::Exception& e) {
    throw ParseError(file, e.mark.line >= 0 ? e.mark.line + 1 : 0, e.msg);
  }
  *options = read;
}

template <typename T>
T LoadOptionsText(const std::string& text, const std::string& name, T base = T{}) {
  ApplyOptionsYaml(ParseYamlText(text, name), name, &base);
  return base;
}
template <typename T>
T LoadOptionsFile(const std::string& path, T base = T{}) {
  ApplyOptionsYaml(ParseYamlFile(path), path, &base);
  return base;
}
std::string ReadStreamText(std::istream& in);
template <typename T>
T LoadOptions(std::istream& in, const std::string& name, T base = T{}) {
  return LoadOptionsText(ReadStreamText(in), name, std::move(base));
}

// The documented YAML of `options` (loads back to the same options). `header` lines are
// written first as comments.
template <typename T>
std::string OptionsToYaml(const T& options, const std::string& header = "") {
  std::ostringstream out;
  if (!header.empty()) {
    std::istringstream lines(header);
    for (std::string line; std::getline(lines, line);) out << "# " << line << "\n";
  }
  T copy = options;
  options_detail::YamlWriter writer(&out, "");
  copy.VisitFields(writer);
  return out.str();
}

// The `--print-config` text: the defaults, documented (a file a user can edit and pass back).
template <typename T>
std::string OptionsHelp(const std::string& title) {
  return OptionsToYaml(T{}, title + "\nEvery key is optional; the values shown are the defaults.");
}

}  // namespace dvio
