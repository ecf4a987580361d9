// Agent checkpoints (checkpoint.hpp): the binary format, its checks and the crash-safe write.
#include "xsq/core/checkpoint.hpp"

#include <cmath>
#include <cstdio>
#include <cstring>
#include <limits>
#include <string>
#include <utility>
#include <vector>

#include "xsq/core/error.hpp"
#include "xsq/core/hash.hpp"
#include "xsq/core/text_file.hpp"

namespace xsq {

// ---------------------------------------------------------------------------------------------
// Fields

void StateWriter::u32(uint32_t v) {
  for (int i = 0; i < 4; ++i) bytes_.push_back(static_cast<char>((v >> (8 * i)) & 0xffu));
}

void StateWriter::u64(uint64_t v) {
  for (int i = 0; i < 8; ++i) bytes_.push_back(static_cast<char>((v >> (8 * i)) & 0xffu));
}

void StateWriter::f64(double v) {
  uint64_t bits = 0;
  std::memcpy(&bits, &v, sizeof bits);
  u64(bits);
}

void StateWriter::str(const std::string& s) {
  u32(static_cast<uint32_t>(s.size()));
  bytes_ += s;
}

void StateWriter::doubles(const double* v, size_t n) {
  for (size_t i = 0; i < n; ++i) f64(v[i]);
}

void StateWriter::rng(const Rng& r) {
  for (const uint64_t w : r.state()) u64(w);
}

namespace {

[[noreturn]] void not_finite(const char* field, const std::string& what, double v) {
  fail(ErrorCode::Numeric, std::string("cannot save a checkpoint: field '") + field + "': " + what +
                               " is not finite (" +
                               (std::isnan(v) ? "nan"
                                : v > 0       ? "inf"
                                              : "-inf") +
                               "); a checkpoint holds finite values only, as loading requires");
}

}  // namespace

void StateWriter::finite(double v, const char* field) {
  if (!std::isfinite(v)) not_finite(field, "the value", v);
  f64(v);
}

void StateWriter::finite_doubles(const double* v, size_t n, const char* field) {
  for (size_t i = 0; i < n; ++i)
    if (!std::isfinite(v[i])) not_finite(field, "entry " + std::to_string(i), v[i]);
  doubles(v, n);
}

void StateWriter::table(const Matrix& m, const char* field) {
  const double* v = m.data();
  for (Eigen::Index i = 0; i < m.size(); ++i)
    if (!std::isfinite(v[i]))
      not_finite(field,
                 "entry " + std::to_string(i) + " (row " + std::to_string(i / m.cols()) +
                     ", column " + std::to_string(i % m.cols()) + ")",
                 v[i]);
  u32(static_cast<uint32_t>(m.rows()));
  u32(static_cast<uint32_t>(m.cols()));
  doubles(m.data(), static_cast<size_t>(m.size()));
}

void StateReader::bad(const std::string& field, const std::string& why) const {
  fail(ErrorCode::Parse, where_ + ": field '" + field + "': " + why);
}

const char* StateReader::take(size_t n, const char* field) {
  if (remaining() < n)
    bad(field, "the body ends after " + std::to_string(remaining()) + " more bytes, " +
                   std::to_string(n) + " are needed");
  const char* p = p_;
  p_ += n;
  return p;
}

uint8_t StateReader::u8(const char* field) {
  return static_cast<uint8_t>(*take(1, field));
}

uint32_t StateReader::u32(const char* field) {
  const auto* p = reinterpret_cast<const unsigned char*>(take(4, field));
  uint32_t v = 0;
  for (int i = 3; i >= 0; --i) v = (v << 8) | p[i];
  return v;
}

uint64_t StateReader::u64(const char* field) {
  const auto* p = reinterpret_cast<const unsigned char*>(take(8, field));
  uint64_t v = 0;
  for (int i = 7; i >= 0; --i) v = (v << 8) | p[i];
  return v;
}

double StateReader::f64(const char* field) {
  const uint64_t bits = u64(field);
  double v = 0.0;
  std::memcpy(&v, &bits, sizeof v);
  return v;
}

double StateReader::finite(const char* field) {
  const double v = f64(field);
  if (!std::isfinite(v)) bad(field, "not a finite number");
  return v;
}

bool StateReader::flag(const char* field) {
  const uint8_t v = u8(field);
  if (v > 1) bad(field, "is " + std::to_string(v) + ", not 0 or 1");
  return v == 1;
}

int64_t StateReader::in_range(const char* field, int64_t v, int64_t lo, int64_t hi) const {
  if (v < lo || v > hi)
    bad(field,
        std::to_string(v) + " is outside [" + std::to_string(lo) + ", " + std::to_string(hi) + "]");
  return v;
}

std::string StateReader::str(const char* field, size_t max_bytes) {
  const uint32_t n = u32(field);
  if (n > max_bytes)
    bad(field,
        "a string of " + std::to_string(n) + " bytes, more than " + std::to_string(max_bytes));
  const char* p = take(n, field);
  return std::string(p, n);
}

void StateReader::rng(Rng& r, const char* field) {
  std::array<uint64_t, 4> s{};
  for (uint64_t& w : s) w = u64(field);
  if ((s[0] | s[1] | s[2] | s[3]) == 0) bad(field, "a random stream's state is all zero");
  r.set_state(s);
}

void StateReader::table(Matrix& m, const char* field) {
  const uint32_t rows = u32(field);
  const uint32_t cols = u32(field);
  if (rows != static_cast<uint64_t>(m.rows()) || cols != static_cast<uint64_t>(m.cols()))
    bad(field, "a " + std::to_string(rows) + " x " + std::to_string(cols) +
                   " table where the agent's is " + std::to_string(m.rows()) + " x " +
                   std::to_string(m.cols()));
  const size_t n = static_cast<size_t>(m.size());
  if (remaining() / 8 < n)
    bad(field, std::to_string(n) + " values, but the body ends after " +
                   std::to_string(remaining()) + " more bytes");
  double* out = m.data();
  for (size_t i = 0; i < n; ++i) {
    out[i] = f64(field);
    if (!std::isfinite(out[i])) bad(field, "entry " + std::to_string(i) + " is not finite");
  }
}

// ---------------------------------------------------------------------------------------------
// The environment's description

namespace {

constexpr size_t kHeaderBytes = 8 + 4 + 4 + 8;
constexpr size_t kTrailerBytes = 8;
constexpr size_t kMaxStringBytes = size_t{1} << 20;
constexpr uint32_t kMaxConfigKeys = 4096;
constexpr uint32_t kMaxEnvStateValues = 64;

struct EnvDescription {
  int32_t num_states = 0, num_actions = 0, max_steps = 0;
  uint32_t state_dim = 0, action_dim = 0;
  uint64_t state_features = 0, action_features = 0;
  bool has_model = false;
  uint64_t model = 0;
  uint64_t layout = 0;
};

uint64_t hash_matrix(const Matrix& m) {
  Fnv1a64 h;
  h.update(reinterpret_cast<const char*>(m.data()), static_cast<size_t>(m.size()) * sizeof(double));
  return h.value();
}

template <typename T>
void feed(Fnv1a64& h, const T& v) {
  h.update(reinterpret_cast<const char*>(&v), sizeof v);
}

EnvDescription describe(const Environment& env) {
  EnvDescription d;
  d.num_states = env.num_states();
  d.num_actions = env.num_actions();
  d.max_steps = env.max_steps();
  d.state_dim = static_cast<uint32_t>(env.state_features().cols());
  d.action_dim = static_cast<uint32_t>(env.action_features().cols());
  d.state_features = hash_matrix(env.state_features());
  d.action_features = hash_matrix(env.action_features());
  if (const FiniteModel* m = env.model()) {
    d.has_model = true;
    Fnv1a64 h;
    std::vector<Outcome> out;
    for (int32_t s = 0; s < d.num_states; ++s) {
      const uint8_t terminal = m->is_terminal(s) ? 1 : 0;
      feed(h, terminal);
      for (int32_t a = 0; a < d.num_actions; ++a) {
        m->outcomes(s, a, out);
        feed(h, static_cast<uint64_t>(out.size()));
        for (const Outcome& o : out) {
          feed(h, o.probability);
          feed(h, o.next_state);
          feed(h, o.reward);
          feed(h, static_cast<uint8_t>(o.terminated ? 1 : 0));
        }
      }
    }
    for (const StartState& s : m->start_distribution()) {
      feed(h, s.state);
      feed(h, s.probability);
    }
    d.model = h.value();
  }
  Fnv1a64 h;
  for (const std::string& row : env.layout()) {
    h.update(row.data(), row.size());
    h.update("\n", 1);
  }
  d.layout = h.value();
  return d;
}

void write_env(StateWriter& w, const EnvDescription& d) {
  w.i32(d.num_states);
  w.i32(d.num_actions);
  w.i32(d.max_steps);
  w.u32(d.state_dim);
  w.u32(d.action_dim);
  w.u64(d.state_features);
  w.u64(d.action_features);
  w.u8(d.has_model ? 1 : 0);
  w.u64(d.model);
  w.u64(d.layout);
}

// Reads the checkpoint's environment and refuses `env` unless it is the same, naming the first
// difference after `lead` and ending with `hint`.
void check_env(StateReader& r, const Environment& env, const std::string& lead,
               const std::string& hint) {
  EnvDescription saved;
  saved.num_states = r.i32("environment states");
  saved.num_actions = r.i32("environment actions");
  saved.max_steps = r.i32("environment max_steps");
  saved.state_dim = r.u32("environment state feature dimension");
  saved.action_dim = r.u32("environment action feature dimension");
  saved.state_features = r.u64("environment state features");
  saved.action_features = r.u64("environment action features");
  saved.has_model = r.flag("environment model");
  saved.model = r.u64("environment model");
  saved.layout = r.u64("environment layout");
  const EnvDescription now = describe(env);
  const auto differ = [&](const std::string& what) {
    fail(ErrorCode::InvalidArgument, lead + ": " + what + "; " + hint);
  };
  const auto count = [](int64_t v) { return std::to_string(v); };
  if (saved.num_states != now.num_states || saved.num_actions != now.num_actions)
    differ("it has " + count(saved.num_states) + " states and " + count(saved.num_actions) +
           " actions, this one " + count(now.num_states) + " and " + count(now.num_actions));
  if (saved.max_steps != now.max_steps)
    differ("its episodes are truncated after " + count(saved.max_steps) +
           " steps (max_steps), this one's after " + count(now.max_steps));
  if (saved.state_dim != now.state_dim || saved.state_features != now.state_features)
    differ("its state features differ (" + count(saved.state_dim) + " per state there, " +
           count(now.state_dim) + " here" +
           (saved.state_dim == now.state_dim ? ", other values" : "") + ")");
  if (saved.action_dim != now.action_dim || saved.action_features != now.action_features)
    differ("its action features differ (" + count(saved.action_dim) + " per action there, " +
           count(now.action_dim) + " here" +
           (saved.action_dim == now.action_dim ? ", other values" : "") + ")");
  if (saved.has_model != now.has_model)
    differ(saved.has_model ? "it has an exact model, this one has none (a callback environment?)"
                           : "it has no exact model, this one has one");
  if (saved.model != now.model)
    differ(
        "its dynamics differ (the exact model's outcomes, rewards or start states: another "
        "env.slip, map or MDP?)");
  if (saved.layout != now.layout) differ("its layout differs (another map?)");
}

// ---------------------------------------------------------------------------------------------
// The configuration

void write_config(StateWriter& w, const Config& cfg) {
  const auto& values = cfg.explicit_values();
  w.u32(static_cast<uint32_t>(values.size()));
  for (const auto& [key, value] : values) {
    w.str(key);
    w.u8(static_cast<uint8_t>(value.index()));
    switch (value.index()) {
      case 0:
        w.i64(std::get<int64_t>(value));
        break;
      case 1:
        w.f64(std::get<double>(value));
        break;
      case 2:
        w.str(std::get<std::string>(value));
        break;
      default:
        w.u8(std::get<bool>(value) ? 1 : 0);
        break;
    }
  }
}

Config read_config(StateReader& r) {
  Config cfg;
  const uint32_t n = r.u32("configuration size");
  if (n > kMaxConfigKeys)
    r.bad("configuration size",
          std::to_string(n) + " keys, more than " + std::to_string(kMaxConfigKeys));
  std::string previous;
  for (uint32_t i = 0; i < n; ++i) {
    const std::string key = r.str("configuration key", kMaxStringBytes);
    if (i > 0 && !(previous < key))
      r.bad("configuration key", "'" + key + "' is out of order or repeated");
    previous = key;
    Value v;
    const uint8_t type = r.u8("configuration value type");
    switch (type) {
      case 0:
        v = r.i64("configuration value");
        break;
      case 1:
        v = r.f64("configuration value");
        break;
      case 2:
        v = r.str("configuration value", kMaxStringBytes);
        break;
      case 3:
        v = r.flag("configuration value");
        break;
      default:
        r.bad("configuration value type",
              "type " + std::to_string(type) + " of key '" + key + "' is not one of 0-3");
    }
    if (v.index() != static_cast<size_t>(type))
      r.bad("configuration value type", "internal: wrong value type");
    const KeySpec* spec = find_key(key);
    if (spec == nullptr) r.bad("configuration key", "'" + key + "' is not a key of this libxsq");
    if (static_cast<uint8_t>(spec->type) != type)
      r.bad("configuration value type", "key '" + key + "' holds a " +
                                            value_type_name(static_cast<ValueType>(type)) +
                                            " where it is a " + value_type_name(spec->type));
    try {
      cfg.set(key, v);  // a value that is not finite, say
    } catch (const Error& e) {
      r.bad("configuration value", e.what());
    }
  }
  return cfg;
}

// ---------------------------------------------------------------------------------------------
// The training loop

void write_session(StateWriter& w, const std::optional<TrainSession>& session) {
  if (!session || session->broken) {
    w.u8(0);
    return;
  }
  const TrainSession& s = *session;
  w.u8(1);
  w.i64(s.options.steps);
  w.i64(s.options.eval_every);
  w.i32(s.options.eval_episodes);
  w.u8(s.options.eval_at_start ? 1 : 0);
  w.u64(s.options.seed);
  w.rng(s.explore);
  w.rng(s.dynamics);
  w.i64(s.done);
  w.u64(s.evaluations);
  w.i32(s.state);
  w.i32(s.episode_steps);
  w.i32(s.next_action);
  // Version 2 only: a stateful environment's continuous state (a version-1 file has none).
  if (!s.env_state.empty()) {
    w.u32(static_cast<uint32_t>(s.env_state.size()));
    w.finite_doubles(s.env_state.data(), s.env_state.size(), "training environment state");
  }
}

// The format version of a checkpoint of `session`: 2 when it carries a stateful environment's
// continuous state, else 1 (the files of every stateless environment stay version 1).
uint32_t version_for(const std::optional<TrainSession>& session) {
  return session && !session->broken && !session->env_state.empty() ? 2 : 1;
}

std::optional<TrainSession> read_session(StateReader& r, const Environment& env, uint32_t version) {
  if (!r.flag("training present")) return std::nullopt;
  constexpr int64_t kMax = std::numeric_limits<int64_t>::max();
  TrainSession s;
  s.options.steps = r.i64_in("train.steps", 0, kMax);
  s.options.eval_every = r.i64_in("train.eval_every", 0, kMax);
  s.options.eval_episodes = static_cast<int32_t>(r.i32_in("train.eval_episodes", 1, 1000000));
  s.options.eval_at_start = r.flag("train.eval_at_start");
  s.options.seed = r.u64("train.seed");
  r.rng(s.explore, "training exploration stream");
  r.rng(s.dynamics, "training dynamics stream");
  s.done = r.i64_in("training steps done", 0, kMax);
  s.evaluations = r.u64("training evaluations");
  s.state = static_cast<int32_t>(r.i32_in("training episode state", 0, env.num_states() - 1));
  const int64_t last =
      env.max_steps() > 0 ? env.max_steps() - 1 : std::numeric_limits<int32_t>::max();
  s.episode_steps = static_cast<int32_t>(r.i32_in("training episode steps", 0, last));
  s.next_action = static_cast<int32_t>(r.i32_in("training next action", -1, env.num_actions() - 1));
  if (version >= 2) {
    const uint32_t n = r.u32("training environment state");
    if (n == 0 || n > kMaxEnvStateValues)
      r.bad("training environment state",
            std::to_string(n) + " values, not in [1, " + std::to_string(kMaxEnvStateValues) + "]");
    s.env_state.resize(n);
    for (double& v : s.env_state) v = r.finite("training environment state");
  }
  // The episode's continuous state must be one this environment can resume (a stateful one needs
  // it, with its count and in the saved state id; a stateless one has none).
  try {
    if (env.stateful())
      env.clone()->load_state(s.state, s.env_state);
    else if (!s.env_state.empty())
      fail(ErrorCode::InvalidArgument, std::to_string(s.env_state.size()) +
                                           " values for an environment that keeps no episode "
                                           "state");
  } catch (const Error& e) {
    r.bad("training environment state", e.what());
  }
  return s;
}

uint64_t get_u64(const std::string& in, size_t at) {
  uint64_t v = 0;
  for (int i = 7; i >= 0; --i)
    v = (v << 8) | static_cast<unsigned char>(in[at + static_cast<size_t>(i)]);
  return v;
}

std::string hex64(uint64_t v) {
  char buf[24];
  std::snprintf(buf, sizeof buf, "%016llx", static_cast<unsigned long long>(v));
  return buf;
}

}  // namespace

// ---------------------------------------------------------------------------------------------
// Encoding and decoding

std::string describe_environment(const Environment& env) {
  StateWriter w;
  write_env(w, describe(env));
  return w.bytes();
}

void check_environment(const std::string& description, const Environment& env,
                       const std::string& lead, const std::string& hint) {
  StateReader r(description.data(), description.size(), "environment description");
  check_env(r, env, lead, hint);
}

std::string encode_checkpoint(const Agent& agent, const std::string& env_description,
                              const CheckpointExtras& extras) {
  StateWriter w;
  w.bytes().append(kCheckpointMagic, sizeof kCheckpointMagic);
  w.u32(version_for(extras.session));
  w.u32(0);
  w.u64(0);  // the body's length, below
  w.bytes() += env_description;
  w.str(agent.algorithm());
  write_config(w, extras.config);
  const Similarity* f = agent.similarity_used();
  // A handle given to an algorithm that uses no similarity is not needed to load it.
  w.u8(!extras.similarity_handle.empty() && f != nullptr ? 1 : 0);
  w.str(f != nullptr ? f->name() : std::string());
  w.rng(extras.act);
  agent.save_state(w);
  write_session(w, extras.session);
  std::string& out = w.bytes();
  const uint64_t body = out.size() - kHeaderBytes;
  for (int i = 0; i < 8; ++i)
    out[16 + static_cast<size_t>(i)] = static_cast<char>((body >> (8 * i)) & 0xffu);
  w.u64(fnv1a64(out));
  if (out.size() > kCheckpointMaxBytes)
    fail(ErrorCode::OutOfRange, "the checkpoint would take " + std::to_string(out.size()) +
                                    " bytes, more than its cap of " +
                                    byte_size_text(kCheckpointMaxBytes));
  return out;
}

void save_checkpoint(const std::string& path, const Agent& agent,
                     const std::string& env_description, const CheckpointExtras& extras) {
  write_file_atomic(path, encode_checkpoint(agent, env_description, extras), "checkpoint");
}

LoadedCheckpoint decode_checkpoint(const std::string& bytes, const std::string& name,
                                   const Environment& env, const SimilarityFactory& similarities,
                                   bool given_similarity) {
  const auto refuse = [&](const std::string& why) { fail(ErrorCode::Parse, name + ": " + why); };
  const std::string magic(kCheckpointMagic, sizeof kCheckpointMagic);
  if (bytes.compare(0, magic.size(), magic) != 0)
    refuse(bytes.size() < magic.size() && magic.compare(0, bytes.size(), bytes) == 0
               ? "truncated: " + std::to_string(bytes.size()) + " bytes, not even the magic"
               : "not an xsq agent checkpoint (its first bytes are not the magic \\x89XSQCKPT)");
  if (bytes.size() < kHeaderBytes)
    refuse("truncated: " + std::to_string(bytes.size()) + " bytes, the header has " +
           std::to_string(kHeaderBytes));
  StateReader header(bytes.data() + magic.size(), kHeaderBytes - magic.size(), name);
  const uint32_t version = header.u32("version");
  if (version < 1 || version > kCheckpointVersion)
    refuse("checkpoint format version " + std::to_string(version) +
           " is not read by this libxsq (it reads versions 1 to " +
           std::to_string(kCheckpointVersion) + ")");
  const uint32_t flags = header.u32("flags");
  if (flags != 0) refuse("unknown flags " + std::to_string(flags) + " (this libxsq writes 0)");
  const uint64_t body = header.u64("length");
  const uint64_t have = bytes.size() - kHeaderBytes;
  if (have < kTrailerBytes || body > have - kTrailerBytes)
    refuse("truncated: the header announces a body of " + std::to_string(body) +
           " bytes and a checksum, the file has " + std::to_string(have) +
           " bytes after the header");
  if (body < have - kTrailerBytes)
    refuse(std::to_string(have - kTrailerBytes - body) +
           " bytes after the checksum (the file was appended to, or its length field is "
           "corrupted)");
  const size_t covered = kHeaderBytes + static_cast<size_t>(body);
  const uint64_t stored = get_u64(bytes, covered);
  Fnv1a64 h;
  h.update(bytes.data(), covered);
  if (h.value() != stored)
    refuse("checksum mismatch (stored " + hex64(stored) + ", computed " + hex64(h.value()) +
           "): the file is corrupted");

  StateReader r(bytes.data() + kHeaderBytes, static_cast<size_t>(body), name);
  check_env(r, env, name + " was saved for another environment",
            "load it with the environment it was trained on");
  const std::string algorithm = r.str("algorithm", 256);
  Config cfg = read_config(r);
  const bool by_handle = r.flag("similarity source");
  const std::string similarity = r.str("similarity name", kMaxStringBytes);
  Rng act;
  r.rng(act, "act stream");
  if (by_handle && !given_similarity)
    fail(ErrorCode::InvalidArgument,
         name + " holds an agent created with the similarity handle '" + similarity +
             "': give that similarity to load it (xsq_agent_load_with_similarity; Python: "
             "Agent.load(path, env, similarity=...))");

  LoadedCheckpoint out;
  try {
    out.agent = make_agent(algorithm, env, cfg, similarities);
  } catch (const Error& e) {
    fail(e.code(), name + ": cannot recreate its '" + algorithm + "' agent: " + e.what());
  }
  const Similarity* f = out.agent->similarity_used();
  const std::string now = f != nullptr ? f->name() : std::string();
  if (now != similarity)
    fail(ErrorCode::InvalidArgument, name + ": the agent was trained with the similarity '" +
                                         similarity + "', the one given or resolved now is '" +
                                         now + "'");
  out.agent->load_state(r);
  out.extras.session = read_session(r, env, version);
  if (r.remaining() != 0)
    r.bad("end", std::to_string(r.remaining()) + " bytes left after the last field");
  out.extras.config = std::move(cfg);
  out.extras.similarity_handle = by_handle ? similarity : std::string();
  out.extras.act = act;
  return out;
}

LoadedCheckpoint load_checkpoint(const std::string& path, const Environment& env,
                                 const SimilarityFactory& similarities, bool given_similarity) {
  const std::string bytes = read_text_file(path, kCheckpointMaxBytes, "checkpoint");
  return decode_checkpoint(bytes, "checkpoint '" + path + "'", env, similarities, given_similarity);
}

}  // namespace xsq
