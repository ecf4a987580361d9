// Environment "taxi" (docs/environments-taxi.md): Gymnasium's Taxi-v3 with its deterministic
// dynamics, Gymnasium's state ids, an exact model, and features for the similarity plugins.
#include <array>
#include <memory>
#include <optional>
#include <string>
#include <vector>

#include "xsq/core/environment_registry.hpp"
#include "xsq/core/error.hpp"

namespace xsq {
namespace {

constexpr int32_t kSize = 5;           // rows and columns
constexpr int32_t kLocations = 4;      // R, G, Y, B
constexpr int32_t kInTaxi = 4;         // passenger location 4: in the taxi
constexpr int32_t kStates = 500;       // 25 positions x 5 passenger locations x 4 destinations
constexpr int32_t kActions = 6;        // south, north, east, west, pickup, dropoff
constexpr int32_t kStartStates = 300;  // passenger at a location that is not its destination

// The map: a cell (r, c) is the character at (1 + r, 2c + 1); the character at (1 + r, 2c + 2) is
// ':' when the taxi may move east from (r, c), '|' when a wall is in the way.
constexpr std::array<const char*, 7> kMap = {
    "+---------+",  //
    "|R: | : :G|",  //
    "| : | : : |",  //
    "| : : : : |",  //
    "| | : | : |",  //
    "|Y| : |B: |",  //
    "+---------+",  //
};
constexpr std::array<std::array<int32_t, 2>, kLocations> kLocation = {
    {{0, 0}, {0, 4}, {4, 0}, {4, 3}}};

struct Decoded {
  int32_t row, col, passenger, destination;
};

int32_t encode(int32_t row, int32_t col, int32_t passenger, int32_t destination) {
  return ((row * kSize + col) * (kLocations + 1) + passenger) * kLocations + destination;
}

Decoded decode(int32_t s) {
  Decoded d{};
  d.destination = s % kLocations;
  s /= kLocations;
  d.passenger = s % (kLocations + 1);
  s /= kLocations + 1;
  d.col = s % kSize;
  d.row = s / kSize;
  return d;
}

// The location index of (row, col), or -1.
int32_t location_at(int32_t row, int32_t col) {
  for (int32_t k = 0; k < kLocations; ++k)
    if (kLocation[k][0] == row && kLocation[k][1] == col) return k;
  return -1;
}

StepResult transition(int32_t state, int32_t action) {
  Decoded d = decode(state);
  double reward = -1.0;
  bool terminated = false;
  const int32_t here = location_at(d.row, d.col);
  switch (action) {
    case 0:  // south
      if (d.row < kSize - 1) ++d.row;
      break;
    case 1:  // north
      if (d.row > 0) --d.row;
      break;
    case 2:  // east
      if (kMap[static_cast<size_t>(1 + d.row)][2 * d.col + 2] == ':') ++d.col;
      break;
    case 3:  // west
      if (kMap[static_cast<size_t>(1 + d.row)][2 * d.col] == ':') --d.col;
      break;
    case 4:  // pickup: only where the waiting passenger is
      if (d.passenger != kInTaxi && here == d.passenger)
        d.passenger = kInTaxi;
      else
        reward = -10.0;
      break;
    default:  // 5, dropoff: at the destination it delivers; at another location it sets down
      if (d.passenger == kInTaxi && here == d.destination) {
        d.passenger = d.destination;
        reward = 20.0;
        terminated = true;
      } else if (d.passenger == kInTaxi && here >= 0) {
        d.passenger = here;
      } else {
        reward = -10.0;
      }
      break;
  }
  return {encode(d.row, d.col, d.passenger, d.destination), reward, terminated};
}

class Taxi final : public Environment, public FiniteModel {
 public:
  explicit Taxi(int32_t max_steps)
      : max_steps_(max_steps), xs_(Matrix::Zero(kStates, 11)), ms_(Matrix::Zero(kActions, 4)) {
    for (int32_t s = 0; s < kStates; ++s) {
      const Decoded d = decode(s);
      xs_(s, 0) = (d.row + 0.5) / kSize;
      xs_(s, 1) = (d.col + 0.5) / kSize;
      xs_(s, 2 + d.passenger) = 1.0;
      xs_(s, 7 + d.destination) = 1.0;
      if (d.passenger != kInTaxi && d.passenger != d.destination) starts_.push_back(s);
      for (int32_t a = 0; a < kActions; ++a)
        table_[static_cast<size_t>(s * kActions + a)] = transition(s, a);
    }
    // (row move, column move, pickup, dropoff)
    ms_(0, 0) = 1.0;   // south
    ms_(1, 0) = -1.0;  // north
    ms_(2, 1) = 1.0;   // east
    ms_(3, 1) = -1.0;  // west
    ms_(4, 2) = 1.0;   // pickup
    ms_(5, 3) = 1.0;   // dropoff
  }
  int32_t num_states() const override { return kStates; }
  int32_t num_actions() const override { return kActions; }
  const Matrix& state_features() const override { return xs_; }
  const Matrix& action_features() const override { return ms_; }
  int32_t max_steps() const override { return max_steps_; }
  int32_t reset(Rng& rng) override {
    return starts_[static_cast<size_t>(rng.bounded(static_cast<uint64_t>(starts_.size())))];
  }
  StepResult step(int32_t state, int32_t action, Rng& /*rng*/) override {
    check_id(state, kStates, "taxi: state");
    check_id(action, kActions, "taxi: action");
    return table_[static_cast<size_t>(state * kActions + action)];
  }
  const FiniteModel* model() const override { return this; }
  // An episode that never delivers: truncated after max_steps steps of -1 (the -10 of an illegal
  // pickup or dropoff is a penalty an agent learns to avoid, not the cost of failing).
  std::optional<double> failure_return() const override { return -1.0 * max_steps_; }
  std::vector<std::string> layout() const override { return {kMap.begin(), kMap.end()}; }
  std::optional<std::pair<int32_t, int32_t>> layout_cell(int32_t state) const override {
    check_id(state, num_states(), "taxi: state");
    const Decoded d = decode(state);
    return std::pair<int32_t, int32_t>{1 + d.row, 1 + 2 * d.col};
  }
  void outcomes(int32_t state, int32_t action, std::vector<Outcome>& out) const override {
    const StepResult& r = table_[static_cast<size_t>(state * kActions + action)];
    out.assign(1, {1.0, r.next_state, r.reward, r.terminated});
  }
  std::vector<StartState> start_distribution() const override {
    std::vector<StartState> d;
    d.reserve(starts_.size());
    for (int32_t s : starts_) d.push_back({s, 1.0 / static_cast<double>(starts_.size())});
    return d;
  }
  // The passenger at its destination: entered only by a delivery.
  bool is_terminal(int32_t state) const override {
    const Decoded d = decode(state);
    return d.passenger == d.destination;
  }

 private:
  int32_t max_steps_;
  Matrix xs_, ms_;
  std::vector<int32_t> starts_;  // increasing ids
  std::array<StepResult, static_cast<size_t>(kStates* kActions)> table_{};
};

static_assert(kStartStates == kSize * kSize * kLocations * (kLocations - 1), "start states");

using VT = ValueType;

}  // namespace

XSQ_REGISTER_ENVIRONMENT(EnvironmentType{
    "taxi",
    "Gymnasium's Taxi-v3 (docs/environments-taxi.md): 500 states, 6 actions",
    "env.taxi.",
    {
        {"env.taxi.max_steps", VT::Int, int64_t{200},
         "episode truncation (Gymnasium's TimeLimit), in [1, 1000000]", Range::closed(1, 1000000)},
    },
    [](const Config& cfg) -> std::unique_ptr<Environment> {
      return std::make_unique<Taxi>(static_cast<int32_t>(cfg.checked_int("env.taxi.max_steps")));
    }})

}  // namespace xsq
