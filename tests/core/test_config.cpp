#include <gtest/gtest.h>

#include <cmath>
#include <set>

#include "xsq/core/choice.hpp"
#include "xsq/core/config.hpp"
#include "xsq/core/environment_registry.hpp"
#include "xsq/core/error.hpp"
#include "xsq/core/training.hpp"

using xsq::Config;
using xsq::ErrorCode;

namespace {
template <typename F>
void expect_error(F&& f, ErrorCode code, const std::string& needle) {
  try {
    f();
    FAIL() << "no error (expected '" << needle << "')";
  } catch (const xsq::Error& e) {
    EXPECT_EQ(e.code(), code) << e.what();
    EXPECT_NE(std::string(e.what()).find(needle), std::string::npos) << e.what();
  }
}
}  // namespace

TEST(Config, DefaultsAreSpecSection5) {
  Config c;
  EXPECT_EQ(c.get_double("alpha"), 0.1);
  EXPECT_EQ(c.get_double("gamma"), 0.99);
  EXPECT_EQ(c.get_double("epsilon.start"), 1.0);
  EXPECT_EQ(c.get_double("epsilon.end"), 0.25);
  EXPECT_EQ(c.get_int("epsilon.steps"), 50000);
  EXPECT_EQ(c.get_double("smooth.beta"), 0.2);
  EXPECT_EQ(c.get_double("smooth.delta_s"), 1.0);
  EXPECT_EQ(c.get_double("smooth.delta_a"), 1.4);
  EXPECT_EQ(c.get_double("xsq.delta"), 0.8);
  EXPECT_EQ(c.get_double("xsq.clip"), 0.4);
  EXPECT_EQ(c.get_double("xsq.iota"), 1e-5);
  EXPECT_EQ(c.get_string("xsq.threshold"), "linear");
  EXPECT_EQ(c.get_double("xsq.threshold.delta_end"), 1.0);
  EXPECT_EQ(c.get_int("xsq.threshold.steps"), 10000);
  EXPECT_EQ(c.get_string("similarity"), "inverse_distance");
  EXPECT_EQ(c.get_int("train.steps"), 80000);
  EXPECT_EQ(c.get_int("train.eval_every"), 500);
  EXPECT_EQ(c.get_int("train.eval_episodes"), 21);
  EXPECT_EQ(c.get_int("env.grid.max_steps"), 200);
}

TEST(Config, SetAndGet) {
  Config c;
  c.set("alpha", 0.5);
  c.set("alpha", int64_t{1});  // an integer is accepted for a number key
  EXPECT_EQ(c.get_double("alpha"), 1.0);
  c.set_from_string("epsilon.steps", "123");
  EXPECT_EQ(c.get_int("epsilon.steps"), 123);
  c.set_from_string("train.eval_at_start", "false");
  EXPECT_FALSE(c.get_bool("train.eval_at_start"));
  c.set_assignment("xsq.threshold=constant");
  EXPECT_EQ(c.get_string("xsq.threshold"), "constant");
  EXPECT_TRUE(c.is_set("alpha"));
  c.unset("alpha");
  EXPECT_FALSE(c.is_set("alpha"));
  EXPECT_EQ(c.get_double("alpha"), 0.1);
}

TEST(Config, UnknownKeyIsNamed) {
  Config c;
  expect_error([&] { c.set("alpah", 0.1); }, ErrorCode::UnknownKey, "'alpah'");
  expect_error([&] { c.get_double("no.such"); }, ErrorCode::UnknownKey, "'no.such'");
  expect_error([&] { c.set_from_string("bogus", "1"); }, ErrorCode::UnknownKey, "'bogus'");
}

