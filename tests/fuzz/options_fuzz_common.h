// Options-YAML fuzz helpers: parse the input as YAML in memory, apply a loader, and check
// the round trip the loaders document ("loading the written YAML gives the same options").
#pragma once

#include <yaml-cpp/yaml.h>

#include <optional>
#include <string>

#include "tests/fuzz/fuzz_common.h"

namespace dvio::fuzz {

// The input as a YAML document, or nullopt for a syntax error (the loaders' ParseError).
inline std::optional<YAML::Node> ParseYaml(const std::string& text) {
  try {
    return YAML::Load(text);
  } catch (const YAML::Exception&) {
    return std::nullopt;
  }
}

inline std::string Emit(const YAML::Node& node) {
  YAML::Emitter out;
  out << node;
  return out.c_str();
}

}  // namespace dvio::fuzz
