// Agents (SPEC.md section 2). Every agent owns a Q-table and an epsilon schedule; act() draws from
// the caller's Rng, update() applies one learning step.
#pragma once

#include <cstdint>
#include <memory>
#include <string>
#include <vector>

#include "xsq/core/config.hpp"
#include "xsq/core/environment.hpp"
#include "xsq/core/qtable.hpp"
#include "xsq/core/similarity.hpp"

namespace xsq {

struct Transition {
  int32_t state;
  int32_t action;
  double reward;
  int32_t next_state;
  bool terminated;  // a truncation is not a termination: it bootstraps
};

// epsilon(t) for t learning steps taken.
struct EpsilonSchedule {
  enum class Kind { Constant, Linear } kind = Kind::Linear;
  double start = 1.0;
  double end = 0.25;
  int64_t steps = 50000;
  double at(int64_t t) const;
};

// Index of a maximal entry of q[0..n), ties broken uniformly at random (one rng draw when there is
// more than one maximal entry, none otherwise).
int32_t argmax_random_tie(const double* q, int32_t n, Rng& rng);
// Epsilon-greedy: one uniform draw; below epsilon a uniform random action, else argmax_random_tie.
// epsilon == 0 takes no exploration draw.
int32_t epsilon_greedy(const double* q, int32_t n, double epsilon, Rng& rng);

class Agent {
 public:
  Agent(int32_t num_states, int32_t num_actions, double alpha, double gamma,
        EpsilonSchedule epsilon);
  virtual ~Agent() = default;
  virtual std::string algorithm() const = 0;

  // Validates the transition (ids in range, finite reward: Error(OutOfRange/InvalidArgument)),
  // applies the algorithm's update and counts one learning step.
  void update(const Transition& t);

  // Epsilon-greedy at the current schedule value.
  int32_t act(int32_t state, Rng& rng) const;
  int32_t act_greedy(int32_t state, Rng& rng) const;
  double epsilon() const { return epsilon_.at(steps_); }
  int64_t steps() const { return steps_; }

  QTable& q() { return q_; }
  const QTable& q() const { return q_; }
  int32_t num_states() const { return static_cast<int32_t>(q_.rows()); }
  int32_t num_actions() const { return static_cast<int32_t>(q_.cols()); }
  double alpha() const { return alpha_; }
  double gamma() const { return gamma_; }

  // y = r (terminated) or r + gamma max_b Q(s', b), from the table before this step.
  double target(const Transition& t) const;

 protected:
  virtual void apply(const Transition& t) = 0;
  QTable q_;
  double alpha_;
  double gamma_;
  EpsilonSchedule epsilon_;
  int64_t steps_ = 0;
};

// Watkins' Q-learning: Q(s,a) += alpha (y - Q(s,a)).
class QLearning final : public Agent {
 public:
  using Agent::Agent;
  std::string algorithm() const override { return "q"; }

 protected:
  void apply(const Transition& t) override;
};

// The names make_agent() knows, in documentation order.
const std::vector<std::string>& agent_algorithms();

// Reads alpha, gamma and the epsilon keys of `cfg`, validating ranges (Error naming the key).
EpsilonSchedule epsilon_from_config(const Config& cfg);

// Creates an agent by algorithm name ("q", ...) for `env` from `cfg`. Throws Error(UnknownName)
// naming the algorithm, or Error naming a bad key. `similarities` resolves the `similarity` key for
// the algorithms that need one; it may be empty for those that do not.
std::unique_ptr<Agent> make_agent(const std::string& algorithm, const Environment& env,
                                  const Config& cfg, const SimilarityFactory& similarities = {});

}  // namespace xsq