TEST(Config, WrongTypeIsNamed) {
  Config c;
  expect_error([&] { c.set("epsilon.steps", 0.5); }, ErrorCode::WrongType, "'epsilon.steps'");
  expect_error([&] { c.set("alpha", std::string("x")); }, ErrorCode::WrongType, "'alpha'");
  expect_error([&] { c.set_from_string("alpha", "fast"); }, ErrorCode::WrongType, "'fast'");
  expect_error([&] { c.set_from_string("epsilon.steps", "12x"); }, ErrorCode::WrongType,
               "'epsilon.steps'");
  expect_error([&] { c.set_from_string("train.eval_at_start", "maybe"); }, ErrorCode::WrongType,
               "'train.eval_at_start'");
  expect_error([&] { c.get_string("alpha"); }, ErrorCode::WrongType, "'alpha'");
  expect_error([&] { c.set_assignment("alpha"); }, ErrorCode::InvalidArgument, "KEY=VALUE");
  expect_error([&] { c.set("alpha", std::nan("")); }, ErrorCode::Numeric, "'alpha'");
}

// A value with a NUL byte was cut at it: "12\0x" set the integer 12, "a.map\0junk" the path a.map
// (strtoll and strtod stop at the NUL, and a path is used as a C string). Found by fuzzing the
// environment specification parser ("grid:cell_size=3\0\0\0e\0,..." was accepted).
TEST(Config, EmbeddedNulIsRefused) {
  Config c;
  expect_error([&] { c.set_from_string("epsilon.steps", std::string("12\0x", 4)); },
               ErrorCode::InvalidArgument, "'epsilon.steps'");
  expect_error([&] { c.set_from_string("alpha", std::string("0.5\0", 4)); },
               ErrorCode::InvalidArgument, "NUL byte");
  expect_error([&] { c.set_from_string("env.grid.map", std::string("a.map\0junk", 10)); },
               ErrorCode::InvalidArgument, "NUL byte");
  expect_error([&] { c.set_assignment(std::string("env.grid.cell_size=3\0", 21)); },
               ErrorCode::InvalidArgument, "NUL byte");
  EXPECT_FALSE(c.is_set("epsilon.steps"));
  EXPECT_FALSE(c.is_set("env.grid.map"));
  expect_error([&] { xsq::parse_environment_spec(std::string("grid:cell_size=3\0\0\0e", 20)); },
               ErrorCode::InvalidArgument, "NUL byte");
}

TEST(Config, Merge) {
  Config a, b;
  a.set("alpha", 0.2);
  a.set("gamma", 0.5);
  b.set("gamma", 0.9);
  a.merge(b);
  EXPECT_EQ(a.get_double("alpha"), 0.2);
  EXPECT_EQ(a.get_double("gamma"), 0.9);
}

TEST(Config, SchemaIsTheRegisteredGroupsByRankWithoutDuplicates) {
  const auto& schema = xsq::config_schema();
  ASSERT_FALSE(schema.empty());
  EXPECT_EQ(schema.front().key, "alpha");      // rank 100: the agents' common keys come first
  EXPECT_EQ(schema.back().key, "train.seed");  // rank 600: the training loop's last
  std::set<std::string> keys;
  for (const auto& k : schema) EXPECT_TRUE(keys.insert(k.key).second) << k.key << " twice";
  for (const auto& k : schema) EXPECT_EQ(xsq::find_key(k.key), &k);
}

TEST(Config, RangesDescribeAndContainTheirBounds) {
  using xsq::Range;
  EXPECT_EQ(Range::open_closed(0, 1).describe(), "in (0, 1]");
  EXPECT_EQ(Range::closed(0, 1048576).describe(), "in [0, 1048576]");
  EXPECT_EQ(Range::at_least(1).describe(), ">= 1");
  EXPECT_EQ(Range::above(0).describe(), "> 0");
  EXPECT_EQ(Range::closed(1, 1000000).describe(), "in [1, 1000000]");
  EXPECT_EQ(Range::closed(0.5, 2.5).describe(), "in [0.5, 2.5]");
  EXPECT_EQ(Range::above(1e-5).describe(), "> 1e-05");
  EXPECT_FALSE(Range::open_closed(0, 1).contains(0.0));
  EXPECT_TRUE(Range::open_closed(0, 1).contains(1.0));
  EXPECT_TRUE(Range::open_closed(0, 1).contains(1e-300));
  EXPECT_FALSE(Range::open_closed(0, 1).contains(1.0000000000000002));
  EXPECT_TRUE(Range::at_least(1).contains(1.0));
  EXPECT_FALSE(Range::above(0).contains(0.0));
  EXPECT_FALSE(Range::closed(0, 1).contains(std::nan("")));
}

