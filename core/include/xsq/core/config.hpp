// A keyed, typed configuration. Every key the library understands is declared once, by the module
// that reads it (an algorithm, an environment, the training loop), with its type, default, range
// and meaning, in a key group registered with XSQ_REGISTER_KEYS; the schema is the union of the
// groups. Setting an unknown key or a value of the wrong type is an error that names the key.
#pragma once

#include <cstdint>
#include <functional>
#include <limits>
#include <map>
#include <optional>
#include <string>
#include <utility>
#include <variant>
#include <vector>

namespace xsq {

enum class ValueType { Int = 0, Double = 1, String = 2, Bool = 3 };
using Value = std::variant<int64_t, double, std::string, bool>;

const char* value_type_name(ValueType t);
std::string value_to_string(const Value& v);

// The accepted interval of a numeric key; an open end excludes its bound.
struct Range {
  double lo = -std::numeric_limits<double>::infinity();
  double hi = std::numeric_limits<double>::infinity();
  bool lo_open = false;
  bool hi_open = false;
  static Range closed(double lo, double hi) { return {lo, hi, false, false}; }
  static Range open_closed(double lo, double hi) { return {lo, hi, true, false}; }
  static Range at_least(double lo) { return {lo, std::numeric_limits<double>::infinity()}; }
  static Range above(double lo) { return {lo, std::numeric_limits<double>::infinity(), true}; }
  bool contains(double v) const;
  // "in (0, 1]", ">= 0", "> 0".
  std::string describe() const;
};

struct KeySpec {
  KeySpec(std::string key_, ValueType type_, Value default_value_, std::string doc_,
          std::optional<Range> range_ = std::nullopt, std::vector<std::string> choices_ = {})
      : key(std::move(key_)),
        type(type_),
        default_value(std::move(default_value_)),
        doc(std::move(doc_)),
        range(range_),
        choices(std::move(choices_)) {}
  std::string key;
  ValueType type;
  Value default_value;
  std::string doc;
  std::optional<Range> range;        // Int and Double keys: the accepted values
  std::vector<std::string> choices;  // String keys: the accepted values, when they are a list
};

// Whether `spec` is a 64-bit seed: an Int key named "seed" or ending in ".seed" ("train.seed").
// Its int64 holds the bits of a uint64 in [0, 2^64): set() takes any int64 (the two's-complement
// bits), set_from_string() a decimal text 0 .. 18446744073709551615 (Error(OutOfRange) otherwise).
bool is_seed_key(const KeySpec& spec);

// Error(OutOfRange) "configuration key 'K' must be in (0, 1]" for a number outside the key's
// range; Error(InvalidArgument) "configuration key 'K': unknown value 'v' (expected one of: a, b)"
// for a string not among its choices. Keys without a range or choices accept every value.
void check_value(const KeySpec& spec, const Value& value);
// check_value against the schema's spec of `key` (Error(UnknownKey) when there is none), for the
// constructors that take a key's value directly instead of a Config; a number that is not finite
// is outside every range ("configuration key 'K' must be finite and >= 0").
void check_key_value(const std::string& key, const Value& value);

// The schema default of `key`, for the structs whose members mirror keys (EpsilonSchedule,
// ThresholdParams, ...): their member initialisers read it here, so a default is written once, in
// the key's declaration. Error(UnknownKey) / Error(WrongType) as Config::get_*.
int64_t key_default_int(const std::string& key);
double key_default_double(const std::string& key);
std::string key_default_string(const std::string& key);
bool key_default_bool(const std::string& key);

// A group of keys declared by one module. Groups are listed by rank, then in registration order;
// keys within a group in declaration order. The library's ranks: 100 the agents' common keys,
// 200-399 algorithms (an algorithm's keys at its rank, algorithm_registry.hpp, and the keys two
// algorithms share just below theirs), 400 similarity and neighbourhoods, 500-599 environments,
// 600 training.
struct KeyGroup {
  int rank;
  std::vector<KeySpec> keys;
};
// Registers a group; call it before main (XSQ_REGISTER_KEYS does). Returns true.
bool register_key_group(KeyGroup group);

#define XSQ_CONCAT_INNER(a, b) a##b
#define XSQ_CONCAT(a, b) XSQ_CONCAT_INNER(a, b)
// XSQ_REGISTER_KEYS(rank, {KeySpec...}): registers a key group at static initialisation. The core
// is linked whole (xsq::core), so a file holding only registrations is never dropped.
#define XSQ_REGISTER_KEYS(rank, ...)                                                            \
  namespace {                                                                                   \
  [[maybe_unused]] const bool XSQ_CONCAT(xsq_keys_registered_,                                  \
                                         __LINE__) = ::xsq::register_key_group(::xsq::KeyGroup{ \
      rank, std::vector<::xsq::KeySpec> __VA_ARGS__});                                          \
  }

// All keys, in documentation order (the registered groups by rank). Throws Error(Internal) naming
// the key when two groups declare the same key.
const std::vector<KeySpec>& config_schema();
// nullptr when the key is unknown. A deprecated spelling (register_key_alias) gives the spec of the
// key it stands for, and its deprecation note (once per spelling and process).
const KeySpec* find_key(const std::string& key);

// Registers `old_key` as an accepted, deprecated spelling of `key` (before main, like the key
// groups; XSQ_REGISTER_KEY_ALIAS does): every Config call and find_key take it for `key`, and the
// first use of it in a process passes a one-line note to the deprecation handler. Aborts on a
// spelling registered twice (a programming error). Returns true.
bool register_key_alias(std::string old_key, std::string key);
#define XSQ_REGISTER_KEY_ALIAS(old_key, key)                                                  \
  namespace {                                                                                 \
  [[maybe_unused]] const bool XSQ_CONCAT(xsq_alias_registered_,                               \
                                         __LINE__) = ::xsq::register_key_alias(old_key, key); \
  }
// Every deprecated spelling and the key it stands for, by spelling.
const std::map<std::string, std::string>& key_aliases();
// Receives the deprecation notes ("configuration key 'env.slip' is deprecated: use
// 'env.grid.slip'"); the default handler writes "xsq: note: <note>" to stderr. An empty function
// silences them. Returns the previous handler. Thread-safe.
using DeprecationHandler = std::function<void(const std::string& note)>;
DeprecationHandler set_deprecation_handler(DeprecationHandler handler);

class Config {
 public:
  // Throws Error(UnknownKey) naming the key, or Error(WrongType) naming the key and the expected
  // type. An Int value is accepted for a Double key. A value outside the key's range or choices
  // throws as check_value and leaves the config unchanged.
  void set(const std::string& key, const Value& value);
  // Parses text according to the key's type ("true"/"false"/"1"/"0" for Bool). Throws on bad text,
  // naming the key and the text.
  void set_from_string(const std::string& key, const std::string& text);
  // Parses "KEY=VALUE".
  void set_assignment(const std::string& assignment);
  void unset(const std::string& key);

  // Whether `key` (or the key a deprecated spelling stands for) has an explicit value.
  bool is_set(const std::string& key) const;
  // Explicit value or the schema default. Throw Error(UnknownKey)/Error(WrongType).
  int64_t get_int(const std::string& key) const;
  double get_double(const std::string& key) const;
  std::string get_string(const std::string& key) const;
  bool get_bool(const std::string& key) const;
  Value get(const std::string& key) const;
  // The same, checked against the key's range or choices (check_value).
  int64_t checked_int(const std::string& key) const;
  double checked_double(const std::string& key) const;
  std::string checked_string(const std::string& key) const;

  const std::map<std::string, Value>& explicit_values() const { return values_; }
  // Keys of this config with values, then those of `over` replacing them.
  void merge(const Config& over);

 private:
  std::map<std::string, Value> values_;
};

}  // namespace xsq
