// Agent checkpoints (checkpoint.hpp) and resumable training (train_resume): for every registered
// algorithm (and the threshold policies with state), on a deterministic and on a slippery
// environment, train(40,000) + save + load + train_resume(40,000) equals train(80,000) bit for bit
// (Q-table, curve, and the whole saved state); corrupted, truncated and foreign files are refused.
#include <sys/resource.h>
#include <sys/stat.h>
#include <unistd.h>

#include <cfloat>
#include <cmath>
#include <csignal>
#include <cstdint>
#include <cstdio>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <functional>
#include <memory>
#include <new>
#include <random>
#include <string>
#include <vector>

#include "algorithms/double_q.hpp"
#include "test_agents_doubles.hpp"
#include "test_util.hpp"
#include "xsq/core/checkpoint.hpp"
#include "xsq/core/environment_registry.hpp"
#include "xsq/core/gridworld.hpp"
#include "xsq/core/hash.hpp"
#include "xsq/core/mdp_file.hpp"
#include "xsq/core/text_file.hpp"
#include "xsq/core/training.hpp"

using namespace xsq;
using xsq::test::error_of;
namespace fs = std::filesystem;

namespace {

// A fresh folder under the system's temporary folder.
std::string scratch(const std::string& name) {
  const fs::path d = fs::temp_directory_path() /
                     ("xsq_ckpt_" + name + "_" + std::to_string(static_cast<long>(::getpid())));
  fs::remove_all(d);
  fs::create_directories(d);
  return d.string();
}

// An environment by its specification (environment_registry.hpp).
std::unique_ptr<Environment> make_env(const std::string& spec) {
  const EnvironmentSpec s = parse_environment_spec(spec);
  Config c;
  for (const auto& [key, value] : s.values) c.set_from_string(key, value);
  return make_environment(s.name, c);
}

// The specification of a parameterised case's environment, named for the test's name.
std::string spec_of(const std::string& name) {
  if (name == "grid_slip") return "grid:slip=0.2";
  if (name == "frozenlake_slippery") return "frozenlake:slippery=true";
  return name;
}

// "algorithm" or "algorithm|key=value|key=value".
Config config_of(const std::string& spec, std::string& algorithm) {
  Config c;
  c.set("similarity", std::string("test_inverse_distance"));
  c.set("seed", int64_t{11});
  c.set("epsilon.steps", int64_t{30000});
  size_t at = spec.find('|');
  algorithm = spec.substr(0, at);
  while (at != std::string::npos) {
    const size_t next = spec.find('|', at + 1);
    c.set_assignment(spec.substr(at + 1, next == std::string::npos ? next : next - at - 1));
    at = next;
  }
  return c;
}

TrainOptions options(int64_t steps) {
  TrainOptions o;
  o.steps = steps;
  o.eval_every = 1000;
  o.eval_episodes = 3;
  o.seed = 5;
  return o;
}

bool same_bits(const Matrix& a, const Matrix& b) {
  return a.rows() == b.rows() && a.cols() == b.cols() &&
         std::memcmp(a.data(), b.data(), static_cast<size_t>(a.size()) * sizeof(double)) == 0;
}

bool same_curve(const std::vector<EvalPoint>& a, const std::vector<EvalPoint>& b) {
  if (a.size() != b.size()) return false;
  for (size_t i = 0; i < a.size(); ++i)
    if (a[i].step != b[i].step ||
        std::memcmp(&a[i].mean_return, &b[i].mean_return, sizeof(double)) != 0)
      return false;
  return true;
}

CheckpointExtras extras_of(const Config& cfg, const TrainSession& s) {
  CheckpointExtras e;
  e.config = cfg;
  e.act.reseed(99);
  e.session = s;
  return e;
}

struct Case {
  std::string spec;
  std::string env;
};

[[maybe_unused]] void PrintTo(const Case& c, std::ostream* os) {
  *os << c.spec << " on " << c.env;
}

std::vector<Case> cases() {
  std::vector<Case> out;
  std::vector<std::string> specs = agent_algorithms();
  for (const char* extra : {"xsq|xsq.threshold=visits", "xsq|xsq.threshold=td",
                            "xsq|xsq.threshold=knn", "xsq|xsq.threshold=exponential",
                            "xsq_sarsa|xsq.threshold=visits", "xsq_double_q|xsq.threshold=td"})
    specs.emplace_back(extra);
  for (const std::string& s : specs)
    for (const char* env : {"grid", "frozenlake_slippery"}) out.push_back({s, env});
  out.push_back({"q", "grid_slip"});
  out.push_back({"xsq", "grid_slip"});
  out.push_back({"sarsa", "grid_slip"});
  out.push_back({"double_q", "grid_slip"});
  return out;
}

std::string case_name(const testing::TestParamInfo<Case>& info) {
  std::string n = info.param.spec + "_" + info.param.env;
  for (char& ch : n)
    if (!std::isalnum(static_cast<unsigned char>(ch))) ch = '_';
  return n;
}

class Resume : public testing::TestWithParam<Case> {};

}  // namespace

