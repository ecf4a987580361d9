// The classic-control environments' shared part (control.hpp): bins, features, keys, the episode.
#include "xsq/core/control.hpp"

#include <algorithm>
#include <cerrno>
#include <cmath>
#include <cstdlib>
#include <string>

#include "xsq/core/error.hpp"

namespace xsq {

int32_t control_bin(double v, double low, double high, int32_t n) {
  const double k = std::floor((v - low) / (high - low) * n);
  if (!(k >= 0.0)) return 0;  // below the range, or NaN
  if (k >= n - 1) return n - 1;
  return static_cast<int32_t>(k);
}

namespace {

std::vector<std::string> split(const std::string& text, char sep) {
  std::vector<std::string> parts;
  size_t from = 0;
  for (;;) {
    const size_t at = text.find(sep, from);
    parts.push_back(text.substr(from, at == std::string::npos ? std::string::npos : at - from));
    if (at == std::string::npos) return parts;
    from = at + 1;
  }
}

}  // namespace

std::vector<int32_t> parse_control_bins(const std::string& text, size_t dims,
                                        const std::string& key) {
  const auto refuse = [&](const std::string& why) {
    fail(ErrorCode::InvalidArgument, "configuration key '" + key + "': '" + text + "' " + why);
  };
  const std::vector<std::string> parts = split(text, 'x');
  if (parts.size() != 1 && parts.size() != dims) {
    std::string example = "10";
    for (size_t i = 1; i < dims; ++i) example += "x10";
    refuse("gives " + std::to_string(parts.size()) +
           " bin counts; expected 1 (every dimension) or " + std::to_string(dims) +
           " (one per dimension, e.g. " + example + ")");
  }
  std::vector<int32_t> bins;
  for (const std::string& p : parts) {
    if (p.empty() || p.size() > 9 || p.find_first_not_of("0123456789") != std::string::npos)
      refuse("is not a bin count or counts separated by 'x' (each a whole number >= 1)");
    const long v = std::strtol(p.c_str(), nullptr, 10);
    if (v < 1) refuse("has a bin count of " + p + "; each must be >= 1");
    if (v > kMaxControlStates) refuse("has a bin count of " + p + ", more than 2^26");
    bins.push_back(static_cast<int32_t>(v));
  }
  if (bins.size() == 1) bins.assign(dims, bins[0]);
  int64_t states = 1;
  for (const int32_t b : bins) {
    states *= b;
    if (states > kMaxControlStates)
      refuse("makes more than 2^26 = " + std::to_string(kMaxControlStates) +
             " states (the product of the bin counts)");
  }
  return bins;
}

std::optional<std::vector<double>> parse_control_start(const std::string& text, size_t count,
                                                       const std::string& key) {
  if (text.empty()) return std::nullopt;
  const auto refuse = [&](const std::string& why) {
    fail(ErrorCode::InvalidArgument, "configuration key '" + key + "': '" + text + "' " + why);
  };
  const std::vector<std::string> parts = split(text, ',');
  if (parts.size() != count)
    refuse("gives " + std::to_string(parts.size()) + " values; the start state has " +
           std::to_string(count) + " (comma-separated)");
  std::vector<double> out;
  for (const std::string& p : parts) {
    const char* begin = p.c_str();
    char* end = nullptr;
    errno = 0;
    const double v = std::strtod(begin, &end);
    // Leading blanks are skipped by strtod; trailing ones are allowed too.
    while (end != nullptr && (*end == ' ' || *end == '\t')) ++end;
    if (p.find_first_not_of(" \t") == std::string::npos || end == begin || *end != '\0')
      refuse("has '" + p + "', which is not a number");
    if (!std::isfinite(v) || errno == ERANGE)
      refuse("has '" + p + "', which is not a finite number");
    out.push_back(v);
  }
  return out;
}

void build_control_features(ControlTask& task) {
  const size_t d = task.dims.size();
  int64_t states = 1;
  for (const int32_t b : task.bins) states *= b;
  task.state_features.resize(states, static_cast<Eigen::Index>(d));
  for (int64_t s = 0; s < states; ++s) {
    int64_t rest = s;
    for (size_t i = d; i-- > 0;) {  // the last dimension varies fastest
      const int32_t n = task.bins[i];
      task.state_features(s, static_cast<Eigen::Index>(i)) =
          (static_cast<double>(rest % n) + 0.5) / n;
      rest /= n;
    }
  }
  double largest = 0.0;
  for (const double a : task.action_values) largest = std::max(largest, std::fabs(a));
  task.action_features.resize(static_cast<Eigen::Index>(task.action_values.size()), 1);
  for (size_t a = 0; a < task.action_values.size(); ++a)
    task.action_features(static_cast<Eigen::Index>(a), 0) = task.action_values[a] / largest;
}

int32_t ControlEnvironment::state_id(const ControlState& s) const {
  std::array<double, kMaxControlDims> obs{};
  observe(s, obs.data());
  int32_t id = 0;
  const ControlTask& t = *task_;
  for (size_t i = 0; i < t.dims.size(); ++i)
    id = id * t.bins[i] + control_bin(obs[i], t.dims[i].low, t.dims[i].high, t.bins[i]);
  return id;
}

int32_t ControlEnvironment::reset(Rng& rng) {
  if (task_->start) {
    s_ = ControlState{};
    std::copy(task_->start->begin(), task_->start->end(), s_.begin());
  } else {
    draw_start(rng, s_);
  }
  id_ = state_id(s_);
  return id_;
}

StepResult ControlEnvironment::step(int32_t state, int32_t action, Rng& /*rng*/) {
  if (id_ < 0)
    fail(ErrorCode::State, task_->name +
                               ": step before the first reset (a stateful environment "
                               "keeps its episode's continuous state: reset it first)");
  if (state != id_)
    fail(ErrorCode::State, task_->name + ": step from state " + std::to_string(state) +
                               " but its episode is in state " + std::to_string(id_) +
                               " (a stateful environment steps its own episode; another episode "
                               "needs its own clone)");
  check_id(action, num_actions(), "action");
  StepResult r;
  r.reward = advance(s_, action, r.terminated);
  r.catastrophe = r.terminated && task_->termination_is_catastrophe;
  id_ = state_id(s_);
  r.next_state = id_;
  return r;
}

std::vector<double> ControlEnvironment::save_state() const {
  if (id_ < 0) return {};
  return {s_.begin(), s_.begin() + static_cast<std::ptrdiff_t>(task_->state_size)};
}

void ControlEnvironment::load_state(int32_t state, const std::vector<double>& values) {
  const std::string lead = task_->name + " state: ";
  if (values.size() != task_->state_size)
    fail(ErrorCode::InvalidArgument, lead + std::to_string(values.size()) + " values, expected " +
                                         std::to_string(task_->state_size));
  ControlState s{};
  for (size_t i = 0; i < values.size(); ++i) {
    if (!std::isfinite(values[i]))
      fail(ErrorCode::InvalidArgument, lead + "value " + std::to_string(i) + " is not finite");
    s[i] = values[i];
  }
  const int32_t id = state_id(s);
  if (id != state)
    fail(ErrorCode::InvalidArgument, lead + "the values are in state " + std::to_string(id) +
                                         ", not the episode's state " + std::to_string(state));
  s_ = s;
  id_ = id;
}

std::vector<KeySpec> control_keys(const std::string& name, const std::string& bins_default,
                                  const std::string& bins_doc, const std::string& start_doc,
                                  int64_t max_steps_default) {
  const std::string p = "env." + name + ".";
  return {
      {p + "bins", ValueType::String, bins_default, bins_doc},
      {p + "start", ValueType::String, std::string(), start_doc},
      {p + "max_steps", ValueType::Int, max_steps_default, "episode truncation, >= 1",
       Range::closed(1, 1000000)},
  };
}

ControlTask control_task_from_config(const Config& cfg, const std::string& name, size_t state_size,
                                     std::vector<ControlDimension> dims) {
  const std::string p = "env." + name + ".";
  ControlTask t;
  t.name = name;
  t.state_size = state_size;
  t.dims = std::move(dims);
  t.bins = parse_control_bins(cfg.checked_string(p + "bins"), t.dims.size(), p + "bins");
  t.start = parse_control_start(cfg.checked_string(p + "start"), state_size, p + "start");
  t.max_steps = static_cast<int32_t>(cfg.checked_int(p + "max_steps"));
  return t;
}

}  // namespace xsq
