#include "xsq/core/config.hpp"

#include <algorithm>
#include <cerrno>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <iostream>
#include <mutex>
#include <set>
#include <sstream>

#include "xsq/core/choice.hpp"
#include "xsq/core/error.hpp"

namespace xsq {

namespace {

const KeySpec& require_key(const std::string& key) {
  const KeySpec* spec = find_key(key);
  if (spec == nullptr) fail(ErrorCode::UnknownKey, "unknown configuration key '" + key + "'");
  return *spec;
}

[[noreturn]] void wrong_type(const std::string& key, ValueType expected, const char* got) {
  fail(ErrorCode::WrongType,
       "configuration key '" + key + "' takes " + value_type_name(expected) + ", not " + got);
}

const char* held_type(const Value& v) {
  return value_type_name(static_cast<ValueType>(v.index()));
}

}  // namespace

const char* value_type_name(ValueType t) {
  switch (t) {
    case ValueType::Int:
      return "an integer";
    case ValueType::Double:
      return "a number";
    case ValueType::String:
      return "a string";
    case ValueType::Bool:
      return "a boolean";
  }
  return "?";
}

std::string value_to_string(const Value& v) {
  switch (v.index()) {
    case 0:
      return std::to_string(std::get<int64_t>(v));
    case 1: {
      // The shortest %g text that reads back as the same double ("0.1", not "0.10000000000000001").
      const double d = std::get<double>(v);
      char buf[32];
      for (int precision = 1; precision <= 17; ++precision) {
        std::snprintf(buf, sizeof buf, "%.*g", precision, d);
        if (std::strtod(buf, nullptr) == d) break;
      }
      return buf;
    }
    case 2:
      return std::get<std::string>(v);
    default:
      return std::get<bool>(v) ? "true" : "false";
  }
}

namespace {
std::vector<KeyGroup>& key_groups() {
  static std::vector<KeyGroup> groups;
  return groups;
}
bool schema_built = false;

std::vector<KeySpec> build_schema() {
  std::vector<KeyGroup> groups = key_groups();
  // By rank, then by first key, so that the order does not depend on the link order.
  std::stable_sort(groups.begin(), groups.end(), [](const KeyGroup& a, const KeyGroup& b) {
    if (a.rank != b.rank) return a.rank < b.rank;
    const std::string ka = a.keys.empty() ? "" : a.keys.front().key;
    const std::string kb = b.keys.empty() ? "" : b.keys.front().key;
    return ka < kb;
  });
  std::vector<KeySpec> schema;
  std::set<std::string> seen;
  for (const auto& g : groups)
    for (const auto& k : g.keys) {
      if (!seen.insert(k.key).second)
        fail(ErrorCode::Internal, "configuration key '" + k.key + "' is declared twice");
      schema.push_back(k);
    }
  return schema;
}
}  // namespace

bool register_key_group(KeyGroup group) {
  if (schema_built) std::abort();  // a registration after main started: a programming error
  key_groups().push_back(std::move(group));
  return true;
}

const std::vector<KeySpec>& config_schema() {
  static const std::vector<KeySpec> schema = [] {
    schema_built = true;
    return build_schema();
  }();
  return schema;
}

bool Range::contains(double v) const {
  if (lo_open ? !(v > lo) : !(v >= lo)) return false;
  if (hi_open ? !(v < hi) : !(v <= hi)) return false;
  return true;
}

std::string Range::describe() const {
  const bool has_lo = std::isfinite(lo), has_hi = std::isfinite(hi);
  // Whole bounds as integers ("1000000", not "1e+06"), others in the shortest exact form.
  const auto num = [](double v) {
    if (v == std::floor(v) && std::fabs(v) < 1e15) return std::to_string(static_cast<long long>(v));
    return value_to_string(Value(v));
  };
  if (has_lo && has_hi)
    return std::string("in ") + (lo_open ? "(" : "[") + num(lo) + ", " + num(hi) +
           (hi_open ? ")" : "]");
  if (has_lo) return std::string(lo_open ? "> " : ">= ") + num(lo);
  if (has_hi) return std::string(hi_open ? "< " : "<= ") + num(hi);
  return "a number";
}

void check_value(const KeySpec& spec, const Value& value) {
  if (spec.range && (value.index() == 0 || value.index() == 1)) {
    const double v = value.index() == 0 ? static_cast<double>(std::get<int64_t>(value))
                                        : std::get<double>(value);
    if (!spec.range->contains(v))
      fail(ErrorCode::OutOfRange,
           "configuration key '" + spec.key + "' must be " + spec.range->describe());
  }
  if (!spec.choices.empty() && value.index() == 2) {
    const std::string& v = std::get<std::string>(value);
    if (std::find(spec.choices.begin(), spec.choices.end(), v) == spec.choices.end())
      fail_unknown_choice(ErrorCode::InvalidArgument,
                          "value of configuration key '" + spec.key + "':", v, spec.choices);
  }
}

void check_key_value(const std::string& key, const Value& value) {
  const KeySpec& spec = require_key(key);
  if (spec.range && value.index() == 1 && !std::isfinite(std::get<double>(value)))
    fail(ErrorCode::OutOfRange,
         "configuration key '" + key + "' must be finite and " + spec.range->describe());
  check_value(spec, value);
}

int64_t key_default_int(const std::string& key) {
  return Config().get_int(key);
}

double key_default_double(const std::string& key) {
  return Config().get_double(key);
}

std::string key_default_string(const std::string& key) {
  return Config().get_string(key);
}

bool key_default_bool(const std::string& key) {
  return Config().get_bool(key);
}

namespace {

std::map<std::string, std::string>& alias_table() {
  static std::map<std::string, std::string> aliases;
  return aliases;
}

struct Deprecations {
  std::mutex mutex;
  std::set<std::string> noted;
  DeprecationHandler handler = [](const std::string& note) {
    std::cerr << "xsq: note: " << note << "\n";
  };
};

Deprecations& deprecations() {
  static Deprecations d;
  return d;
}

const KeySpec* find_canonical_key(const std::string& key) {
  for (const auto& spec : config_schema())
    if (spec.key == key) return &spec;
  return nullptr;
}

}  // namespace

bool register_key_alias(std::string old_key, std::string key) {
  if (schema_built || old_key == key || !alias_table().emplace(old_key, key).second) std::abort();
  return true;
}

const std::map<std::string, std::string>& key_aliases() {
  return alias_table();
}

DeprecationHandler set_deprecation_handler(DeprecationHandler handler) {
  Deprecations& d = deprecations();
  const std::lock_guard<std::mutex> lock(d.mutex);
  std::swap(d.handler, handler);
  return handler;
}

const KeySpec* find_key(const std::string& key) {
  if (const KeySpec* spec = find_canonical_key(key)) return spec;
  const auto alias = alias_table().find(key);
  if (alias == alias_table().end()) return nullptr;
  const KeySpec* spec = find_canonical_key(alias->second);
  if (spec == nullptr) return nullptr;
  Deprecations& d = deprecations();
  DeprecationHandler handler;
  {
    const std::lock_guard<std::mutex> lock(d.mutex);
    if (d.noted.insert(key).second) handler = d.handler;
  }
  if (handler)
    handler("configuration key '" + key + "' is deprecated: use '" + alias->second + "'");
  return spec;
}

bool Config::is_set(const std::string& key) const {
  const KeySpec* spec = find_key(key);
  return spec != nullptr && values_.count(spec->key) != 0;
}

void Config::set(const std::string& key, const Value& value) {
  const KeySpec& spec = require_key(key);
  const auto got = static_cast<ValueType>(value.index());
  Value stored = value;
  if (got == spec.type) {
    if (got == ValueType::Double && !std::isfinite(std::get<double>(value)))
      fail(ErrorCode::Numeric, "configuration key '" + key + "' must be finite");
  } else if (spec.type == ValueType::Double && got == ValueType::Int) {
    stored = static_cast<double>(std::get<int64_t>(value));
  } else {
    wrong_type(key, spec.type, held_type(value));
  }
  // A value outside the key's range or choices is refused here, where the caller set it, and the
  // config keeps its previous value (readers check again: check_value, checked_*).
  check_value(spec, stored);
  values_[spec.key] = std::move(stored);
}

bool is_seed_key(const KeySpec& spec) {
  const std::string& k = spec.key;
  const std::string tail = ".seed";
  return spec.type == ValueType::Int &&
         (k == "seed" ||
          (k.size() > tail.size() && k.compare(k.size() - tail.size(), tail.size(), tail) == 0));
}

void Config::set_from_string(const std::string& key, const std::string& text) {
  const KeySpec& spec = require_key(key);
  // strtoll and strtod stop at a NUL, and a string value is used as a C string (a path, a name):
  // a value with a NUL would be cut there ("12\0x" read as 12), so it is refused.
  if (const auto nul = text.find('\0'); nul != std::string::npos)
    fail(ErrorCode::InvalidArgument, "configuration key '" + key +
                                         "': the value holds a NUL byte (at offset " +
                                         std::to_string(nul) + "); a value is text without NUL");
  const auto bad = [&](const char* what) {
    fail(ErrorCode::WrongType,
         "configuration key '" + key + "' takes " + what + ", not '" + text + "'");
  };
  switch (spec.type) {
    case ValueType::Int: {
      if (is_seed_key(spec)) {
        // A seed is a uint64: decimal digits only (strtoull would accept "-1" and wrap it).
        const std::string digits = text.substr(text[0] == '-' || text[0] == '+' ? 1 : 0);
        if (digits.empty() || digits.find_first_not_of("0123456789") != std::string::npos)
          bad("an integer");
        errno = 0;
        const unsigned long long v = std::strtoull(digits.c_str(), nullptr, 10);
        if (text[0] == '-' || errno == ERANGE)
          fail(ErrorCode::OutOfRange, "configuration key '" + key +
                                          "' is a 64-bit seed: it must be in [0, "
                                          "18446744073709551615], not " +
                                          text);
        set(key, static_cast<int64_t>(static_cast<uint64_t>(v)));
        break;
      }
      errno = 0;
      char* end = nullptr;
      const long long v = std::strtoll(text.c_str(), &end, 10);
      if (text.empty() || *end != '\0' || errno == ERANGE) bad("an integer");
      set(key, static_cast<int64_t>(v));
      break;
    }
    case ValueType::Double: {
      errno = 0;
      char* end = nullptr;
      const double v = std::strtod(text.c_str(), &end);
      if (text.empty() || *end != '\0' || errno == ERANGE || !std::isfinite(v)) bad("a number");
      set(key, v);
      break;
    }
    case ValueType::String:
      set(key, text);
      break;
    case ValueType::Bool:
      if (text == "true" || text == "1" || text == "yes" || text == "on") {
        set(key, true);
      } else if (text == "false" || text == "0" || text == "no" || text == "off") {
        set(key, false);
      } else {
        bad("a boolean (true/false)");
      }
      break;
  }
}

void Config::set_assignment(const std::string& assignment) {
  const auto eq = assignment.find('=');
  if (eq == std::string::npos || eq == 0)
    fail(ErrorCode::InvalidArgument, "expected KEY=VALUE, got '" + assignment + "'");
  set_from_string(assignment.substr(0, eq), assignment.substr(eq + 1));
}

void Config::unset(const std::string& key) {
  values_.erase(require_key(key).key);
}

Value Config::get(const std::string& key) const {
  const KeySpec& spec = require_key(key);
  const auto it = values_.find(spec.key);
  return it == values_.end() ? spec.default_value : it->second;
}

int64_t Config::get_int(const std::string& key) const {
  const Value v = get(key);
  if (v.index() != 0) wrong_type(key, static_cast<ValueType>(v.index()), "an integer");
  return std::get<int64_t>(v);
}

double Config::get_double(const std::string& key) const {
  const Value v = get(key);
  if (v.index() == 0) return static_cast<double>(std::get<int64_t>(v));
  if (v.index() != 1) wrong_type(key, static_cast<ValueType>(v.index()), "a number");
  return std::get<double>(v);
}

std::string Config::get_string(const std::string& key) const {
  const Value v = get(key);
  if (v.index() != 2) wrong_type(key, static_cast<ValueType>(v.index()), "a string");
  return std::get<std::string>(v);
}

bool Config::get_bool(const std::string& key) const {
  const Value v = get(key);
  if (v.index() != 3) wrong_type(key, static_cast<ValueType>(v.index()), "a boolean");
  return std::get<bool>(v);
}

int64_t Config::checked_int(const std::string& key) const {
  const int64_t v = get_int(key);
  check_value(require_key(key), Value(v));
  return v;
}

double Config::checked_double(const std::string& key) const {
  const double v = get_double(key);
  check_value(require_key(key), Value(v));
  return v;
}

std::string Config::checked_string(const std::string& key) const {
  std::string v = get_string(key);
  check_value(require_key(key), Value(v));
  return v;
}

void Config::merge(const Config& over) {
  for (const auto& kv : over.values_) values_[kv.first] = kv.second;
}

}  // namespace xsq
