// Agent checkpoints: an agent, with what it was created from and the state of its training loop,
// in one versioned binary file that recreates it exactly (docs/reference/checkpoint-format.md).
//
// File layout (every integer little-endian, doubles as their IEEE-754 bits):
//   magic    8 bytes  "\x89XSQCKPT"
//   version  u32      1, or 2 when the training section ends with an environment state (below)
//   flags    u32      0 (reserved)
//   length   u64      bytes of the body
//   body     length bytes (below)
//   checksum u64      FNV-1a 64 (hash.hpp) of every byte before it
// Body, in order:
//   environment  num_states i32, num_actions i32, max_steps i32, state_dim u32, action_dim u32,
//                FNV-1a 64 of the state features' and of the action features' bytes, has_model u8
//                and FNV-1a 64 of the exact model (every (s, a)'s outcomes, the start distribution,
//                the terminal states; 0 without a model), FNV-1a 64 of layout()
//   agent        algorithm (string), the configuration it was made from (count u32, then per key:
//                key string, type u8 (ValueType), value: i64, f64, string or u8), similarity
//                source u8 (0: the configuration, 1: a similarity handle) and name (string, empty
//                when the algorithm uses none), the C handle's act stream (4 x u64), then
//                Agent::save_state: steps i64, the Q-table (rows u32, cols u32, doubles), and
//                what the algorithm adds (double_q: tables A and B, its role stream, the last
//                role; the xsq propagation: the td averages, the visit counts)
//   training     present u8; then the loop's TrainSession: train.steps i64, train.eval_every i64,
//                train.eval_episodes i32, train.eval_at_start u8, train.seed u64, the exploration
//                and dynamics streams (4 x u64 each), steps done i64, evaluations u64, episode
//                state i32 and steps i32, next action i32; version 2 only: the continuous state
//                of a stateful environment's episode (Environment::save_state: count u32, 1 to
//                64, then the doubles), which must load into the environment given
//                (load_state: the count, finite values, the saved state id)
// Strings are a u32 length and the bytes. Reading checks everything: the magic, the version, the
// length against the file's size, the checksum, then every field (ranges, finite values, the
// environment against the one given); the first fault is an error naming the file and the field.
#pragma once

#include <array>
#include <cstddef>
#include <cstdint>
#include <memory>
#include <optional>
#include <string>

#include "xsq/core/agent.hpp"
#include "xsq/core/config.hpp"
#include "xsq/core/environment.hpp"
#include "xsq/core/rng.hpp"
#include "xsq/core/similarity.hpp"
#include "xsq/core/training.hpp"

namespace xsq {

// The newest format version read and written (a checkpoint without a stateful environment's state
// is written as version 1, which every libxsq reads).
inline constexpr uint32_t kCheckpointVersion = 2;
inline constexpr char kCheckpointMagic[8] = {'\x89', 'X', 'S', 'Q', 'C', 'K', 'P', 'T'};
// The largest checkpoint written or read: 1 GiB.
inline constexpr size_t kCheckpointMaxBytes = size_t{1} << 30;

// Appends the fields of a checkpoint body.
class StateWriter {
 public:
  void u8(uint8_t v) { bytes_.push_back(static_cast<char>(v)); }
  void u32(uint32_t v);
  void u64(uint64_t v);
  void i32(int32_t v) { u32(static_cast<uint32_t>(v)); }
  void i64(int64_t v) { u64(static_cast<uint64_t>(v)); }
  void f64(double v);
  void str(const std::string& s);
  void doubles(const double* v, size_t n);
  // f64 of a value the reader requires finite (StateReader::finite): a value that is not finite is
  // Error(Numeric) "cannot save a checkpoint: field '<field>': ... is not finite", so that what is
  // written is always read back.
  void finite(double v, const char* field);
  void finite_doubles(const double* v, size_t n, const char* field);
  void rng(const Rng& r);
  // rows u32, cols u32, the values row-major; every value finite (as StateReader::table requires),
  // else Error(Numeric) naming the field, the entry, its row and column.
  void table(const Matrix& m, const char* field);
  const std::string& bytes() const { return bytes_; }
  std::string& bytes() { return bytes_; }

