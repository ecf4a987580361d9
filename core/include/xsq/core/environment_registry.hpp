// Environments by name. Each environment is one file that registers its type with
// XSQ_REGISTER_ENVIRONMENT: its name, a one-line doc, its configuration keys (type, default,
// range or choices, doc) and its factory from a Config. The keys join the configuration schema
// (config.hpp), so they are set like any other key (--set, xsq_config_set_*); the core is linked
// whole, so such a file is never dropped. docs/adding-an-environment.md walks through one.
#pragma once

#include <functional>
#include <memory>
#include <string>
#include <utility>
#include <vector>

#include "xsq/core/config.hpp"
#include "xsq/core/environment.hpp"

namespace xsq {

struct EnvironmentType {
  std::string name;  // [a-z0-9_]+
  std::string doc;   // one line
  // The prefix of the environment's keys, which parameters "name:param=value" are completed with:
  // "env.<name>.".
  std::string key_prefix;
  std::vector<KeySpec> keys;  // each starts with key_prefix; registered at rank 500
  // Builds the environment from the keys of `cfg` (defaults for those not set); throws xsq::Error
  // naming the key at fault.
  std::function<std::unique_ptr<Environment>(const Config& cfg)> create;
  // The keys whose value names a file the environment reads (the grid's env.grid.map, the MDP
  // file): the experiment protocol records their content's digest, so that parts of a sweep whose
  // file changed are not mixed.
  std::vector<std::string> file_keys = {};
};

// Registers a type and its key group; call it before main (XSQ_REGISTER_ENVIRONMENT does). Aborts
// on a bad or repeated name, or a key outside the prefix (a programming error). Returns true.
bool register_environment(EnvironmentType type);

// XSQ_REGISTER_ENVIRONMENT(EnvironmentType{...}): registers at static initialisation.
#define XSQ_REGISTER_ENVIRONMENT(...)                                                          \
  namespace {                                                                                  \
  [[maybe_unused]] const bool XSQ_CONCAT(xsq_environment_registered_,                          \
                                         __LINE__) = ::xsq::register_environment(__VA_ARGS__); \
  }

// Every registered type, by name.
const std::vector<EnvironmentType>& environment_types();
// The names, in that order.
std::vector<std::string> environment_names();
// Throws Error(UnknownName) "unknown environment 'x' (expected one of: chain, grid)".
const EnvironmentType& find_environment(const std::string& name);
// The type owning a configuration key, or nullptr (a key of no environment).
const EnvironmentType* environment_of_key(const std::string& key);
// find_environment(name).create(cfg); errors are prefixed by "environment 'name': ".
std::unique_ptr<Environment> make_environment(const std::string& name, const Config& cfg);

// "name" or "name:param=value,param=value" (a parameter is a key without the type's prefix, or
// the full key). Throws Error(UnknownName) for an unknown environment, Error(UnknownKey) for a key
// the environment does not declare, and the errors of Config::set_from_string; all name the text.
struct EnvironmentSpec {
  std::string name;
  std::vector<std::pair<std::string, std::string>> values;  // full key, value text; in order
};
EnvironmentSpec parse_environment_spec(const std::string& text);
// The canonical text of a specification: "name", or "name:param=value,..." with the parameters in
// their order and without the type's key prefix; parse_environment_spec reads it back.
std::string environment_spec_text(const EnvironmentSpec& spec);

}  // namespace xsq