// train(40k), save, load, train_resume(40k) = train(80k): Q-table, curve, and the bytes of a
// checkpoint of each afterwards (every table, stream, count and the loop's state).
TEST_P(Resume, SplitAcrossACheckpointEqualsOneRun) {
  const Case& c = GetParam();
  std::string algorithm;
  const Config cfg = config_of(c.spec, algorithm);
  const auto env = make_env(spec_of(c.env));
  const std::string desc = describe_environment(*env);
  const SimilarityFactory factory = xsq_test::test_factory();

  auto whole = make_agent(algorithm, *env, cfg, factory);
  TrainSession whole_session;
  const std::vector<EvalPoint> whole_curve =
      train(*whole, *env, options(80000), {}, {}, &whole_session);

  auto first = make_agent(algorithm, *env, cfg, factory);
  TrainSession session;
  std::vector<EvalPoint> curve = train(*first, *env, options(40000), {}, {}, &session);
  const std::string dir = scratch("resume");
  const std::string path = dir + "/agent.xsqckpt";
  save_checkpoint(path, *first, desc, extras_of(cfg, session));
  first.reset();
  LoadedCheckpoint loaded = load_checkpoint(path, *env, factory);
  ASSERT_TRUE(loaded.extras.session.has_value());
  EXPECT_EQ(loaded.agent->steps(), 40000);
  EXPECT_EQ(loaded.agent->algorithm(), algorithm);
  const std::vector<EvalPoint> rest =
      train_resume(*loaded.agent, *env, *loaded.extras.session, 40000);
  curve.insert(curve.end(), rest.begin(), rest.end());

  EXPECT_EQ(whole_curve.size(), 81u);
  EXPECT_TRUE(same_curve(curve, whole_curve)) << c.spec << " on " << c.env;
  EXPECT_TRUE(same_bits(loaded.agent->q(), whole->q())) << c.spec << " on " << c.env;
  EXPECT_EQ(loaded.agent->steps(), whole->steps());
  if (const auto* d = dynamic_cast<const DoubleQLearning*>(whole.get())) {
    const auto& e = dynamic_cast<const DoubleQLearning&>(*loaded.agent);
    EXPECT_TRUE(same_bits(d->table_a(), e.table_a()));
    EXPECT_TRUE(same_bits(d->table_b(), e.table_b()));
  }
  // The whole state, but the budget of the call that started each run (40,000 and 80,000).
  TrainSession resumed = *loaded.extras.session;
  resumed.options.steps = whole_session.options.steps;
  EXPECT_TRUE(encode_checkpoint(*loaded.agent, desc, extras_of(loaded.extras.config, resumed)) ==
              encode_checkpoint(*whole, desc, extras_of(cfg, whole_session)))
      << c.spec << " on " << c.env;
  fs::remove_all(dir);
}

INSTANTIATE_TEST_SUITE_P(EveryAlgorithm, Resume, testing::ValuesIn(cases()), case_name);

// A fickle (and rainy) taxi keeps whether its passenger's change of destination is still to come
// (docs/environments-taxi.md): a checkpoint carries it, so a run split anywhere is the one run.
TEST(Checkpoint, FickleTaxiResumesItsPassengerAcrossACheckpoint) {
  const auto env = make_env("taxi:fickle_passenger=true,fickle_probability=0.7,rainy=true");
  ASSERT_TRUE(env->stateful());
  const std::string desc = describe_environment(*env);
  auto whole = make_agent("q", *env, Config());
  const std::vector<EvalPoint> whole_curve = train(*whole, *env, options(24000));
  const std::string dir = scratch("fickle");
  int32_t pending = 0;
  for (const int64_t cut : {int64_t{4070}, int64_t{12000}, int64_t{17568}}) {
    auto first = make_agent("q", *env, Config());
    TrainSession session;
    std::vector<EvalPoint> curve = train(*first, *env, options(cut), {}, {}, &session);
    ASSERT_EQ(session.env_state.size(), 1u);
    pending += session.env_state[0] == 1.0 ? 1 : 0;
    const std::string path = dir + "/taxi.xsqckpt";
    save_checkpoint(path, *first, desc, extras_of(Config(), session));
    LoadedCheckpoint loaded = load_checkpoint(path, *env, {});
    ASSERT_TRUE(loaded.extras.session.has_value());
    EXPECT_EQ(loaded.extras.session->env_state, session.env_state);
    const auto rest = train_resume(*loaded.agent, *env, *loaded.extras.session, 24000 - cut);
    curve.insert(curve.end(), rest.begin(), rest.end());
    EXPECT_TRUE(same_curve(curve, whole_curve)) << cut;
    EXPECT_TRUE(same_bits(loaded.agent->q(), whole->q())) << cut;
  }
  // The cuts at 4,070 and 17,568 fall while a change of destination is still to come (the saved
  // flag 1), the one at 12,000 after it (0).
  EXPECT_EQ(pending, 2);
  fs::remove_all(dir);
}

