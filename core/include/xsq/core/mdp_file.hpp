// Any finite MDP from a text file: the format "xsq-mdp 1" of docs/mdp-format.md. TabularMdp is an
// Environment with an exact FiniteModel read from such a file (or string); write_mdp writes any
// environment with a model in that format, so a built-in environment can be saved and read back.
// The environment "mdp" (key env.mdp.file) reads one by name.
#pragma once

#include <cstddef>
#include <cstdint>
#include <iosfwd>
#include <string>
#include <vector>

#include "xsq/core/environment.hpp"

namespace xsq {

// The largest text parse_mdp / read_mdp_file accept by default: 256 MiB.
inline constexpr size_t kMdpMaxBytes = size_t{256} << 20;
// The largest |reward| of an outcome: 1e12. Every return and value of an MDP it parses is then
// finite, with room to spare: an episode of max_steps <= 2^31 steps sums to at most 2.2e21, a
// discounted value is at most 1e12 / (1 - gamma), and a learner's Q-values stay within its
// targets' range. A finite reward of 1e308 would overflow to inf in a return or in an update's
// target (docs/mdp-format.md).
inline constexpr double kMdpMaxAbsReward = 1e12;

// A finite MDP given by its tables. step(s, a) samples the outcomes of (s, a) with one
// Rng::uniform() draw (inverse CDF in the listed order); reset() draws one uniform() unless the
// start distribution has a single state. A terminal state has no outcomes of its own: acting from
// it stays there with reward 0, terminated (as the built-in environments).
class TabularMdp final : public Environment, public FiniteModel {
 public:
  // outcomes[s * num_actions + a]: the outcomes of (s, a), empty for terminal states. The tables
  // must be consistent (parse_mdp checks them); Error(InvalidArgument) for mismatched sizes.
  TabularMdp(Matrix state_features, Matrix action_features, int32_t max_steps,
             std::vector<std::vector<Outcome>> outcomes, std::vector<bool> terminal,
             std::vector<StartState> start);
  int32_t num_states() const override { return static_cast<int32_t>(xs_.rows()); }
  int32_t num_actions() const override { return static_cast<int32_t>(ms_.rows()); }
  const Matrix& state_features() const override { return xs_; }
  const Matrix& action_features() const override { return ms_; }
  int32_t max_steps() const override { return max_steps_; }
  int32_t reset(Rng& rng) override;
  StepResult step(int32_t state, int32_t action, Rng& rng) override;
  const FiniteModel* model() const override { return this; }
  void outcomes(int32_t state, int32_t action, std::vector<Outcome>& out) const override;
  std::vector<StartState> start_distribution() const override { return start_; }
  bool is_terminal(int32_t state) const override;

 private:
  Matrix xs_, ms_;
  int32_t max_steps_;
  std::vector<std::vector<Outcome>> outcomes_;
  std::vector<bool> terminal_;
  std::vector<StartState> start_;
};

// Parses the text of an MDP file; `source` names it in errors ("<source>: line L: <field>: ...").
// Error(Parse) for a bad file (docs/mdp-format.md lists the checks), including a text longer than
// `max_bytes`. Builds everything before returning.
TabularMdp parse_mdp(const std::string& text, const std::string& source,
                     size_t max_bytes = kMdpMaxBytes);
// Reads and parses a file. Error(Io) naming the path when it cannot be read, Error(Parse) when it
// is larger than `max_bytes` (naming the cap) or bad.
TabularMdp read_mdp_file(const std::string& path, size_t max_bytes = kMdpMaxBytes);

// Writes `env` (which must have a model: else Error(InvalidArgument)) in the format: features,
// max_steps, terminal states, start distribution and the outcomes of every non-terminal (s, a) in
// the model's order, numbers in their shortest exact form (read back, the model is the same
// outcome by outcome). Error(Io) when the stream fails.
void write_mdp(const Environment& env, std::ostream& out);
std::string write_mdp_string(const Environment& env);

}  // namespace xsq
