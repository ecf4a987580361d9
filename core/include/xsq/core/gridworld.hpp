// The grid world of the paper's experiments (docs/gridworld.md): environment "grid" of the
// registry (environment_registry.hpp), with its keys env.grid.* (scenario, map, cell_size,
// actions, slip, features, action_features, max_steps; the old spellings env.cell_size, ... are
// deprecated aliases) and its exact model. "grid:scenario=2" is the paper's scenario 2.
#pragma once

#include <cstdint>
#include <string>
#include <utility>
#include <vector>

#include "xsq/core/config.hpp"
#include "xsq/core/environment.hpp"

namespace xsq {

enum class Cell : char { Open = '.', Obstacle = '#', Cliff = '~', Goal = 'G', Start = 'S' };

// A parsed base map. parse() throws Error(Parse) with "line L, column C" (1-based) and the
// offending character for: an empty map, ragged rows, no start, two starts, no goal, unknown
// characters. `source` (a file path or "<string>") starts the message.
struct GridMap {
  int32_t rows = 0;
  int32_t cols = 0;
  std::vector<Cell> cells;  // row-major
  int32_t start_row = 0, start_col = 0;

  Cell at(int32_t r, int32_t c) const { return cells[static_cast<size_t>(r) * cols + c]; }
  static GridMap parse(const std::string& text, const std::string& source = "<string>");
  // Throws Error(Io) naming the path when it cannot be read, and parse errors prefixed by the path.
  static GridMap load(const std::string& path);
  std::string to_string() const;
};

enum class StateFeatures { Unit, Cells, Fine };
enum class ActionFeatures { Vector, Length };

// Parse "unit"/"cells"/"fine" and "vector"/"length"; throw Error(InvalidArgument) "unknown value
// of configuration key '<key>': 'x' (expected one of: ...)".
StateFeatures parse_state_features(const std::string& text, const std::string& key);
ActionFeatures parse_action_features(const std::string& text, const std::string& key);
const char* to_string(StateFeatures f);
const char* to_string(ActionFeatures f);

struct GridOptions {
  int32_t cell_size = 1;  // >= 1
  int32_t actions = 8;    // 4, 5, 8 or 9
  double slip = 0.0;      // in [0, 1]
  StateFeatures features = StateFeatures::Unit;
  ActionFeatures action_features = ActionFeatures::Vector;
  int32_t max_steps = 200;  // >= 1
};

// `base` with every env.grid.* option key that is set in `cfg` applied over it (errors name the
// key). env.grid.scenario and env.grid.map are grid_world_from_config's.
GridOptions grid_options_from_config(const Config& cfg, GridOptions base = {});

// The base map of the built-in scenarios (docs/gridworld.md).
const char* builtin_base_map();
// Scenario k (1, 2 or 3): the base map at cell size k. Throws Error(OutOfRange) otherwise.
GridOptions scenario_options(int32_t scenario);

class GridWorld;
// The world the keys of `cfg` describe (environment "grid"): env.grid.map (a file; empty: the
// built-in base map), env.grid.scenario k (1-3: scenario_options(k), the built-in map at cell
// size k; refused with a map or an explicit env.grid.cell_size) and the option keys over them.
// Errors name the key, or the map file and its line.
GridWorld grid_world_from_config(const Config& cfg);

// The grid world is its own exact model: model() returns itself.
class GridWorld final : public Environment, public FiniteModel {
 public:
  static constexpr double kStepReward = -1.0;
  static constexpr double kGoalReward = 100.0;

  // Throws Error(InvalidArgument/OutOfRange) naming the bad option.
  GridWorld(GridMap base, GridOptions options);
  static GridWorld scenario(int32_t k);

  int32_t num_states() const override { return static_cast<int32_t>(state_cells_.size()); }
  int32_t num_actions() const override { return options_.actions; }
  const Matrix& state_features() const override { return xs_; }
  const Matrix& action_features() const override { return ms_; }
  int32_t max_steps() const override { return options_.max_steps; }
  int32_t reset(Rng& rng) override;
  StepResult step(int32_t state, int32_t action, Rng& rng) override;
  const FiniteModel* model() const override { return this; }
  // Without slip: step() draws nothing and reset() always returns the start state.
  bool deterministic() const override { return options_.slip == 0.0; }

  // FiniteModel: the move of every action b in id order, with probability 1 - slip for b = action
  // and slip / (|A| - 1) for the others (zero-probability moves left out); the start state; the
  // goals are terminal.
  void outcomes(int32_t state, int32_t action, std::vector<Outcome>& out) const override;
  std::vector<StartState> start_distribution() const override { return {{start_state_, 1.0}}; }
  bool is_terminal(int32_t state) const override { return is_goal(state); }
  // The fine map, one string per fine row, with the start cell's 'S'.
  std::vector<std::string> layout() const override;
  std::optional<std::pair<int32_t, int32_t>> layout_cell(int32_t state) const override {
    return coords(state);
  }
  bool one_state_per_cell() const override { return true; }
  // state_id(row, col); Error(OutOfRange) "cell (row r, col c) is off the R x C grid".
  std::optional<int32_t> layout_state(int32_t row, int32_t col) const override;
  // The base map (with its 'S'): layout() is it at cell size options().cell_size.
  std::vector<std::string> base_layout() const override;
  // The fine cells (rows x cols), each open cell's state on it.
  std::optional<Lattice> lattice() const override;

  // Deterministic successor of (state, move direction `action`), ignoring slip.
  StepResult move(int32_t state, int32_t action) const;

  const GridMap& base() const { return base_; }
  const GridOptions& options() const { return options_; }
  int32_t rows() const { return rows_; }  // fine rows
  int32_t cols() const { return cols_; }  // fine columns
  Cell fine_cell(int32_t r, int32_t c) const;
  int32_t start_state() const { return start_state_; }
  // -1 when (r, c) is off the grid or not a state (obstacle, cliff).
  int32_t state_id(int32_t r, int32_t c) const;
  // Fine (row, col) of a state; throws Error(OutOfRange).
  std::pair<int32_t, int32_t> coords(int32_t state) const;
  bool is_goal(int32_t state) const;
  // Move vector (d_row, d_col) of `action` in a world with `num_actions` actions (4, 5, 8 or 9):
  // 0=N (-1,0), 1=E (0,1), 2=S (1,0), 3=W (0,-1), then with 8 or 9: 4=NE, 5=SE, 6=SW, 7=NW; with
  // 5 or 9 the last action is "stay" (0,0). The default (9) covers the ids of every action set
  // except 5's "stay" (id 4). Throws Error(OutOfRange) for an action outside [0, num_actions) and
  // Error(InvalidArgument) for another num_actions.
  static std::pair<int32_t, int32_t> move_vector(int32_t action, int32_t num_actions = 9);

 private:
  GridMap base_;
  GridOptions options_;
  int32_t rows_, cols_;
  std::vector<int32_t> cell_state_;  // fine cell -> state id or -1
  std::vector<std::pair<int32_t, int32_t>> state_cells_;
  std::vector<uint8_t> goal_;
  int32_t start_state_;
  Matrix xs_, ms_;
};

}  // namespace xsq