// Every registered algorithm is among the cases.
TEST(Checkpoint, CasesCoverEveryAlgorithm) {
  for (const std::string& a : agent_algorithms()) {
    bool found = false;
    for (const Case& c : cases()) found = found || c.spec == a;
    EXPECT_TRUE(found) << a;
  }
  EXPECT_GE(agent_algorithms().size(), 11u);
}

// Without the session, a second train() starts a new run from the seed: not a continuation
// (why train_resume exists); train() + train_resume() in memory is one.
TEST(Checkpoint, SecondTrainCallStartsOverResumeContinues) {
  const auto env = make_env("frozenlake:slippery=true");
  auto whole = make_agent("q", *env, Config());
  const auto whole_curve = train(*whole, *env, options(80000));
  auto twice = make_agent("q", *env, Config());
  auto curve = train(*twice, *env, options(40000));
  const auto again = train(*twice, *env, options(40000));
  EXPECT_EQ(again.front().step, 0);  // evaluated at its own start, steps counted from 0
  EXPECT_FALSE(same_bits(twice->q(), whole->q()));
  auto resumed = make_agent("q", *env, Config());
  TrainSession s;
  curve = train(*resumed, *env, options(40000), {}, {}, &s);
  const auto rest = train_resume(*resumed, *env, s, 40000);
  EXPECT_EQ(rest.front().step, 41000);
  curve.insert(curve.end(), rest.begin(), rest.end());
  EXPECT_TRUE(same_curve(curve, whole_curve));
  EXPECT_TRUE(same_bits(resumed->q(), whole->q()));
  // Many small pieces are one run too.
  auto pieces = make_agent("q", *env, Config());
  TrainSession p;
  train(*pieces, *env, options(0), {}, {}, &p);
  for (int i = 0; i < 80; ++i) train_resume(*pieces, *env, p, 1000);
  EXPECT_TRUE(same_bits(pieces->q(), whole->q()));
}

// A cancellation between two steps leaves a session that resumes exactly; an error midway breaks
// it.
TEST(Checkpoint, CancelledRunResumesFailedRunDoesNot) {
  const auto env = make_env("grid:slip=0.2");
  auto whole = make_agent("sarsa", *env, Config());
  train(*whole, *env, options(30000));
  auto cut = make_agent("sarsa", *env, Config());
  TrainSession s;
  Progress stop_at;
  stop_at.every = 777;
  stop_at.fn = [](int64_t done) { return done < 7770; };
  error_of([&] { train(*cut, *env, options(30000), {}, stop_at, &s); }, ErrorCode::Cancelled);
  EXPECT_FALSE(s.broken);
  EXPECT_EQ(s.done, 7770);
  train_resume(*cut, *env, s, 30000 - 7770);
  EXPECT_TRUE(same_bits(cut->q(), whole->q()));

  s.broken = true;
  const std::string m = error_of([&] { train_resume(*cut, *env, s, 10); }, ErrorCode::State);
  EXPECT_NE(m.find("failed midway"), std::string::npos) << m;
  s.broken = false;
  error_of([&] { train_resume(*cut, *env, s, -1); }, ErrorCode::OutOfRange);
}

// ---------------------------------------------------------------------------------------------
// Refusing bad files

namespace {

// A small checkpoint: Q-learning on frozenlake 4x4 after 300 steps.
std::string small_checkpoint(Environment& env) {
  auto a = make_agent("q", env, Config());
  TrainSession s;
  train(*a, env, options(300), {}, {}, &s);
  return encode_checkpoint(*a, describe_environment(env), extras_of(Config(), s));
}

// Whether decoding `bytes` is refused with Error(Parse) naming the checkpoint.
bool refused(const std::string& bytes, const Environment& env, std::string* message = nullptr) {
  try {
    decode_checkpoint(bytes, "checkpoint 'x.ckpt'", env, xsq_test::test_factory());
  } catch (const Error& e) {
    if (message != nullptr) *message = e.what();
    return std::string(e.what()).rfind("checkpoint 'x.ckpt'", 0) == 0;
  }
  return false;
}

}  // namespace

TEST(Checkpoint, EveryTruncationAndEveryBitFlipIsRefused) {
  const auto env = make_env("frozenlake:slippery=true");
  const std::string good = small_checkpoint(*env);
  ASSERT_NO_THROW(decode_checkpoint(good, "checkpoint 'x.ckpt'", *env, xsq_test::test_factory()));
  size_t accepted = 0, tried = 0;
  for (size_t n = 0; n < good.size(); ++n, ++tried)
    if (!refused(good.substr(0, n), *env)) ++accepted;
  EXPECT_EQ(accepted, 0u);
  const size_t truncations = tried;
  tried = 0;
  for (size_t i = 0; i < good.size(); ++i)
    for (int bit = 0; bit < 8; ++bit, ++tried) {
      std::string bad = good;
      bad[i] = static_cast<char>(bad[i] ^ (1 << bit));
      if (!refused(bad, *env)) ++accepted;
    }
  EXPECT_EQ(accepted, 0u);
  // Appended bytes too.
  EXPECT_TRUE(refused(good + "x", *env));
  std::printf("checkpoint of %zu bytes: %zu truncations and %zu bit flips tried, %zu accepted\n",
              good.size(), truncations, tried, accepted);
}

