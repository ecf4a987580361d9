// A keyed, typed configuration. Every key the library understands is declared once in the schema
// (config.cpp) with its type, default and meaning; setting an unknown key or a value of the wrong
// type is an error that names the key.
#pragma once

#include <cstdint>
#include <map>
#include <string>
#include <variant>
#include <vector>

namespace xsq {

enum class ValueType { Int = 0, Double = 1, String = 2, Bool = 3 };
using Value = std::variant<int64_t, double, std::string, bool>;

const char* value_type_name(ValueType t);
std::string value_to_string(const Value& v);

struct KeySpec {
  std::string key;
  ValueType type;
  Value default_value;
  std::string doc;
};

// All keys, in documentation order.
const std::vector<KeySpec>& config_schema();
// nullptr when the key is unknown.
const KeySpec* find_key(const std::string& key);

class Config {
 public:
  // Throws Error(UnknownKey) naming the key, or Error(WrongType) naming the key and the expected
  // type. An Int value is accepted for a Double key.
  void set(const std::string& key, const Value& value);
  // Parses text according to the key's type ("true"/"false"/"1"/"0" for Bool). Throws on bad text,
  // naming the key and the text.
  void set_from_string(const std::string& key, const std::string& text);
  // Parses "KEY=VALUE".
  void set_assignment(const std::string& assignment);
  void unset(const std::string& key);

  bool is_set(const std::string& key) const { return values_.count(key) != 0; }
  // Explicit value or the schema default. Throw Error(UnknownKey)/Error(WrongType).
  int64_t get_int(const std::string& key) const;
  double get_double(const std::string& key) const;
  std::string get_string(const std::string& key) const;
  bool get_bool(const std::string& key) const;
  Value get(const std::string& key) const;

  const std::map<std::string, Value>& explicit_values() const { return values_; }
  // Keys of this config with values, then those of `over` replacing them.
  void merge(const Config& over);

 private:
  std::map<std::string, Value> values_;
};

}  // namespace xsq
