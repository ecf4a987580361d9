// Value iteration on an environment's exact model (FiniteModel), and the exact expected return of
// its greedy policy.
//
// Q*(s,a) = sum over outcomes p * (r + gamma * (terminated ? 0 : V(s'))), V(s) = max_a Q*(s,a).
// Outcomes of equal probability are added first, in their listed order, then weighted by it and
// the groups added in order of first appearance: the grid world's slip (1 - slip on the chosen
// move, slip / (|A| - 1) on each other) is then computed as (1 - slip) * x_a + p * sum_{b != a}
// x_b. Terminal states keep rows of 0 and are never bootstrapped. The sweeps are synchronous
// (Jacobi) and stop at the first sweep that changes no entry by more than `tol`.
//
// The greedy policy picks, in every state, the action of largest Q* (exact comparison; among equal
// values the lowest action id). Its expected undiscounted return over one episode of at most
// max_steps steps from the start distribution is computed exactly by propagating the state
// distribution.
#include "xsq/core/value_iteration.hpp"

#include <algorithm>
#include <cmath>
#include <sstream>
#include <utility>

#include "xsq/core/error.hpp"

namespace xsq {

namespace {

// Episodes of an environment without truncation are followed for at most this many steps.
constexpr int32_t kUntruncatedHorizon = 100000;

// Every (state, action)'s outcomes, flattened. Outcome k of (s, a) is at first[s*na+a] + k; the
// groups of equal probability of (s, a) are group_first[s*na+a] .. group_first[s*na+a+1] - 1, each
// holding its probability and the end of its outcomes (the outcomes are stored grouped).
struct Table {
  int32_t na = 0;
  std::vector<size_t> first;  // per (s, a), plus one
  std::vector<int32_t> next;
  std::vector<double> reward, probability;
  std::vector<uint8_t> terminated;
  std::vector<size_t> group_first;  // per (s, a), plus one
  std::vector<double> group_probability;
  std::vector<size_t> group_end;  // outcome index past the group's last
  std::vector<int32_t> row;       // state -> its rows' index when only some states are tabulated
  size_t at(int32_t s, int32_t a) const {
    return static_cast<size_t>(row.empty() ? s : row[static_cast<size_t>(s)]) * na + a;
  }
  // The expected r + gamma v(s') of (s, a), summed group by group (equal probabilities first
  // summed, then weighted). gamma = 1 gives exactly the undiscounted backup.
  double backup(int32_t s, int32_t a, const std::vector<double>& v, double gamma) const {
    const size_t sa = at(s, a);
    double q = 0.0;
    size_t k = first[sa];
    for (size_t g = group_first[sa]; g < group_first[sa + 1]; ++g) {
      double sum = 0.0;
      for (; k < group_end[g]; ++k)
        sum += reward[k] + (terminated[k] ? 0.0 : gamma * v[static_cast<size_t>(next[k])]);
      q += group_probability[g] * sum;
    }
    return q;
  }
};

[[noreturn]] void bad_model(const std::string& what) {
  fail(ErrorCode::Callback, "solve: the environment's model " + what);
}

// The exact model of `env`; Error(InvalidArgument) naming `who` when it has none.
const FiniteModel* model_of(const Environment& env, const char* who) {
  const FiniteModel* model = env.model();
  if (model == nullptr)
    fail(ErrorCode::InvalidArgument, std::string(who) +
                                         ": the environment has no exact model (value iteration "
                                         "needs one)");
  return model;
}

// 1 for the model's terminal states, 0 for the others.
std::vector<uint8_t> terminal_states(const FiniteModel& model, int32_t ns) {
  std::vector<uint8_t> terminal(static_cast<size_t>(ns));
  for (int32_t s = 0; s < ns; ++s) terminal[static_cast<size_t>(s)] = model.is_terminal(s) ? 1 : 0;
  return terminal;
}

// Appends the rows of state s (every action) to t.
void tabulate_state(Table& t, const FiniteModel& model, int32_t ns, int32_t s,
                    std::vector<Outcome>& out) {
  for (int32_t a = 0; a < t.na; ++a) {
    model.outcomes(s, a, out);
    if (out.empty())
      bad_model("has no outcome for state " + std::to_string(s) + ", action " + std::to_string(a));
    double total = 0.0;
    for (const auto& o : out) {
      if (!(o.probability > 0.0) || !std::isfinite(o.probability) || !std::isfinite(o.reward))
        bad_model("gives state " + std::to_string(s) + ", action " + std::to_string(a) +
                  " an outcome with a probability that is not > 0 or a non-finite reward");
      check_id(o.next_state, ns, "solve: the model's next state");
      total += o.probability;
    }
    if (std::fabs(total - 1.0) > 1e-9)
      bad_model("probabilities of state " + std::to_string(s) + ", action " + std::to_string(a) +
                " sum to " + std::to_string(total) + ", not 1");
    // Group by probability, in order of first appearance, keeping the listed order within.
    std::vector<double> probs;
    for (const auto& o : out)
      if (std::find(probs.begin(), probs.end(), o.probability) == probs.end())
        probs.push_back(o.probability);
    for (double p : probs) {
      for (const auto& o : out) {
        if (o.probability != p) continue;
        t.next.push_back(o.next_state);
        t.reward.push_back(o.reward);
        t.probability.push_back(o.probability);
        t.terminated.push_back(o.terminated ? 1 : 0);
      }
      t.group_probability.push_back(p);
      t.group_end.push_back(t.next.size());
    }
    t.first.push_back(t.next.size());
    t.group_first.push_back(t.group_probability.size());
  }
}

Table tabulate(const Environment& env, const FiniteModel& model) {
  Table t;
  const int32_t ns = env.num_states();
  t.na = env.num_actions();
  std::vector<Outcome> out;
  t.first.push_back(0);
  t.group_first.push_back(0);
  for (int32_t s = 0; s < ns; ++s) tabulate_state(t, model, ns, s, out);
  return t;
}

// gamma = 1 needs a problem whose undiscounted values are finite; refused otherwise, naming a
// state and action that show why (docs/gymnasium.md, "The model and optima as arrays"):
// - no policy may collect a positive reward forever: in the largest set C of non-terminal states
//   where some policy can stay for ever (every state of C has an action all of whose outcomes
//   continue the episode inside C), such a "staying" action must pay no positive reward;
// - from a state where no policy can ever end the episode, every reward must be 0 (else its value
//   is -infinity, or the first rule fails).
// A problem that passes has finite optimal values, and value iteration from 0 converges to them.
void check_proper(const Table& t, const std::vector<uint8_t>& terminal, int32_t ns) {
  const size_t n = static_cast<size_t>(ns), na = static_cast<size_t>(t.na);
  // Predecessors (s, a) of every next state, and whether (s, a) stays in C (at first: never
  // terminates and only reaches non-terminal states).
  std::vector<size_t> pred_first(n + 1, 0);
  for (size_t k = 0; k < t.next.size(); ++k) ++pred_first[static_cast<size_t>(t.next[k]) + 1];
  for (size_t i = 0; i < n; ++i) pred_first[i + 1] += pred_first[i];
  std::vector<size_t> pred(t.next.size()), fill(pred_first.begin(), pred_first.end() - 1);
  std::vector<uint8_t> staying(n * na, 0), in_c(n, 0);
  std::vector<int32_t> count(n, 0);
  for (size_t s = 0; s < n; ++s) {
    for (size_t a = 0; a < na; ++a) {
      const size_t sa = s * na + a;
      bool stays = terminal[s] == 0;
      for (size_t k = t.first[sa]; k < t.first[sa + 1]; ++k) {
        pred[fill[static_cast<size_t>(t.next[k])]++] = sa;
        if (t.terminated[k] || terminal[static_cast<size_t>(t.next[k])]) stays = false;
      }
      staying[sa] = stays ? 1 : 0;
      count[s] += stays ? 1 : 0;
    }
    in_c[s] = count[s] > 0 ? 1 : 0;
  }
  std::vector<int32_t> work;
  for (size_t s = 0; s < n; ++s)
    if (!in_c[s]) work.push_back(static_cast<int32_t>(s));
  while (!work.empty()) {  // a state left C: its predecessors' actions no longer stay in C
    const auto u = static_cast<size_t>(work.back());
    work.pop_back();
    for (size_t i = pred_first[u]; i < pred_first[u + 1]; ++i) {
      const size_t sa = pred[i];
      if (!staying[sa]) continue;
      staying[sa] = 0;
      const size_t s = sa / na;
      if (--count[s] == 0 && in_c[s]) {
        in_c[s] = 0;
        work.push_back(static_cast<int32_t>(s));
      }
    }
  }
  for (size_t sa = 0; sa < n * na; ++sa) {
    if (!staying[sa]) continue;
    for (size_t k = t.first[sa]; k < t.first[sa + 1]; ++k) {
      if (t.reward[k] > 0.0) {
        std::ostringstream os;
        os << "solve: gamma = 1 needs a proper problem, but state " << sa / na << ", action "
           << sa % na << " pays reward " << t.reward[k]
           << " and a policy can repeat it for ever without ending the episode (the undiscounted "
              "return is unbounded): use gamma < 1";
        fail(ErrorCode::InvalidArgument, os.str());
      }
    }
  }
  // States from which some policy can end the episode: backwards from the terminating outcomes.
  std::vector<uint8_t> ends(n, 0);
  for (size_t s = 0; s < n; ++s) {
    if (terminal[s]) continue;
    for (size_t k = t.first[s * na]; k < t.first[(s + 1) * na] && !ends[s]; ++k)
      if (t.terminated[k] || terminal[static_cast<size_t>(t.next[k])]) ends[s] = 1;
    if (ends[s]) work.push_back(static_cast<int32_t>(s));
  }
  while (!work.empty()) {
    const auto u = static_cast<size_t>(work.back());
    work.pop_back();
    for (size_t i = pred_first[u]; i < pred_first[u + 1]; ++i) {
      const size_t s = pred[i] / na;
      if (!ends[s] && !terminal[s]) {
        ends[s] = 1;
        work.push_back(static_cast<int32_t>(s));
      }
    }
  }
  for (size_t s = 0; s < n; ++s) {
    if (terminal[s] || ends[s]) continue;
    for (size_t k = t.first[s * na]; k < t.first[(s + 1) * na]; ++k) {
      if (t.reward[k] != 0.0) {
        std::ostringstream os;
        os << "solve: gamma = 1 needs a proper problem, but from state " << s
           << " no policy ever ends the episode and its rewards are not all 0 (reward "
           << t.reward[k] << "): its undiscounted value is not finite; use gamma < 1";
        fail(ErrorCode::InvalidArgument, os.str());
      }
    }
  }
}

}  // namespace

Solution solve(const Environment& env, double gamma, double tol, int32_t max_iter) {
  if (!std::isfinite(gamma) || gamma < 0.0 || gamma > 1.0) {
    std::ostringstream os;
    os << "solve: gamma must be a finite number in [0, 1], got " << gamma;
    fail(ErrorCode::OutOfRange, os.str());
  }
  if (!std::isfinite(tol) || tol <= 0.0) {
    std::ostringstream os;
    os << "solve: tol must be a finite number > 0, got " << tol;
    fail(ErrorCode::OutOfRange, os.str());
  }
  if (max_iter < 1) {
    fail(ErrorCode::OutOfRange, "solve: max_iter must be >= 1, got " + std::to_string(max_iter));
  }
  const FiniteModel* model = model_of(env, "solve");
  const int32_t ns = env.num_states();
  const int32_t na = env.num_actions();
  const Table out = tabulate(env, *model);
  const std::vector<uint8_t> terminal = terminal_states(*model, ns);
  if (gamma == 1.0) check_proper(out, terminal, ns);

  Solution sol;
  sol.q = Matrix::Zero(ns, na);
  std::vector<double> v(static_cast<size_t>(ns), 0.0);
  bool converged = false;
  double residual = 0.0;
  for (int32_t it = 1; it <= max_iter; ++it) {
    residual = 0.0;
    for (int32_t s = 0; s < ns; ++s) {
      if (terminal[static_cast<size_t>(s)]) continue;
      for (int32_t a = 0; a < na; ++a) {
        const double q = out.backup(s, a, v, gamma);
        const double d = std::fabs(q - sol.q(s, a));
        if (d > residual) residual = d;
        sol.q(s, a) = q;
      }
    }
    for (int32_t s = 0; s < ns; ++s) {
      if (!terminal[static_cast<size_t>(s)]) v[static_cast<size_t>(s)] = sol.q.row(s).maxCoeff();
    }
    if (!std::isfinite(residual)) break;
    if (residual <= tol) {
      sol.iterations = it;
      converged = true;
      break;
    }
  }
  if (!converged) {
    std::ostringstream os;
    os << "solve: value iteration did not converge within max_iter = " << max_iter
       << " sweeps (last change " << residual << ", tol " << tol << ", gamma " << gamma << ")";
    fail(ErrorCode::Numeric, os.str());
  }

  // Greedy policy: largest Q*, lowest action id among exactly equal values.
  std::vector<int32_t> policy(static_cast<size_t>(ns), 0);
  for (int32_t s = 0; s < ns; ++s) {
    int32_t best = 0;
    for (int32_t a = 1; a < na; ++a) {
      if (sol.q(s, a) > sol.q(s, best)) best = a;
    }
    policy[static_cast<size_t>(s)] = best;
  }

  // Exact expected undiscounted return over one episode of at most max_steps steps, the outcomes
  // taken in the model's listed order.
  std::vector<Outcome> listed;
  std::vector<double> p(static_cast<size_t>(ns), 0.0), p_next(static_cast<size_t>(ns), 0.0);
  for (const auto& st : model->start_distribution()) {
    check_id(st.state, ns, "solve: the model's start state");
    p[static_cast<size_t>(st.state)] += st.probability;
  }
  const int32_t horizon = env.max_steps() > 0 ? env.max_steps() : kUntruncatedHorizon;
  double ret = 0.0;
  for (int32_t t = 0; t < horizon; ++t) {
    std::fill(p_next.begin(), p_next.end(), 0.0);
    bool any = false;
    for (int32_t s = 0; s < ns; ++s) {
      const double mass = p[static_cast<size_t>(s)];
      if (mass == 0.0) continue;
      any = true;
      model->outcomes(s, policy[static_cast<size_t>(s)], listed);
      for (const auto& o : listed) {
        ret += mass * o.probability * o.reward;
        if (!o.terminated) p_next[static_cast<size_t>(o.next_state)] += mass * o.probability;
      }
    }
    if (!any) break;
    p.swap(p_next);
  }
  sol.optimal_return = ret;
  sol.policy = std::move(policy);
  return sol;
}

double finite_horizon_value(const Environment& env, int32_t horizon) {
  if (horizon < 0) {
    fail(ErrorCode::OutOfRange,
         "finite_horizon_value: horizon must be >= 0, got " + std::to_string(horizon));
  }
  const FiniteModel* model = model_of(env, "finite_horizon_value");
  const int32_t ns = env.num_states();
  const int32_t na = env.num_actions();
  const std::vector<uint8_t> terminal = terminal_states(*model, ns);

  // Only V_horizon at the start states is wanted, and V_k(s) reads V_{k-1} at the successors of s:
  // V_k is needed only at the states within horizon - k steps of a start state. The states in
  // breadth-first order from the start states (reach[d]: how many are within d steps), tabulated
  // as they are reached up to horizon - 1 steps, bound each sweep to those (on a 1000 x 1000 open
  // map and 200 steps, 40,000 states instead of 10^6; the model of the others is not read).
  Table out;
  out.na = na;
  out.first.push_back(0);
  out.group_first.push_back(0);
  out.row.assign(static_cast<size_t>(ns), -1);
  std::vector<int32_t> order;
  std::vector<size_t> reach;
  {
    std::vector<uint8_t> seen(static_cast<size_t>(ns), 0);
    for (const auto& st : model->start_distribution()) {
      check_id(st.state, ns, "finite_horizon_value: the model's start state");
      if (seen[static_cast<size_t>(st.state)]) continue;
      seen[static_cast<size_t>(st.state)] = 1;
      order.push_back(st.state);
    }
    std::vector<Outcome> scratch;
    size_t level_begin = 0;
    for (int32_t d = 0; d <= horizon && level_begin < order.size(); ++d) {
      const size_t level_end = order.size();
      reach.push_back(level_end);
      if (d == horizon) break;  // states at the horizon are read (V_0 = 0), never backed up
      for (size_t i = level_begin; i < level_end; ++i) {
        const int32_t s = order[i];
        out.row[static_cast<size_t>(s)] = static_cast<int32_t>(i);
        tabulate_state(out, *model, ns, s, scratch);
        const size_t sa = out.at(s, 0);
        for (size_t k = out.first[sa]; k < out.first[sa + static_cast<size_t>(na)]; ++k) {
          const auto u = static_cast<size_t>(out.next[k]);
          if (!seen[u]) {
            seen[u] = 1;
            order.push_back(out.next[k]);
          }
        }
      }
      level_begin = level_end;
    }
  }
  if (order.empty()) return 0.0;  // no start state
  // v holds V_{k-1}, v_next V_k (at the states needed).
  std::vector<double> v(static_cast<size_t>(ns), 0.0), v_next(static_cast<size_t>(ns), 0.0);
  for (int32_t k = 1; k <= horizon; ++k) {
    const auto within = static_cast<size_t>(horizon - k);
    const size_t count = reach[std::min(within, reach.size() - 1)];
    for (size_t i = 0; i < count; ++i) {
      const int32_t s = order[i];
      double best = 0.0;
      if (!terminal[static_cast<size_t>(s)]) {
        for (int32_t a = 0; a < na; ++a) {
          const double q = out.backup(s, a, v, 1.0);
          if (a == 0 || q > best) best = q;
        }
      }
      v_next[static_cast<size_t>(s)] = best;
    }
    v.swap(v_next);
  }
  double value = 0.0;
  for (const auto& st : model->start_distribution())
    value += st.probability * v[static_cast<size_t>(st.state)];
  return value;
}

}  // namespace xsq