TEST(Checkpoint, MessagesNameWhatIsWrong) {
  const auto env = make_env("frozenlake:slippery=true");
  const std::string good = small_checkpoint(*env);
  std::string m;
  ASSERT_TRUE(refused("", *env, &m));
  EXPECT_NE(m.find("truncated: 0 bytes"), std::string::npos) << m;
  ASSERT_TRUE(refused("xsq-experiment-part 2\n", *env, &m));
  EXPECT_NE(m.find("not an xsq agent checkpoint"), std::string::npos) << m;
  ASSERT_TRUE(refused(good.substr(0, 20), *env, &m));
  EXPECT_NE(m.find("the header has 24"), std::string::npos) << m;
  ASSERT_TRUE(refused(good.substr(0, good.size() - 1), *env, &m));
  EXPECT_NE(m.find("truncated"), std::string::npos) << m;
  std::string v3 = good;
  v3[8] = 3;
  ASSERT_TRUE(refused(v3, *env, &m));
  EXPECT_NE(m.find("format version 3 is not read by this libxsq (it reads versions 1 to 2)"),
            std::string::npos)
      << m;
  std::string flipped = good;
  flipped[good.size() / 2] = static_cast<char>(flipped[good.size() / 2] ^ 4);
  ASSERT_TRUE(refused(flipped, *env, &m));
  EXPECT_NE(m.find("checksum mismatch"), std::string::npos) << m;
}

// A body that passes the checksum but whose fields are wrong is refused field by field.
TEST(Checkpoint, BadFieldsBehindAGoodChecksumAreRefused) {
  const auto env = make_env("frozenlake:slippery=true");
  const std::string good = small_checkpoint(*env);
  const auto resealed = [](std::string b) {
    const uint64_t h = fnv1a64(b.substr(0, b.size() - 8));
    for (int i = 0; i < 8; ++i)
      b[b.size() - 8 + static_cast<size_t>(i)] = static_cast<char>(h >> (8 * i));
    return b;
  };
  EXPECT_NO_THROW(decode_checkpoint(resealed(good), "c", *env, xsq_test::test_factory()));
  // The algorithm name follows the 53-byte environment section (offset 24 + 53).
  std::string other = good;
  other[24 + 53 + 4] = 'Z';  // "q" -> "Z"
  std::string m = error_of(
      [&] { decode_checkpoint(resealed(other), "checkpoint 'c'", *env, xsq_test::test_factory()); },
      ErrorCode::UnknownName);
  EXPECT_NE(m.find("checkpoint 'c': cannot recreate its 'Z' agent: unknown algorithm 'Z'"),
            std::string::npos)
      << m;
  // A NaN in the Q-table (its last value sits before the training section's 122 bytes).
  std::string nan = good;
  for (size_t i = 0; i < 8; ++i) nan[nan.size() - 8 - 122 - 8 + i] = '\xff';
  m = error_of(
      [&] { decode_checkpoint(resealed(nan), "checkpoint 'c'", *env, xsq_test::test_factory()); },
      ErrorCode::Parse);
  EXPECT_NE(m.find("field 'Q-table': entry 63 is not finite"), std::string::npos) << m;
  // A configuration value that is not finite.
  {
    auto a = make_agent("q", *env, Config());
    CheckpointExtras e;
    e.config.set("alpha", 0.375);
    std::string b = encode_checkpoint(*a, describe_environment(*env), e);
    const double v = 0.375;
    const std::string bits(reinterpret_cast<const char*>(&v), sizeof v);
    const size_t at = b.find(bits);
    ASSERT_NE(at, std::string::npos);
    b.replace(at, 8, std::string(8, '\xff'));
    m = error_of(
        [&] { decode_checkpoint(resealed(b), "checkpoint 'c'", *env, xsq_test::test_factory()); },
        ErrorCode::Parse);
    EXPECT_NE(m.find("field 'configuration value': configuration key 'alpha' must be finite"),
              std::string::npos)
        << m;
  }
  // Every single-byte change behind a good checksum: refused or a valid agent, never a crash.
  size_t loaded = 0;
  for (size_t i = 24; i + 8 < good.size(); ++i) {
    std::string b = good;
    b[i] = static_cast<char>(b[i] + 77);
    try {
      decode_checkpoint(resealed(b), "c", *env, xsq_test::test_factory());
      ++loaded;  // e.g. a Q value or a stream word: any value is a valid agent
    } catch (const Error&) {
    }
  }
  EXPECT_GT(loaded, 0u);
}