TEST(Config, CheckValueNamesTheKeyAndTheAcceptedValues) {
  const xsq::KeySpec num("k.num", xsq::ValueType::Double, 0.5, "doc",
                         xsq::Range::open_closed(0, 1));
  xsq::check_value(num, xsq::Value(1.0));
  expect_error([&] { xsq::check_value(num, xsq::Value(0.0)); }, ErrorCode::OutOfRange,
               "configuration key 'k.num' must be in (0, 1]");
  expect_error([&] { xsq::check_value(num, xsq::Value(int64_t{2})); }, ErrorCode::OutOfRange,
               "'k.num' must be in (0, 1]");
  const xsq::KeySpec str("k.str", xsq::ValueType::String, std::string("a"), "doc", std::nullopt,
                         {"a", "b"});
  xsq::check_value(str, xsq::Value(std::string("b")));
  expect_error([&] { xsq::check_value(str, xsq::Value(std::string("c"))); },
               ErrorCode::InvalidArgument,
               "unknown value of configuration key 'k.str': 'c' (expected one of: a, b)");
  const xsq::KeySpec free("k.free", xsq::ValueType::Double, 0.0, "doc");
  xsq::check_value(free, xsq::Value(-1e300));  // no range: everything goes
}

TEST(Choice, ParsesKnownNamesAndListsTheOthers) {
  const std::vector<std::pair<std::string, int>> choices = {{"one", 1}, {"two", 2}};
  EXPECT_EQ(xsq::parse_choice("number", "two", choices), 2);
  expect_error([&] { xsq::parse_choice("number", "three", choices, ErrorCode::UnknownName); },
               ErrorCode::UnknownName, "unknown number 'three' (expected one of: one, two)");
  EXPECT_EQ(xsq::join_names({}), "");
  EXPECT_EQ(xsq::join_names({"a"}), "a");
}

TEST(Config, TrainOptionsDefaultsAreTheKeysDefaults) {
  const xsq::TrainOptions plain;
  const xsq::TrainOptions from_keys = xsq::train_options_from_config(Config{});
  EXPECT_EQ(plain.steps, 80000);
  EXPECT_EQ(plain.steps, from_keys.steps);
  EXPECT_EQ(plain.eval_every, from_keys.eval_every);
  EXPECT_EQ(plain.eval_episodes, from_keys.eval_episodes);
  EXPECT_EQ(plain.eval_at_start, from_keys.eval_at_start);
  EXPECT_EQ(plain.seed, from_keys.seed);
  Config c;
  expect_error([&] { c.set("train.eval_episodes", int64_t{1000001}); }, ErrorCode::OutOfRange,
               "configuration key 'train.eval_episodes' must be in [1, 1000000]");
  expect_error([&] { c.set("train.steps", int64_t{-1}); }, ErrorCode::OutOfRange,
               "configuration key 'train.steps' must be >= 0");
  EXPECT_TRUE(c.explicit_values().empty());
}

