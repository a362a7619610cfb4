// The two checks every Options struct with a field list (config/options.h) gets:
//   ExpectEveryMemberListed<T>()   the list names every member of the struct (a member added
//                                  to the struct but not to its list fails here);
//   ExpectEveryFieldRoundTrips(o)  each field in turn is changed (the smallest step the
//                                  value's type allows: the next double, +-1, the next enum
//                                  name, a string with quotes and '#'), written, read back into
//                                  a default struct and written again: the texts must match
//                                  and differ from the unchanged options' (a field that is
//                                  not written, not read, or loses digits fails, naming it).
#pragma once

#include <gtest/gtest.h>

#include <cmath>
#include <functional>
#include <limits>
#include <string>
#include <type_traits>

#include "dvio/config/options.h"
#include "dvio/config/options_yaml.h"

namespace dvio::testing {

namespace options_checks_detail {

// Changes the field with index `target` (depth-first over the list) and records its path.
class Perturber {
 public:
  explicit Perturber(int target, std::string prefix = "") : target_(target), prefix_(std::move(prefix)) {}

  template <typename T, typename... R>
  void operator()(const char* key, T& field, const char*, const char*, const R&... rules) {
    if (index_++ != target_) return;
    path_ = prefix_ + key;
    Change(&field, rules...);
  }
  template <typename S>
  void Section(const char* key, S& member, const char* = "") {
    Group(key, "", [&](Perturber& child) { member.VisitFields(child); });
  }
  template <typename F>
  void Group(const char* key, const char*, F&& fn) {
    Perturber child(target_ - index_, prefix_ + key + ".");
    fn(child);
    index_ += child.index_;
    if (!child.path_.empty()) path_ = child.path_;
  }
  template <typename S>
  void Inline(S& member) {
    member.VisitFields(*this);
  }
  template <typename T>
  void Skip(T&) {}

  int count() const { return index_; }
  const std::string& path() const { return path_; }

 private:
  template <typename... R>
  static double Upper(const R&... rules) {
    double u = std::numeric_limits<double>::infinity();
    (
        [&] {
          if constexpr (std::is_same_v<R, opt::Max> || std::is_same_v<R, opt::Below>) u = std::min(u, rules.value);
        }(),
        ...);
    return u;
  }
  template <typename... R>
  static double Lower(const R&... rules) {
    double l = -std::numeric_limits<double>::infinity();
    (
        [&] {
          if constexpr (std::is_same_v<R, opt::Min> || std::is_same_v<R, opt::Above>) l = std::max(l, rules.value);
        }(),
        ...);
    return l;
  }
  template <typename E, typename... R>
  static void NextName(E* e, const R&... rules) {
    const opt::Names<E>* names = nullptr;
    (
        [&] {
          if constexpr (std::is_same_v<R, opt::Names<E>>) names = &rules;
        }(),
        ...);
    auto it = names->names.begin();
    while (it != names->names.end() && it->second != *e) ++it;
    ++it;
    *e = (it == names->names.end() ? names->names.begin() : it)->second;
  }

  template <typename T, typename... R>
  void Change(T* v, const R&... rules) {
    if constexpr (std::is_same_v<T, bool>) {
      *v = !*v;
    } else if constexpr (std::is_enum_v<T>) {
      NextName(v, rules...);
    } else if constexpr (std::is_same_v<T, std::string>) {
      const opt::OneOf* one_of = nullptr;
      (
          [&] {
            if constexpr (std::is_same_v<R, opt::OneOf>) one_of = &rules;
          }(),
          ...);
      if (one_of) {
        auto it = one_of->values.begin();
        while (it != one_of->values.end() && *v != *it) ++it;
        if (it != one_of->values.end()) ++it;
        *v = it == one_of->values.end() ? *one_of->values.begin() : *it;
      } else if ((... || std::is_same_v<R, opt::Check<std::string>>)) {
        (
            [&] {
              if constexpr (std::is_same_v<R, opt::Check<std::string>>) {
                // The rule's example (a value equal to it stays: reported as unchanged).
                *v = rules.example;
              }
            }(),
            ...);
      } else {
        *v += " \"q\" #c: d";
      }
    } else if constexpr (std::is_floating_point_v<T>) {
      const T up = std::nextafter(*v, std::numeric_limits<T>::infinity());
      *v = up <= Upper(rules...) && !(up == Upper(rules...) && (... || std::is_same_v<R, opt::Below>))
               ? up
               : std::nextafter(*v, -std::numeric_limits<T>::infinity());
    } else if constexpr (std::is_integral_v<T>) {
      *v = static_cast<double>(*v) + 1 <= Upper(rules...) && *v < std::numeric_limits<T>::max() ? *v + 1 : *v - 1;
      (void)Lower(rules...);
    } else if constexpr (requires { v->push_back(typename T::value_type{}); }) {
      v->push_back(typename T::value_type{1});
    } else {
      auto numbers = OptionTraits<T>::ToNumbers(*v);
      numbers[0] = std::nextafter(numbers[0], std::numeric_limits<double>::infinity());
      *v = OptionTraits<T>::FromNumbers(numbers);
    }
  }

  int target_;
  std::string prefix_;
  int index_ = 0;
  std::string path_;
};

}  // namespace options_checks_detail

template <typename T>
void ExpectEveryMemberListed(const char* name) {
  EXPECT_EQ(ListedMemberCount<T>(), AggregateMemberCount<T>())
      << name << ": the field list (VisitFields) does not name every member of the struct";
}

// `base`: the options every perturbation starts from (and the default a reload starts from
// is T{}). `load`: how the text is read back (default: the generic loader).
template <typename T, typename Load>
void ExpectEveryFieldRoundTrips(const T& base, Load&& load, const std::function<std::string(const T&)>& save) {
  const std::string base_text = save(base);
  int n = 0;
  {
    T probe = base;
    options_checks_detail::Perturber counter(-1);
    probe.VisitFields(counter);
    n = counter.count();
  }
  ASSERT_GT(n, 0);
  for (int i = 0; i < n; ++i) {
    T changed = base;
    options_checks_detail::Perturber p(i);
    changed.VisitFields(p);
    SCOPED_TRACE("field " + p.path());
    const std::string text = save(changed);
    EXPECT_NE(text, base_text) << "changing " << p.path() << " does not change the written options";
    T back = base;
    try {
      back = load(text);
    } catch (const std::exception& e) {
      ADD_FAILURE() << "written options do not load: " << e.what() << "\n" << text;
      continue;
    }
    EXPECT_EQ(save(back), text) << p.path() << " does not survive the round trip";
  }
}

template <typename T>
void ExpectEveryFieldRoundTrips(const T& base = T{}) {
  ExpectEveryFieldRoundTrips<T>(
      base, [](const std::string& text) { return LoadOptionsText<T>(text, "round_trip.yaml"); },
      [](const T& o) { return OptionsToYaml(o); });
}

}  // namespace dvio::testing