// An episode step count must be below the step limit: a session whose running episode has
// already taken max_steps steps would have been truncated, so the file is refused at load.
TEST(Checkpoint, EpisodeStepsAtTheLimitAreRefused) {
  const auto env = make_env("frozenlake:slippery=true");
  ASSERT_GT(env->max_steps(), 0);
  auto a = make_agent("q", *env, Config());
  TrainSession s;
  train(*a, *env, options(300), {}, {}, &s);
  const auto with_steps = [&](int32_t steps) {
    TrainSession t = s;
    t.episode_steps = steps;
    return encode_checkpoint(*a, describe_environment(*env), extras_of(Config(), t));
  };
  const LoadedCheckpoint ok =
      decode_checkpoint(with_steps(env->max_steps() - 1), "c", *env, xsq_test::test_factory());
  ASSERT_TRUE(ok.extras.session.has_value());
  EXPECT_EQ(ok.extras.session->episode_steps, env->max_steps() - 1);
  std::string m;
  ASSERT_TRUE(refused(with_steps(env->max_steps()), *env, &m));
  EXPECT_NE(m.find("field 'training episode steps'"), std::string::npos) << m;
}

TEST(Checkpoint, AnotherEnvironmentIsRefusedNamingTheDifference) {
  const auto slippery = make_env("frozenlake:slippery=true");
  const std::string good = small_checkpoint(*slippery);
  const auto check = [&](const Environment& env, const std::string& needle) {
    const std::string m =
        error_of([&] { decode_checkpoint(good, "checkpoint 'c'", env, xsq_test::test_factory()); },
                 ErrorCode::InvalidArgument);
    EXPECT_NE(m.find("checkpoint 'c' was saved for another environment: " + needle),
              std::string::npos)
        << m;
  };
  check(*make_env("frozenlake:slippery=false"), "its action features differ");
  check(*make_env("grid"), "it has 16 states and 4 actions, this one 39 and 8");
  Config big;
  big.set("env.frozenlake.map", std::string("8x8"));
  check(*make_environment("frozenlake", big), "it has 16 states and 4 actions, this one 64 and 4");
  Config longer;
  longer.set("env.frozenlake.max_steps", int64_t{50});
  check(*make_environment("frozenlake", longer),
        "its episodes are truncated after 100 steps (max_steps), this one's after 50");
  // Same sizes, other features: a grid world with other state features.
  Config unit, cells;
  cells.set("env.grid.features", std::string("cells"));
  const auto g = make_environment("grid", unit);
  auto a = make_agent("q", *g, Config());
  const std::string gc = encode_checkpoint(*a, describe_environment(*g), CheckpointExtras());
  const std::string m = error_of(
      [&] {
        decode_checkpoint(gc, "checkpoint 'g'", *make_environment("grid", cells),
                          xsq_test::test_factory());
      },
      ErrorCode::InvalidArgument);
  EXPECT_NE(m.find("its state features differ"), std::string::npos) << m;
  // Same sizes and features, other dynamics: an MDP file with one transition changed.
  const std::string text = write_mdp_string(*slippery);
  std::string changed = text;
  const std::string from = "t 0 0 0.3333333333333333 0 0 0";
  ASSERT_NE(changed.find(from), std::string::npos);
  changed.replace(changed.find(from), from.size(), "t 0 0 0.3333333333333333 0 -1 0");
  auto same = std::make_unique<TabularMdp>(parse_mdp(text, "<a>"));
  auto other = std::make_unique<TabularMdp>(parse_mdp(changed, "<b>"));
  auto qa = make_agent("q", *same, Config());
  const std::string mc = encode_checkpoint(*qa, describe_environment(*same), CheckpointExtras());
  EXPECT_NO_THROW(decode_checkpoint(mc, "m", *same, {}));
  const std::string dyn = error_of([&] { decode_checkpoint(mc, "checkpoint 'm'", *other, {}); },
                                   ErrorCode::InvalidArgument);
  EXPECT_NE(dyn.find("checkpoint 'm' was saved for another environment: its dynamics differ"),
            std::string::npos)
      << dyn;
}

TEST(Checkpoint, SimilarityHandleAndNames) {
  const auto env = make_env("grid");
  Config cfg;
  cfg.set("similarity", std::string("test_inverse_distance"));
  auto a = make_agent("xsq", *env, cfg, xsq_test::test_factory());
  CheckpointExtras e;
  e.config = cfg;
  const std::string by_config = encode_checkpoint(*a, describe_environment(*env), e);
  // Resolved now to another function: refused, naming both.
  const SimilarityFactory other = [](const std::string&, const std::string&) {
    return std::make_shared<xsq_test::Gaussian>(0.1, 1.0);
  };
  std::string m =
      error_of([&] { decode_checkpoint(by_config, "c", *env, other); }, ErrorCode::InvalidArgument);
  EXPECT_NE(m.find("trained with the similarity 'test_inverse_distance'"), std::string::npos) << m;
  e.similarity_handle = "test_inverse_distance";
  const std::string by_handle = encode_checkpoint(*a, describe_environment(*env), e);
  m = error_of([&] { decode_checkpoint(by_handle, "c", *env, xsq_test::test_factory()); },
               ErrorCode::InvalidArgument);
  EXPECT_NE(m.find("created with the similarity handle 'test_inverse_distance'"), std::string::npos)
      << m;
  EXPECT_NO_THROW(decode_checkpoint(by_handle, "c", *env, xsq_test::test_factory(), true));
  // An algorithm without a similarity ignores a handle.
  auto q = make_agent("q", *env, Config());
  EXPECT_NO_THROW(
      decode_checkpoint(encode_checkpoint(*q, describe_environment(*env), e), "c", *env, {}));
}

