// Environment "taxi" (docs/environments-taxi.md): Gymnasium's Taxi-v4 (with is_rainy and
// fickle_passenger false, the same dynamics as Taxi-v3), Gymnasium's state ids, an exact model,
// and features for the similarity plugins. Options: rainy (Taxi-v4's is_rainy: a possible move
// drifts sideways) and fickle_passenger (the destination may change once, on the first move with
// the passenger aboard: a per-episode state the observation does not show, so the environment is
// then stateful and has no exact model).
#include <array>
#include <memory>
#include <optional>
#include <string>
#include <utility>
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
constexpr char kLetters[kLocations + 1] = "RGYB";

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
// Rainy, the two sideways drifts of a move, in Gymnasium's order (its "left", then "right"):
// south: east, west; north: west, east; east: north, south; west: south, north.
constexpr std::array<std::array<int32_t, 2>, 4> kDrift = {{{2, 3}, {3, 2}, {1, 0}, {0, 1}}};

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

// The dry (deterministic) transition.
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
      if (kMap[static_cast<size_t>(d.row) + 1][2 * d.col + 2] == ':') ++d.col;
      break;
    case 3:  // west
      if (kMap[static_cast<size_t>(d.row) + 1][2 * d.col] == ':') --d.col;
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

struct TaxiOptions {
  int32_t max_steps = 200;
  bool rainy = false;
  double rainy_probability = 0.8;
  bool fickle = false;
  double fickle_probability = 0.3;
};

// What every copy of an environment shares: the tables and features.
struct TaxiTables {
  Matrix xs, ms;
  std::vector<int32_t> starts;  // increasing ids
  std::array<StepResult, static_cast<size_t>(kStates* kActions)> dry{};
  // Rainy, for a move: the next states of its outcomes (intended, then the two drifts), all the
  // state itself when the intended move is blocked (a blocked move does not drift).
  std::array<std::array<int32_t, 3>, static_cast<size_t>(kStates * 4)> rainy{};
};

std::shared_ptr<const TaxiTables> build_tables() {
  auto t = std::make_shared<TaxiTables>();
  t->xs = Matrix::Zero(kStates, 11);
  t->ms = Matrix::Zero(kActions, 4);
  for (int32_t s = 0; s < kStates; ++s) {
    const Decoded d = decode(s);
    t->xs(s, 0) = (d.row + 0.5) / kSize;
    t->xs(s, 1) = (d.col + 0.5) / kSize;
    t->xs(s, 2 + d.passenger) = 1.0;
    t->xs(s, 7 + d.destination) = 1.0;
    if (d.passenger != kInTaxi && d.passenger != d.destination) t->starts.push_back(s);
    for (int32_t a = 0; a < kActions; ++a)
      t->dry[static_cast<size_t>(s) * kActions + static_cast<size_t>(a)] = transition(s, a);
    for (int32_t a = 0; a < 4; ++a) {
      const int32_t intended = transition(s, a).next_state;
      auto& next = t->rainy[static_cast<size_t>(s) * 4 + static_cast<size_t>(a)];
      if (intended == s) {
        next = {s, s, s};
      } else {
        next = {intended, transition(s, kDrift[static_cast<size_t>(a)][0]).next_state,
                transition(s, kDrift[static_cast<size_t>(a)][1]).next_state};
      }
    }
  }
  // (row move, column move, pickup, dropoff)
  t->ms(0, 0) = 1.0;   // south
  t->ms(1, 0) = -1.0;  // north
  t->ms(2, 1) = 1.0;   // east
  t->ms(3, 1) = -1.0;  // west
  t->ms(4, 2) = 1.0;   // pickup
  t->ms(5, 3) = 1.0;   // dropoff
  return t;
}