// A deprecated spelling stands for its key in every call, and its first use in a process passes
// one note to the deprecation handler.
TEST(Config, DeprecatedSpellingsStandForTheirKeys) {
  std::vector<std::string> notes;
  const auto previous =
      xsq::set_deprecation_handler([&](const std::string& note) { notes.push_back(note); });
  ASSERT_EQ(xsq::key_aliases().at("env.slip"), "env.grid.slip");
  Config c;
  c.set("env.slip", 0.25);
  EXPECT_TRUE(c.is_set("env.grid.slip"));
  EXPECT_TRUE(c.is_set("env.slip"));
  EXPECT_EQ(c.get_double("env.grid.slip"), 0.25);
  EXPECT_EQ(c.explicit_values().count("env.slip"), 0u);  // stored under the key itself
  c.set_from_string("env.grid.slip", "0.5");             // the same key: replaced
  EXPECT_EQ(c.get_double("env.slip"), 0.5);
  EXPECT_EQ(c.explicit_values().size(), 1u);
  // A value the key refuses is refused under either spelling.
  expect_error([&] { c.set("env.slip", 2.0); }, ErrorCode::OutOfRange,
               "configuration key 'env.grid.slip' must be in [0, 1]");
  c.unset("env.slip");
  EXPECT_FALSE(c.is_set("env.grid.slip"));
  ASSERT_NE(xsq::find_key("env.slip"), nullptr);
  EXPECT_EQ(xsq::find_key("env.slip")->key, "env.grid.slip");
  EXPECT_EQ(xsq::find_key("env.no_such_key"), nullptr);
  // One note per spelling and process, whatever the number of uses (no other test of this binary
  // spells env.slip).
  size_t slip = 0;
  for (const auto& n : notes)
    if (n == "configuration key 'env.slip' is deprecated: use 'env.grid.slip'") ++slip;
  EXPECT_EQ(slip, 1u);
  xsq::set_deprecation_handler(previous);
}

// Seeds are uint64 (docs/reference/c-api-in-a-page.md): as text, 0 .. 2^64-1 is accepted and stored
// as the two's-complement int64 bits (what set() takes, and what the runs read back as the same
// uint64); a negative or larger number is out of range, naming the key. Other int keys keep int64
// text.
TEST(Config, SeedKeysTakeTheWholeUint64RangeAsText) {
  for (const char* key : {"seed", "train.seed"}) {
    Config c;
    c.set_from_string(key, "18446744073709551615");
    EXPECT_EQ(c.get_int(key), -1) << key;
    Config bits;
    bits.set(key, int64_t{-1});  // the two's-complement form stays accepted
    EXPECT_EQ(bits.get_int(key), -1) << key;
    c.set_from_string(key, "9223372036854775808");
    EXPECT_EQ(c.get_int(key), INT64_MIN) << key;
    c.set_from_string(key, "0");
    EXPECT_EQ(c.get_int(key), 0) << key;
    c.set_from_string(key, "7");
    expect_error([&] { c.set_from_string(key, "-1"); }, ErrorCode::OutOfRange,
                 std::string("'") + key + "'");
    expect_error([&] { c.set_from_string(key, "18446744073709551616"); }, ErrorCode::OutOfRange,
                 std::string("'") + key + "'");
    expect_error([&] { c.set_from_string(key, "12x"); }, ErrorCode::WrongType,
                 std::string("'") + key + "'");
    expect_error([&] { c.set_from_string(key, " 1"); }, ErrorCode::WrongType,
                 std::string("'") + key + "'");
    EXPECT_EQ(c.get_int(key), 7) << key << ": a refused value leaves the previous one";
  }
  Config c;
  c.set_from_string("train.seed", "18446744073709551615");
  EXPECT_EQ(xsq::train_options_from_config(c).seed, UINT64_MAX);
  expect_error([&] { c.set_from_string("train.steps", "18446744073709551615"); },
               ErrorCode::WrongType, "'train.steps'");
  EXPECT_TRUE(xsq::is_seed_key(*xsq::find_key("seed")));
  EXPECT_TRUE(xsq::is_seed_key(*xsq::find_key("train.seed")));
  EXPECT_FALSE(xsq::is_seed_key(*xsq::find_key("train.steps")));
}