TEST(Checkpoint, FilesAreReadBoundedAndWrittenAtomically) {
  const auto env = make_env("frozenlake:slippery=true");
  const std::string dir = scratch("files");
  std::string m = error_of([&] { load_checkpoint(dir, *env, {}); }, ErrorCode::Io);
  EXPECT_NE(m.find("cannot open checkpoint '" + dir + "': it is a directory"), std::string::npos)
      << m;
  const std::string fifo = dir + "/fifo";
  ASSERT_EQ(::mkfifo(fifo.c_str(), 0600), 0);
  m = error_of([&] { load_checkpoint(fifo, *env, {}); }, ErrorCode::Io);
  EXPECT_NE(m.find("it is a FIFO"), std::string::npos) << m;
  m = error_of([&] { load_checkpoint(dir + "/none", *env, {}); }, ErrorCode::Io);
  EXPECT_NE(m.find("No such file"), std::string::npos) << m;

  auto a = make_agent("q", *env, Config());
  const std::string desc = describe_environment(*env);
  const std::string path = dir + "/a.ckpt";
  save_checkpoint(path, *a, desc, CheckpointExtras());
  train(*a, *env, options(500));
  save_checkpoint(path, *a, desc, CheckpointExtras());  // replaces it
  EXPECT_EQ(load_checkpoint(path, *env, {}).agent->steps(), 500);
  // A stale temporary file of a dead process is removed by the next save; nothing else is left.
  const std::string stale = dir + "/.a.ckpt.tmp-999999999";
  std::ofstream(stale) << "partial";
  save_checkpoint(path, *a, desc, CheckpointExtras());
  std::vector<std::string> names;
  for (const auto& e : fs::directory_iterator(dir)) names.push_back(e.path().filename().string());
  std::sort(names.begin(), names.end());
  EXPECT_EQ(names, (std::vector<std::string>{"a.ckpt", "fifo"}));
  // A folder that does not exist: Error(Io) naming the file, nothing written.
  m = error_of([&] { save_checkpoint(dir + "/no/such/a.ckpt", *a, desc, CheckpointExtras()); },
               ErrorCode::Io);
  EXPECT_NE(m.find("cannot write checkpoint '" + dir + "/no/such/.a.ckpt.tmp-"), std::string::npos)
      << m;
  m = error_of([&] { save_checkpoint(dir, *a, desc, CheckpointExtras()); }, ErrorCode::Io);
  EXPECT_NE(m.find("cannot write checkpoint '" + dir + "': it is a directory"), std::string::npos)
      << m;
  fs::remove_all(dir);
}

// Property of the checkpoint writer and reader: random Q-tables (q, sarsa; double_q's A, B and Q)
// of extreme but finite values (+-1.7e308, the largest double, subnormals, -0.0, random bit
// patterns) are loaded back bit for bit; a table with a value that is not finite, which loading
// refuses, is refused by save (Error(Numeric) naming the field and the entry) and the file on disk
// stays the last good checkpoint. Whatever save accepts, load accepts.
TEST(Checkpoint, PropertySavedTablesLoadBackBitExactly) {
  const auto env = make_env("frozenlake:slippery=true");
  const std::string dir = scratch("property");
  const std::string path = dir + "/p.ckpt";
  const std::string desc = describe_environment(*env);
  std::mt19937_64 gen(20261223);
  const auto value = [&](bool bad) {
    static const double special[] = {1.7e308,  -1.7e308,  DBL_MAX, -DBL_MAX, DBL_MIN, -DBL_MIN,
                                     4.9e-324, -4.9e-324, 1e-310,  0.0,      -0.0,    0.25};
    return xsq::test::property_double(gen, bad, special);
  };
  const auto same_bits = [](const QTable& a, const QTable& b) {
    return a.size() == b.size() &&
           std::memcmp(a.data(), b.data(), static_cast<size_t>(a.size()) * sizeof(double)) == 0;
  };
  size_t saved = 0, refused = 0;
  for (int trial = 0; trial < 150; ++trial) {
    const std::string algorithm = std::vector<std::string>{"q", "sarsa", "double_q"}[trial % 3];
    auto a = make_agent(algorithm, *env, Config());
    auto* dq = dynamic_cast<DoubleQLearning*>(a.get());
    std::vector<QTable*> tables = {&a->q()};
    if (dq != nullptr) {
      tables.push_back(&dq->table_a());
      tables.push_back(&dq->table_b());
    }
    const bool poisoned = gen() % 4 == 0;
    bool has_bad = false;
    for (QTable* t : tables)
      for (Eigen::Index i = 0; i < t->size(); ++i) {
        const bool bad = poisoned && gen() % 16 == 0;
        has_bad = has_bad || bad;
        t->data()[i] = value(bad);
      }
    if (has_bad) {
      const std::string before = fs::exists(path) ? read_text_file(path, size_t{1} << 30, "c") : "";
      const std::string m = error_of([&] { save_checkpoint(path, *a, desc, CheckpointExtras()); },
                                     ErrorCode::Numeric);
      EXPECT_NE(m.find("cannot save a checkpoint: field '"), std::string::npos) << m;
      EXPECT_NE(m.find("is not finite"), std::string::npos) << m;
      EXPECT_EQ(fs::exists(path) ? read_text_file(path, size_t{1} << 30, "c") : "", before);
      ++refused;
      continue;
    }
    save_checkpoint(path, *a, desc, CheckpointExtras());
    const LoadedCheckpoint back = load_checkpoint(path, *env, {});
    EXPECT_TRUE(same_bits(back.agent->q(), a->q())) << algorithm << " trial " << trial;
    if (dq != nullptr) {
      auto* bq = dynamic_cast<DoubleQLearning*>(back.agent.get());
      ASSERT_NE(bq, nullptr);
      EXPECT_TRUE(same_bits(bq->table_a(), dq->table_a())) << trial;
      EXPECT_TRUE(same_bits(bq->table_b(), dq->table_b())) << trial;
    }
    ++saved;
  }
  EXPECT_GT(saved, 90u);
  EXPECT_GT(refused, 20u);
  std::printf("checkpoints: %zu saved and loaded bit for bit, %zu refused\n", saved, refused);
  std::vector<std::string> names;
  for (const auto& e : fs::directory_iterator(dir)) names.push_back(e.path().filename().string());
  EXPECT_EQ(names, std::vector<std::string>{"p.ckpt"});
  fs::remove_all(dir);
}

