// Environment "frozenlake" (docs/environments-toytext.md): Gymnasium's FrozenLake-v1 (map 4x4),
// FrozenLake8x8-v1 (map 8x8) or FrozenLake-v1 on a custom map (desc), with Gymnasium's
// success_rate (default 1/3) and reward_schedule (default goal 1, hole 0, frozen 0).
//
// State id row * columns + col, as Gymnasium's observation (every cell is a state). Actions
// 0 = left, 1 = down, 2 = right, 3 = up (Gymnasium's ids); a move off the grid stays. Slippery
// (the default): the move taken is (a - 1) mod 4, a or (a + 1) mod 4 (the intended one or either
// perpendicular), with (1 - success_rate) / 2, success_rate and (1 - success_rate) / 2, listed in
// that order as Gymnasium lists them (an outcome of probability 0 is left out). A step into the
// goal gives the schedule's goal reward, into a hole its hole reward, into a frozen or start cell
// its frozen reward; holes and goals end the episode (acting from one, which an episode never
// does, stays there with reward 0, terminated, as in Gymnasium's table). The start is uniform over
// the S cells. Episodes are truncated at the registered limit of Gymnasium's ids (100 for 4x4 and
// custom maps, 200 for 8x8) unless env.frozenlake.max_steps is > 0.
#include <algorithm>
#include <array>
#include <cctype>
#include <cerrno>
#include <cmath>
#include <cstdlib>
#include <memory>
#include <optional>
#include <string>
#include <utility>
#include <vector>

#include "xsq/core/environment_registry.hpp"
#include "xsq/core/error.hpp"