class Taxi final : public Environment, public FiniteModel {
 public:
  explicit Taxi(TaxiOptions o)
      : o_(o), drift_((1.0 - o.rainy_probability) / 2.0), t_(build_tables()) {}
  int32_t num_states() const override { return kStates; }
  int32_t num_actions() const override { return kActions; }
  const Matrix& state_features() const override { return t_->xs; }
  const Matrix& action_features() const override { return t_->ms; }
  int32_t max_steps() const override { return o_.max_steps; }
  int32_t reset(Rng& rng) override {
    const int32_t s = t_->starts[static_cast<size_t>(rng.bounded(t_->starts.size()))];
    if (o_.fickle) {
      // Gymnasium's rule: whether this episode's passenger is fickle is drawn at the start.
      pending_ = rng.uniform() < o_.fickle_probability;
      id_ = s;
    }
    return s;
  }
  StepResult step(int32_t state, int32_t action, Rng& rng) override {
    check_id(state, kStates, "taxi: state");
    check_id(action, kActions, "taxi: action");
    if (!o_.fickle) return sample(state, action, rng);
    if (id_ < 0)
      fail(ErrorCode::State,
           "taxi: step before the first reset (with fickle_passenger the environment keeps its "
           "episode's passenger state: reset it first)");
    if (state != id_)
      fail(ErrorCode::State, "taxi: step from state " + std::to_string(state) +
                                 " but its episode is in state " + std::to_string(id_) +
                                 " (with fickle_passenger the environment steps its own episode; "
                                 "another episode needs its own clone)");
    StepResult r = sample(state, action, rng);
    const Decoded before = decode(state);
    const Decoded after = decode(r.next_state);
    if (pending_ && before.passenger == kInTaxi &&
        (after.row != before.row || after.col != before.col)) {
      // The first move with the passenger aboard: a new destination, uniform over the other
      // three.
      pending_ = false;
      auto k = static_cast<int32_t>(rng.bounded(kLocations - 1));
      if (k >= before.destination) ++k;
      r.next_state = encode(after.row, after.col, after.passenger, k);
    }
    id_ = r.next_state;
    return r;
  }
  // No exact model with fickle_passenger: the next state then depends on whether the passenger
  // has yet to change their mind, which the state id does not tell.
  const FiniteModel* model() const override { return o_.fickle ? nullptr : this; }
  bool stateful() const override { return o_.fickle; }
  std::unique_ptr<Environment> clone() const override { return std::make_unique<Taxi>(*this); }
  // Fickle: whether the change of destination is still to come (1) or not (0), after a reset.
  std::vector<double> save_state() const override {
    if (!o_.fickle || id_ < 0) return {};
    return {pending_ ? 1.0 : 0.0};
  }
  void load_state(int32_t state, const std::vector<double>& values) override {
    if (!o_.fickle) {
      Environment::load_state(state, values);
      return;
    }
    check_id(state, kStates, "taxi state: the episode's state");
    if (values.size() != 1)
      fail(ErrorCode::InvalidArgument, "taxi state: " + std::to_string(values.size()) +
                                           " values, expected 1 (whether the passenger's change "
                                           "of destination is still to come)");
    if (values[0] != 0.0 && values[0] != 1.0)
      fail(ErrorCode::InvalidArgument,
           "taxi state: the value is " + std::to_string(values[0]) + ", expected 0 or 1");
    pending_ = values[0] == 1.0;
    id_ = state;
  }
  // An episode that never delivers: truncated after max_steps steps of -1 (the -10 of an illegal
  // pickup or dropoff is a penalty an agent learns to avoid, not the cost of failing).
  std::optional<double> failure_return() const override { return -1.0 * o_.max_steps; }
  std::vector<std::string> layout() const override { return {kMap.begin(), kMap.end()}; }
  std::optional<std::pair<int32_t, int32_t>> layout_cell(int32_t state) const override {
    check_id(state, num_states(), "taxi: state");
    const Decoded d = decode(state);
    return std::pair<int32_t, int32_t>{1 + d.row, 1 + 2 * d.col};
  }
  // The map with the taxi as '@', then a line naming the passenger's place and the destination.
  std::vector<std::string> layout_of(int32_t state) const override {
    std::vector<std::string> rows = Environment::layout_of(state);
    const Decoded d = decode(state);
    const char dest = kLetters[d.destination];
    if (d.passenger == d.destination)
      rows.push_back(std::string("passenger delivered at ") + dest);
    else if (d.passenger == kInTaxi)
      rows.push_back(std::string("passenger in the taxi, destination ") + dest);
    else
      rows.push_back(std::string("passenger at ") + kLetters[d.passenger] + ", destination " +
                     dest);
    return rows;
  }
  void outcomes(int32_t state, int32_t action, std::vector<Outcome>& out) const override {
    const StepResult& r =
        t_->dry[static_cast<size_t>(state) * kActions + static_cast<size_t>(action)];
    out.clear();
    if (!o_.rainy || action >= 4) {
      out.push_back({1.0, r.next_state, r.reward, r.terminated});
      return;
    }
    const auto& next = t_->rainy[static_cast<size_t>(state) * 4 + static_cast<size_t>(action)];
    const double p[3] = {o_.rainy_probability, drift_, drift_};
    for (int32_t k = 0; k < 3; ++k)
      if (p[k] > 0.0) out.push_back({p[k], next[static_cast<size_t>(k)], -1.0, false});
  }
  std::vector<StartState> start_distribution() const override {
    std::vector<StartState> d;
    d.reserve(t_->starts.size());
    for (int32_t s : t_->starts) d.push_back({s, 1.0 / static_cast<double>(t_->starts.size())});
    return d;
  }
  // The passenger at its destination: entered only by a delivery.
  bool is_terminal(int32_t state) const override {
    const Decoded d = decode(state);
    return d.passenger == d.destination;
  }