// I/O torture (curl's and SQLite's way): the n-th fault point of a save (an allocation, the open,
// a write, the fsync, the close, the rename, the folder's open and fsync) fails, for every n until
// the save succeeds. Each failure is a clear Error naming the file (or std::bad_alloc for the
// allocation), leaves no temporary file, and leaves the old checkpoint, except a failure after the
// rename (the folder's fsync), which leaves the new one, whole. Never a mix, never nothing.
TEST(Checkpoint, IoTortureEveryFaultPointFailsCleanly) {
  const auto env = make_env("frozenlake:slippery=true");
  const std::string dir = scratch("torture");
  const std::string path = dir + "/t.ckpt";
  const std::string desc = describe_environment(*env);
  auto a = make_agent("q", *env, Config());
  save_checkpoint(path, *a, desc, CheckpointExtras());
  const std::string old_bytes = read_text_file(path, size_t{1} << 30, "c");
  train(*a, *env, options(300));
  const std::string new_bytes = encode_checkpoint(*a, desc, CheckpointExtras());
  ASSERT_NE(old_bytes, new_bytes);
  size_t failed = 0, kept_old = 0, whole_new = 0, lost = 0;
  for (long n = 1;; ++n) {
    ASSERT_LT(n, 100) << "the save never succeeded";
    std::string m;
    testing_only::set_io_fault(n);
    try {
      save_checkpoint(path, *a, desc, CheckpointExtras());
    } catch (const Error& e) {
      m = e.what();
    } catch (const std::bad_alloc&) {
      m = "bad_alloc";
    }
    testing_only::set_io_fault(0);
    const std::string now = read_text_file(path, size_t{1} << 30, "c");
    std::vector<std::string> names;
    for (const auto& e : fs::directory_iterator(dir)) names.push_back(e.path().filename().string());
    EXPECT_EQ(names, std::vector<std::string>{"t.ckpt"}) << "fault point " << n << ": " << m;
    if (m.empty()) {
      EXPECT_EQ(now, new_bytes);
      std::printf(
          "checkpoint save: %zu fault points failed (%zu kept the old file, %zu the new "
          "one whole), results lost: %zu; point %ld passed\n",
          failed, kept_old, whole_new, lost, n);
      break;
    }
    ++failed;
    EXPECT_TRUE(m == "bad_alloc" || m.find("cannot write checkpoint '" + dir) == 0) << m;
    EXPECT_NE(m.find(m == "bad_alloc" ? "bad_alloc" : "Input/output error"), std::string::npos)
        << m;
    if (now == old_bytes) {
      ++kept_old;
    } else if (now == new_bytes && m.find("fsync of its folder") != std::string::npos) {
      ++whole_new;
      // Back to the old one for the next point.
      std::ofstream(path, std::ios::binary | std::ios::trunc) << old_bytes;
    } else {
      ++lost;
      ADD_FAILURE() << "fault point " << n
                    << ": the file is neither the old nor the new one: " << m;
    }
  }
  EXPECT_GE(failed, 7u);
  EXPECT_EQ(lost, 0u);
  fs::remove_all(dir);
}

