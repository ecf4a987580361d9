#include "xsq/core/environment_registry.hpp"

#include <algorithm>
#include <cstdlib>

#include "xsq/core/choice.hpp"
#include "xsq/core/error.hpp"

namespace xsq {

namespace {

std::vector<EnvironmentType>& registered() {
  static std::vector<EnvironmentType> types;
  return types;
}

bool valid_name(const std::string& name) {
  return !name.empty() &&
         name.find_first_not_of("abcdefghijklmnopqrstuvwxyz0123456789_") == std::string::npos;
}

}  // namespace

bool register_environment(EnvironmentType type) {
  // A bad registration is a programming error, found by the first run of any test.
  if (!valid_name(type.name) || !type.create || type.key_prefix.empty()) std::abort();
  for (const auto& t : registered())
    if (t.name == type.name) std::abort();
  for (const auto& k : type.keys)
    if (k.key.rfind(type.key_prefix, 0) != 0) std::abort();
  register_key_group(KeyGroup{500, type.keys});
  auto& types = registered();
  types.push_back(std::move(type));
  std::sort(types.begin(), types.end(),
            [](const EnvironmentType& a, const EnvironmentType& b) { return a.name < b.name; });
  return true;
}

const std::vector<EnvironmentType>& environment_types() {
  return registered();
}

std::vector<std::string> environment_names() {
  std::vector<std::string> names;
  for (const auto& t : registered()) names.push_back(t.name);
  return names;
}

const EnvironmentType& find_environment(const std::string& name) {
  for (const auto& t : registered())
    if (t.name == name) return t;
  fail_unknown_choice(ErrorCode::UnknownName, "environment", name, environment_names());
}

const EnvironmentType* environment_of_key(const std::string& key) {
  for (const auto& t : registered())
    for (const auto& k : t.keys)
      if (k.key == key) return &t;
  return nullptr;
}

std::unique_ptr<Environment> make_environment(const std::string& name, const Config& cfg) {
  const EnvironmentType& type = find_environment(name);
  try {
    return type.create(cfg);
  } catch (const Error& e) {
    fail(e.code(), "environment '" + name + "': " + e.what());
  }
}

EnvironmentSpec parse_environment_spec(const std::string& text) {
  EnvironmentSpec spec;
  const auto colon = text.find(':');
  spec.name = text.substr(0, colon);
  const EnvironmentType& type = find_environment(spec.name);
  if (colon == std::string::npos) return spec;
  const std::string list = text.substr(colon + 1);
  size_t start = 0;
  while (true) {
    const size_t comma = list.find(',', start);
    const std::string item =
        list.substr(start, comma == std::string::npos ? std::string::npos : comma - start);
    const auto eq = item.find('=');
    if (eq == std::string::npos || eq == 0)
      fail(ErrorCode::InvalidArgument,
           "environment '" + spec.name + "': expected PARAM=VALUE, got '" + item + "'");
    std::string key = item.substr(0, eq);
    if (key.rfind(type.key_prefix, 0) != 0) key = type.key_prefix + key;
    bool known = false;
    std::vector<std::string> params;
    for (const auto& k : type.keys) {
      known = known || k.key == key;
      params.push_back(k.key.substr(type.key_prefix.size()));
    }
    if (!known)
      fail_unknown_choice(ErrorCode::UnknownKey,
                          "parameter of environment '" + spec.name + "':", item.substr(0, eq),
                          params);
    for (const auto& v : spec.values)
      if (v.first == key)
        fail(ErrorCode::InvalidArgument, "environment '" + spec.name + "': parameter '" +
                                             item.substr(0, eq) + "' is given twice");
    const std::string value = item.substr(eq + 1);
    try {
      Config probe;
      probe.set_from_string(key, value);  // throws naming the key
      check_value(*find_key(key), probe.get(key));
    } catch (const Error& e) {
      // "slippery=1;map=8x8": ';' is the separator of plugin parameters, not of these.
      const size_t semicolon = value.find(';');
      if (semicolon == std::string::npos || value.find('=', semicolon) == std::string::npos) throw;
      fail(e.code(),
           std::string(e.what()) + " (environment parameters are separated by ',', not ';')");
    }
    spec.values.emplace_back(key, value);
    if (comma == std::string::npos) break;
    start = comma + 1;
  }
  return spec;
}

std::string environment_spec_text(const EnvironmentSpec& spec) {
  const std::string& prefix = find_environment(spec.name).key_prefix;
  std::string text = spec.name;
  for (size_t i = 0; i < spec.values.size(); ++i) {
    const std::string& key = spec.values[i].first;
    text += (i == 0 ? ":" : ",") + (key.rfind(prefix, 0) == 0 ? key.substr(prefix.size()) : key) +
            "=" + spec.values[i].second;
  }
  return text;
}

}  // namespace xsq
