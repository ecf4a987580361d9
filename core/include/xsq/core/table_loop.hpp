// train()'s loop over the model of a deterministic environment (Environment::deterministic): the
// model as tables, and the loop that an algorithm's registration may fuse with its update
// (AlgorithmSpec::train_tables), so that its steps run without a virtual call or the checks of
// Agent::update. An algorithm without a hook takes the same loop with Agent::apply as its update;
// both give the same table, curve and random draws bit for bit.
#pragma once

#include <cstddef>
#include <cstdint>
#include <typeinfo>
#include <vector>

#include "xsq/core/agent.hpp"
#include "xsq/core/training.hpp"

namespace xsq {

// A deterministic environment's model as tables, by pair id s|A| + a: the next state, the reward
// (finite), whether the step terminates and whether it is a catastrophe (0 or 1).
struct ModelTables {
  int32_t num_actions = 0, start = 0, max_steps = 0;
  std::vector<int32_t> next;
  std::vector<double> reward;
  std::vector<uint8_t> terminal;
  std::vector<uint8_t> catastrophe;
  bool any_catastrophe = false;  // some entry of `catastrophe` is 1
};

// The off-policy loop of one train() or train_resume() call over a model's tables (made by
// train(); an algorithm's hook receives it and calls run() once).
class TableLoop {
 public:
  const ModelTables& tables() const { return w_; }

  // Runs the call's steps. Each step chooses its action as Agent::act does (epsilon-greedy at the
  // agent's epsilon, from the exploration stream), calls update(i, state, action), i = state *
  // |A| + action the pair of the step, then counts the step, moves the episode on (a terminal
  // step or the truncation resets it to the start) and evaluates or reports progress when due.
  // `update` must do exactly what agent.update({state, action, tables().reward[i],
  // tables().next[i], tables().terminal[i] != 0}) does (with catastrophe = tables().catastrophe[i])
  // but the checks and the step count: the algorithm's apply(), inlined. The loop counts the
  // catastrophes into the session.
  template <class A, class Update>
  void run(A& agent, Update&& update) {
    const ModelTables& w = w_;
    TrainSession& s = s_;
    const int32_t na = w.num_actions;
    const int64_t eval_every = eval_every_, every = progress_every_;
    Rng& explore = s.explore;
    int32_t st = s.state, len = s.episode_steps;
    const uint8_t* const cat = w.any_catastrophe ? w.catastrophe.data() : nullptr;
    for (int64_t t = 0; t < steps_ && !stop_; ++t) {
      const double* q = agent.q().data();
      const int32_t a =
          epsilon_greedy(q + static_cast<ptrdiff_t>(st) * na, na, agent.epsilon(), explore);
      const auto i = static_cast<size_t>(st) * static_cast<size_t>(na) + static_cast<size_t>(a);
      update(i, st, a);
      ++static_cast<Agent&>(agent).steps_;
      if (cat != nullptr) s.catastrophes += cat[i];
      if (w.terminal[i] != 0 || ++len >= w.max_steps) {
        st = w.start;
        len = 0;
      } else {
        st = w.next[i];
      }
      s.state = st;
      s.episode_steps = len;
      ++s.done;
      if ((eval_every > 0 && s.done % eval_every == 0) || (every > 0 && s.done % every == 0))
        after_step();
    }
  }

  // Agent::apply, for the loop of an algorithm without a hook (a virtual call).
  static void apply(Agent& agent, const Transition& t) { agent.apply(t); }
  // The transition of pair i of the tables from `state` by `action`.
  Transition transition(size_t i, int32_t state, int32_t action) const {
    Transition t{state, action, w_.reward[i], w_.next[i], w_.terminal[i] != 0};
    t.catastrophe = w_.any_catastrophe && w_.catastrophe[i] != 0;
    return t;
  }

 private:
  friend class TableLoopAccess;  // train() makes it (training.cpp)
  struct Context {               // what after_step() needs besides the session
    const Agent* agent;
    Environment* env;
    const EvalCallback* on_eval;
    const Progress* progress;
    std::vector<EvalPoint>* curve;
  };
  TableLoop(const ModelTables& tables, TrainSession& session, int64_t steps, const Context& c)
      : w_(tables),
        s_(session),
        steps_(steps),
        eval_every_(session.options.eval_every),
        progress_every_(c.progress->fn ? c.progress->every : 0),
        c_(c) {}
  // The evaluation and the progress report due after the step just counted (training.cpp): the
  // evaluation may stop the loop (stop_), the progress callback cancel it (Error(Cancelled)).
  void after_step();
  const ModelTables& w_;
  TrainSession& s_;
  int64_t steps_, eval_every_, progress_every_;
  Context c_;
  bool stop_ = false;
};

// An algorithm's fused loop (AlgorithmSpec::train_tables): runs loop.run() with the algorithm's
// update inlined and returns true, or returns false, taking no step, for an agent it does not
// handle (exactly<A> below), which then takes the loop with Agent::apply.
using TableTrainer = bool (*)(Agent& agent, TableLoop& loop);

// `agent` as an A when its class is exactly A, else nullptr: a hook's check that the agent is one
// its algorithm's factory makes (another class could report the same name).
template <class A>
A* exactly(Agent& agent) {
  return typeid(agent) == typeid(A) ? static_cast<A*>(&agent) : nullptr;
}

}  // namespace xsq