// Saving replaces only a regular file: a FIFO, a device, a folder or a symbolic link at the path is
// refused naming its kind, and left as it was (the link's target too); nothing else is written.
TEST(Checkpoint, SavingRefusesAPathThatIsNotARegularFile) {
  const auto env = make_env("frozenlake:slippery=true");
  const std::string dir = scratch("kinds");
  auto a = make_agent("q", *env, Config());
  const std::string desc = describe_environment(*env);
  const auto save = [&](const std::string& path) {
    return error_of([&] { save_checkpoint(path, *a, desc, CheckpointExtras()); }, ErrorCode::Io);
  };
  const std::string fifo = dir + "/fifo";
  ASSERT_EQ(::mkfifo(fifo.c_str(), 0600), 0);
  std::string m = save(fifo);
  EXPECT_NE(m.find("cannot write checkpoint '" + fifo + "': it is a FIFO"), std::string::npos) << m;
  struct stat st {};
  ASSERT_EQ(::lstat(fifo.c_str(), &st), 0);
  EXPECT_TRUE(S_ISFIFO(st.st_mode));
  const std::string sub = dir + "/sub";
  fs::create_directories(sub);
  m = save(sub);
  EXPECT_NE(m.find("cannot write checkpoint '" + sub + "': it is a directory"), std::string::npos)
      << m;
  // A symbolic link, to a checkpoint and to nothing: refused, the link and its target kept.
  const std::string target = dir + "/target.ckpt";
  save_checkpoint(target, *a, desc, CheckpointExtras());
  const std::string before = read_text_file(target, size_t{1} << 30, "checkpoint");
  for (const std::string& to : {target, dir + "/dangling"}) {
    const std::string link = dir + "/link.ckpt";
    fs::remove(link);
    fs::create_symlink(to, link);
    m = save(link);
    EXPECT_NE(m.find("cannot write checkpoint '" + link +
                     "': it is a symbolic link; saving replaces the link, not its target: give "
                     "the target's path"),
              std::string::npos)
        << m;
    EXPECT_TRUE(fs::is_symlink(link));
    EXPECT_EQ(fs::read_symlink(link), to);
  }
  EXPECT_EQ(read_text_file(target, size_t{1} << 30, "checkpoint"), before);
  std::vector<std::string> names;
  for (const auto& e : fs::directory_iterator(dir)) names.push_back(e.path().filename().string());
  std::sort(names.begin(), names.end());
  EXPECT_EQ(names, (std::vector<std::string>{"fifo", "link.ckpt", "sub", "target.ckpt"}));
  fs::remove_all(dir);
}

// A file directly in the root folder: its temporary file is "/.<name>.tmp-<pid>", named so in the
// message (not "//..."). The write is made to fail by a file size limit of 0 bytes (as root too).
TEST(Checkpoint, TemporaryFileInTheRootFolderIsNamedWithOneSlash) {
  const auto env = make_env("frozenlake:slippery=true");
  auto a = make_agent("q", *env, Config());
  const std::string name = "xsq_ckpt_root_" + std::to_string(static_cast<long>(::getpid()));
  struct rlimit old {};
  ASSERT_EQ(::getrlimit(RLIMIT_FSIZE, &old), 0);
  const auto old_handler = std::signal(SIGXFSZ, SIG_IGN);
  struct rlimit none = old;
  none.rlim_cur = 0;
  ASSERT_EQ(::setrlimit(RLIMIT_FSIZE, &none), 0);
  std::string m;
  try {
    save_checkpoint("/" + name, *a, describe_environment(*env), CheckpointExtras());
  } catch (const Error& e) {
    m = e.what();
  }
  ::setrlimit(RLIMIT_FSIZE, &old);
  std::signal(SIGXFSZ, old_handler);
  EXPECT_NE(m.find("cannot write checkpoint '/." + name + ".tmp-"), std::string::npos) << m;
  EXPECT_EQ(m.find("//"), std::string::npos) << m;
  EXPECT_FALSE(fs::exists("/" + name));
  for (const auto& e : fs::directory_iterator("/"))
    EXPECT_EQ(e.path().filename().string().rfind("." + name, 0), std::string::npos) << e.path();
}

// A device is refused before anything is created beside it (/dev/null: a non-root user cannot
// make a device node, but every system has this one; as root, replacing it would break the
// system).
TEST(Checkpoint, SavingRefusesACharacterDevice) {
  const auto env = make_env("frozenlake:slippery=true");
  auto a = make_agent("q", *env, Config());
  const std::string m = error_of(
      [&] { save_checkpoint("/dev/null", *a, describe_environment(*env), CheckpointExtras()); },
      ErrorCode::Io);
  EXPECT_NE(m.find("cannot write checkpoint '/dev/null': it is a character device"),
            std::string::npos)
      << m;
  struct stat st {};
  ASSERT_EQ(::lstat("/dev/null", &st), 0);
  EXPECT_TRUE(S_ISCHR(st.st_mode));
  for (const auto& e : fs::directory_iterator("/dev"))
    EXPECT_EQ(e.path().filename().string().rfind(".null.tmp-", 0), std::string::npos) << e.path();
}