 private:
  // A draw of the (dry or rainy) model's outcomes.
  StepResult sample(int32_t state, int32_t action, Rng& rng) const {
    const StepResult& r =
        t_->dry[static_cast<size_t>(state) * kActions + static_cast<size_t>(action)];
    if (!o_.rainy || action >= 4) return r;
    // Gymnasium's categorical draw over (intended, drift, drift): the first whose cumulative
    // probability exceeds u (a probability-0 outcome is never taken).
    const double u = rng.uniform();
    const int32_t k = u < o_.rainy_probability ? 0 : (u < o_.rainy_probability + drift_ ? 1 : 2);
    return {t_->rainy[static_cast<size_t>(state) * 4 + static_cast<size_t>(action)]
                     [static_cast<size_t>(k)],
            -1.0, false};
  }

  TaxiOptions o_;
  double drift_;
  std::shared_ptr<const TaxiTables> t_;
  // Fickle: the episode's state id (-1 before the first reset) and whether its passenger has yet
  // to change destination.
  int32_t id_ = -1;
  bool pending_ = false;
};

static_assert(kStartStates == kSize * kSize * kLocations * (kLocations - 1), "start states");

using VT = ValueType;

}  // namespace

XSQ_REGISTER_ENVIRONMENT(EnvironmentType{
    "taxi",
    "Gymnasium's Taxi-v4 (docs/environments-taxi.md): 500 states, 6 actions",
    "env.taxi.",
    {
        {"env.taxi.max_steps", VT::Int, int64_t{200},
         "episode truncation (Gymnasium's TimeLimit), in [1, 1000000]", Range::closed(1, 1000000)},
        {"env.taxi.rainy", VT::Bool, false,
         "a possible move goes the intended way with rainy_probability, else drifts to either "
         "side, half the rest each; a blocked move stays (Gymnasium's is_rainy)"},
        {"env.taxi.rainy_probability", VT::Double, 0.8,
         "when rainy, the probability of the intended move", Range::closed(0, 1)},
        {"env.taxi.fickle_passenger", VT::Bool, false,
         "with fickle_probability (drawn at reset) the passenger changes destination on the first "
         "move with them aboard; stateful, no exact model (Gymnasium's fickle_passenger)"},
        {"env.taxi.fickle_probability", VT::Double, 0.3,
         "when fickle_passenger, the probability that an episode's passenger is fickle",
         Range::closed(0, 1)},
    },
    [](const Config& cfg) -> std::unique_ptr<Environment> {
      TaxiOptions o;
      o.max_steps = static_cast<int32_t>(cfg.checked_int("env.taxi.max_steps"));
      o.rainy = cfg.get_bool("env.taxi.rainy");
      o.rainy_probability = cfg.checked_double("env.taxi.rainy_probability");
      o.fickle = cfg.get_bool("env.taxi.fickle_passenger");
      o.fickle_probability = cfg.checked_double("env.taxi.fickle_probability");
      return std::make_unique<Taxi>(o);
    }})

}  // namespace xsq