 private:
  std::string bytes_;
};

// Reads the fields of a checkpoint body; every fault is Error(Parse) "<where>: field '<field>':
// <why>".
class StateReader {
 public:
  StateReader(const char* data, size_t size, std::string where)
      : p_(data), end_(data + size), where_(std::move(where)) {}
  uint8_t u8(const char* field);
  uint32_t u32(const char* field);
  uint64_t u64(const char* field);
  int32_t i32(const char* field) { return static_cast<int32_t>(u32(field)); }
  int64_t i64(const char* field) { return static_cast<int64_t>(u64(field)); }
  double f64(const char* field);
  // A finite double.
  double finite(const char* field);
  // 0 or 1.
  bool flag(const char* field);
  // An integer in [lo, hi] (an i64 field, an i32 field).
  int64_t i64_in(const char* field, int64_t lo, int64_t hi) {
    return in_range(field, i64(field), lo, hi);
  }
  int64_t i32_in(const char* field, int64_t lo, int64_t hi) {
    return in_range(field, i32(field), lo, hi);
  }
  std::string str(const char* field, size_t max_bytes);
  void rng(Rng& r, const char* field);
  // A table of exactly the rows and columns of `m`, finite values, into `m`.
  void table(Matrix& m, const char* field);
  size_t remaining() const { return static_cast<size_t>(end_ - p_); }
  const std::string& where() const { return where_; }
  [[noreturn]] void bad(const std::string& field, const std::string& why) const;

 private:
  const char* take(size_t n, const char* field);
  int64_t in_range(const char* field, int64_t v, int64_t lo, int64_t hi) const;
  const char* p_;
  const char* end_;
  std::string where_;
};

// What a checkpoint holds besides the agent's own state.
struct CheckpointExtras {
  Config config;  // what the agent was made from (make_agent)
  // The name of the similarity handle the agent was created with (the C ABI's
  // xsq_agent_create_with_similarity), empty when the configuration named it.
  std::string similarity_handle;
  Rng act{0};  // the C handle's stream (xsq_agent_act)
  std::optional<TrainSession> session;
};

// The environment section of a checkpoint for `env` (its sizes, max_steps and the FNV-1a 64 of its
// features, exact model and layout), and the check of an environment against such a description:
// Error(InvalidArgument) "<lead>: <the first difference>; <hint>".
std::string describe_environment(const Environment& env);
void check_environment(const std::string& description, const Environment& env,
                       const std::string& lead, const std::string& hint);

// The bytes of a checkpoint of `agent`, made by make_agent(agent.algorithm(), env,
// extras.config, ...) for the environment of `env_description` (describe_environment). A broken
// session is left out (the checkpoint then has no training to resume). Error(OutOfRange) when it
// would exceed kCheckpointMaxBytes.
std::string encode_checkpoint(const Agent& agent, const std::string& env_description,
                              const CheckpointExtras& extras);
// encode_checkpoint, written crash-safely to `path` (write_file_atomic: Error(Io) naming the path
// and the reason).
void save_checkpoint(const std::string& path, const Agent& agent,
                     const std::string& env_description, const CheckpointExtras& extras);

struct LoadedCheckpoint {
  std::unique_ptr<Agent> agent;
  CheckpointExtras extras;
};

// Recreates the agent of checkpoint `bytes` (`name` names it in messages, e.g. "checkpoint 'p'")
// for `env`, resolving its similarity through `similarities`. `given_similarity`: the caller gives
// the similarity instance (every name resolves to it): its name must be the checkpoint's; without
// it, a checkpoint of an agent created with a similarity handle is refused (InvalidArgument). A
// corrupted, truncated or foreign file is Error(Parse), an environment that is not the
// checkpoint's Error(InvalidArgument) naming what differs; errors of recreating the agent keep
// their code, prefixed with `name`.
LoadedCheckpoint decode_checkpoint(const std::string& bytes, const std::string& name,
                                   const Environment& env, const SimilarityFactory& similarities,
                                   bool given_similarity = false);
// decode_checkpoint of the file `path` (read_text_file: a regular file of at most
// kCheckpointMaxBytes, else Error(Io)/Error(Parse) naming it).
LoadedCheckpoint load_checkpoint(const std::string& path, const Environment& env,
                                 const SimilarityFactory& similarities,
                                 bool given_similarity = false);

}  // namespace xsq