namespace xsq {
namespace {

// Gymnasium's MAPS: S start, F frozen, H hole, G goal.
const std::vector<std::string> kMap4x4 = {"SFFF", "FHFH", "FFFH", "HFFG"};
const std::vector<std::string> kMap8x8 = {"SFFFFFFF", "FFFFFFFF", "FFFHFFFF", "FFFFFHFF",
                                          "FFFHFFFF", "FHHFFFHF", "FHFFHFHF", "FFFHFFFG"};
// (d_row, d_col) of actions left, down, right, up.
constexpr std::pair<int32_t, int32_t> kMoves[4] = {{0, -1}, {1, 0}, {0, 1}, {-1, 0}};
// The largest custom map, in cells.
constexpr int64_t kMaxCells = int64_t{1} << 20;
constexpr double kThird = 1.0 / 3.0;

const char* const kDescKey = "env.frozenlake.desc";
const char* const kScheduleKey = "env.frozenlake.reward_schedule";

// The rows of a desc value: "SFFF/FHFH/FFFH/HFFG" (or the rows on lines). Error(InvalidArgument)
// naming the key and what is wrong: an empty row, rows of different lengths, a letter other than S
// F H G, no S, no G, too many cells.
std::vector<std::string> parse_desc(const std::string& text) {
  const auto refuse = [&](const std::string& why) {
    fail(ErrorCode::InvalidArgument, std::string("configuration key '") + kDescKey + "': " + why);
  };
  // Rows end at '/' or a line break (a text of lines, as Python joins Gymnasium's list of rows);
  // one line break at the very end closes the last row.
  const std::string body =
      !text.empty() && text.back() == '\n' ? text.substr(0, text.size() - 1) : text;
  std::vector<std::string> rows;
  size_t start = 0;
  while (true) {
    const size_t end = body.find_first_of("/\n", start);
    rows.push_back(body.substr(start, end == std::string::npos ? std::string::npos : end - start));
    if (end == std::string::npos) break;
    start = end + 1;
  }
  if (static_cast<int64_t>(rows.size()) * static_cast<int64_t>(rows[0].size()) > kMaxCells)
    refuse("the map has more than " + std::to_string(kMaxCells) + " cells");
  bool has_start = false, has_goal = false;
  for (size_t r = 0; r < rows.size(); ++r) {
    const std::string& row = rows[r];
    const std::string at = "row " + std::to_string(r + 1);
    if (row.empty())
      refuse(at +
             " is empty (the rows of the map are separated by '/', e.g. "
             "SFFF/FHFH/FFFH/HFFG)");
    if (row.size() != rows[0].size())
      refuse(at + " has " + std::to_string(row.size()) + " cells but row 1 has " +
             std::to_string(rows[0].size()) + " (every row needs the same length)");
    for (size_t c = 0; c < row.size(); ++c) {
      const char ch = row[c];
      if (ch != 'S' && ch != 'F' && ch != 'H' && ch != 'G') {
        const bool printable = ch > ' ' && ch < 127;
        refuse(at + ", column " + std::to_string(c + 1) + ": " +
               (printable ? "'" + std::string(1, ch) + "'"
                          : "character code " + std::to_string(static_cast<unsigned char>(ch))) +
               " is not a cell letter (S start, F frozen, H hole, G goal; rows separated by "
               "'/' or line breaks)");
      }
      has_start = has_start || ch == 'S';
      has_goal = has_goal || ch == 'G';
    }
  }
  if (!has_start) refuse("the map has no start cell 'S'");
  if (!has_goal) refuse("the map has no goal cell 'G'");
  return rows;
}

// Goal, hole and frozen rewards from "GOAL/HOLE/FROZEN" ("1/0/0"). Error(InvalidArgument) naming
// the key otherwise.
std::array<double, 3> parse_schedule(const std::string& text) {
  const auto refuse = [&](const std::string& why) {
    fail(ErrorCode::InvalidArgument,
         std::string("configuration key '") + kScheduleKey + "': '" + text + "' " + why);
  };
  std::array<double, 3> out{};
  size_t start = 0, n = 0;
  while (true) {
    const size_t slash = text.find('/', start);
    const std::string part =
        text.substr(start, slash == std::string::npos ? std::string::npos : slash - start);
    if (n == 3) refuse("has more than 3 rewards (goal/hole/frozen, e.g. 1/0/0)");
    const char* begin = part.c_str();
    char* end = nullptr;
    errno = 0;
    const double v = std::strtod(begin, &end);
    if (part.empty() || end == begin || *end != '\0' ||
        std::isspace(static_cast<unsigned char>(part[0])))
      refuse("has '" + part + "', which is not a number (goal/hole/frozen, e.g. 1/0/0)");
    if (!std::isfinite(v) || errno == ERANGE)
      refuse("has '" + part + "', which is not a finite number");
    out[n++] = v;
    if (slash == std::string::npos) break;
    start = slash + 1;
  }
  if (n != 3)
    refuse("has " + std::to_string(n) + " reward" + (n == 1 ? "" : "s") +
           ", expected 3: goal/hole/frozen, e.g. 1/0/0");
  return out;
}

struct LakeOptions {
  std::vector<std::string> map;
  bool slippery = true;
  double success_rate = kThird;
  std::array<double, 3> rewards{1.0, 0.0, 0.0};  // goal, hole, frozen (and start)
  int32_t max_steps = 100;
};

class FrozenLake final : public Environment, public FiniteModel {
 public:
  explicit FrozenLake(LakeOptions o)
      : rows_(static_cast<int32_t>(o.map.size())),
        cols_(static_cast<int32_t>(o.map[0].size())),
        slippery_(o.slippery),
        success_(o.success_rate),
        fail_((1.0 - o.success_rate) / 2.0),
        rewards_(o.rewards),
        max_steps_(o.max_steps),
        xs_(rows_ * cols_, 2),
        ms_(4, 2) {
    for (const auto& row : o.map) cells_ += row;
    for (int32_t s = 0; s < rows_ * cols_; ++s)
      if (cells_[static_cast<size_t>(s)] == 'S') starts_.push_back(s);
    // The grid world's "unit" features at cell size 1: the cell centre over the larger side.
    const double side = std::max(rows_, cols_);
    for (int32_t s = 0; s < rows_ * cols_; ++s) {
      const int32_t row = s / cols_, col = s % cols_;
      xs_(s, 0) = (row + 0.5) / side;
      xs_(s, 1) = (col + 0.5) / side;
    }
    // The grid world's "vector" features: the expected displacement of the move, walls ignored.
    // Slippery, the two perpendicular moves (equally likely) cancel: success_rate of the move.
    const double scale = slippery_ ? success_ : 1.0;
    for (int32_t a = 0; a < 4; ++a) {
      ms_(a, 0) = scale * kMoves[a].first;
      ms_(a, 1) = scale * kMoves[a].second;
    }
  }
  int32_t num_states() const override { return rows_ * cols_; }
  int32_t num_actions() const override { return 4; }
  const Matrix& state_features() const override { return xs_; }
  const Matrix& action_features() const override { return ms_; }
  int32_t max_steps() const override { return max_steps_; }
  int32_t reset(Rng& rng) override {
    // One start cell (Gymnasium's maps): no draw.
    if (starts_.size() == 1) return starts_[0];
    return starts_[static_cast<size_t>(rng.bounded(starts_.size()))];
  }
  StepResult step(int32_t state, int32_t action, Rng& rng) override {
    check_id(state, num_states(), "frozenlake: state");
    check_id(action, 4, "frozenlake: action");
    if (is_terminal(state)) return {state, 0.0, true};
    if (!slippery_) return move(state, action);
    if (success_ == kThird) {
      // The default: k = 0, 1, 2: (a - 1) mod 4, a, (a + 1) mod 4, each 1/3.
      const auto k = static_cast<int32_t>(rng.bounded(3));
      return move(state, (action + 3 + k) % 4);
    }
    // Gymnasium's categorical draw over (fail, success, fail): the first k whose cumulative
    // probability exceeds u (a probability-0 outcome is never taken).
    const double u = rng.uniform();
    const int32_t k = u < fail_ ? 0 : (u < fail_ + success_ ? 1 : 2);
    return move(state, (action + 3 + k) % 4);
  }
  const FiniteModel* model() const override { return this; }
  // The highest return of an episode that never reaches a goal: one truncated after max_steps
  // frozen steps, or one that falls into a hole after at most max_steps - 1 of them (the best
  // such is at once when frozen steps cost, the latest when they pay). 0 by default.
  std::optional<double> failure_return() const override {
    const double frozen = rewards_[2], hole = rewards_[1];
    return std::max(max_steps_ * frozen, hole + std::max(0.0, (max_steps_ - 1) * frozen));
  }
  std::vector<std::string> layout() const override {
    std::vector<std::string> rows;
    rows.reserve(static_cast<size_t>(rows_));
    for (int32_t r = 0; r < rows_; ++r)
      rows.push_back(cells_.substr(static_cast<size_t>(r) * static_cast<size_t>(cols_),
                                   static_cast<size_t>(cols_)));
    return rows;
  }
  std::optional<std::pair<int32_t, int32_t>> layout_cell(int32_t state) const override {
    check_id(state, num_states(), "frozenlake: state");
    return std::pair<int32_t, int32_t>{state / cols_, state % cols_};
  }
  void outcomes(int32_t state, int32_t action, std::vector<Outcome>& out) const override {
    check_id(state, num_states(), "frozenlake: state");
    check_id(action, 4, "frozenlake: action");
    out.clear();
    if (is_terminal(state)) {
      out.push_back({1.0, state, 0.0, true});
      return;
    }
    if (!slippery_) {
      const StepResult r = move(state, action);
      out.push_back({1.0, r.next_state, r.reward, r.terminated, r.catastrophe});
      return;
    }
    const bool third = success_ == kThird;
    for (int32_t k = 0; k < 3; ++k) {
      const double p = third ? kThird : (k == 1 ? success_ : fail_);
      if (p <= 0.0) continue;
      const StepResult r = move(state, (action + 3 + k) % 4);
      out.push_back({p, r.next_state, r.reward, r.terminated, r.catastrophe});
    }
  }
  std::vector<StartState> start_distribution() const override {
    std::vector<StartState> d;
    for (int32_t s : starts_) d.push_back({s, 1.0 / static_cast<double>(starts_.size())});
    return d;
  }
  bool is_terminal(int32_t state) const override {
    const char c = cells_[static_cast<size_t>(state)];
    return c == 'H' || c == 'G';
  }

 private:
  StepResult move(int32_t state, int32_t action) const {
    int32_t r = state / cols_ + kMoves[action].first;
    int32_t c = state % cols_ + kMoves[action].second;
    r = r < 0 ? 0 : (r >= rows_ ? rows_ - 1 : r);
    c = c < 0 ? 0 : (c >= cols_ ? cols_ - 1 : c);
    const int32_t next = r * cols_ + c;
    const char cell = cells_[static_cast<size_t>(next)];
    const double reward = cell == 'G' ? rewards_[0] : (cell == 'H' ? rewards_[1] : rewards_[2]);
    // A step into a hole is a catastrophe.
    return {next, reward, cell == 'G' || cell == 'H', cell == 'H'};
  }

  int32_t rows_, cols_;
  bool slippery_;
  double success_, fail_;
  std::array<double, 3> rewards_;
  int32_t max_steps_;
  std::string cells_;            // row-major
  std::vector<int32_t> starts_;  // the S cells, increasing
  Matrix xs_, ms_;
};

using VT = ValueType;

}  // namespace

XSQ_REGISTER_ENVIRONMENT(EnvironmentType{
    "frozenlake",
    "Gymnasium's FrozenLake-v1 / FrozenLake8x8-v1: reach the goal over the ice, holes end it",
    "env.frozenlake.",
    {
        {"env.frozenlake.map",
         VT::String,
         std::string("4x4"),
         "Gymnasium's map: 4x4 or 8x8 (ignored when desc is given)",
         std::nullopt,
         {"4x4", "8x8"}},
        {kDescKey, VT::String, std::string(),
         "a custom map (Gymnasium's desc): its rows separated by '/' (or line breaks), cells S "
         "start, F frozen, H hole, G goal, e.g. SFFF/FHFH/FFFH/HFFG; empty: the map key's"},
        {"env.frozenlake.slippery", VT::Bool, true,
         "the move is the intended one with success_rate, else either perpendicular one "
         "(Gymnasium's is_slippery)"},
        {"env.frozenlake.success_rate", VT::Double, kThird,
         "when slippery, the probability of the intended move; the two perpendicular moves get "
         "(1 - success_rate) / 2 each",
         Range::closed(0, 1)},
        {kScheduleKey, VT::String, std::string("1/0/0"),
         "the rewards of a step into the goal, a hole and a frozen (or start) cell: "
         "GOAL/HOLE/FROZEN "
         "(Gymnasium's reward_schedule)"},
        {"env.frozenlake.max_steps", VT::Int, int64_t{0},
         "episode truncation; 0: the map's (100 for 4x4 and desc, 200 for 8x8)",
         Range::closed(0, 1000000)},
    },
    [](const Config& cfg) -> std::unique_ptr<Environment> {
      LakeOptions o;
      const std::string desc = cfg.checked_string(kDescKey);
      const bool big = desc.empty() && cfg.checked_string("env.frozenlake.map") == "8x8";
      o.map = !desc.empty() ? parse_desc(desc) : (big ? kMap8x8 : kMap4x4);
      o.slippery = cfg.get_bool("env.frozenlake.slippery");
      o.success_rate = cfg.checked_double("env.frozenlake.success_rate");
      o.rewards = parse_schedule(cfg.checked_string(kScheduleKey));
      o.max_steps = static_cast<int32_t>(cfg.checked_int("env.frozenlake.max_steps"));
      if (o.max_steps == 0) o.max_steps = big ? 200 : 100;
      return std::make_unique<FrozenLake>(std::move(o));
    }})

}  // namespace xsq
