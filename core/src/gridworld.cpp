// The grid world (docs/gridworld.md): map parsing, scaling, dynamics and features.
//
// Choices where the paper is silent (also stated in docs/gridworld.md):
// - Map text: lines end in "\n" or "\r\n"; trailing empty lines (a final newline, or blank lines at
//   the very end) are ignored; an empty line between rows is a ragged row.
// - A step's reward and termination depend only on the state it ends in: +100 and terminated when
//   that state is a goal, -1 otherwise. Goal states are terminal, so an agent is never asked to act
//   from one; if it is anyway, the step is computed like from any other state (so a blocked move or
//   "stay" from a goal ends in that goal and gives +100, terminated).
// - The fine grid may hold at most kMaxFineCells cells (memory bound).
#include "xsq/core/gridworld.hpp"

#include <cerrno>
#include <cmath>
#include <cstdio>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <limits>
#include <memory>
#include <sstream>

#include "xsq/core/choice.hpp"
#include "xsq/core/environment_registry.hpp"
#include "xsq/core/error.hpp"
#include "xsq/core/text_file.hpp"

namespace xsq {

namespace {

// At most this many fine cells (base cells times cell_size^2); every cell costs a few tens of
// bytes.
constexpr int64_t kMaxFineCells = 50000000;

constexpr std::pair<int32_t, int32_t> kMoves[8] = {{-1, 0}, {0, 1}, {1, 0},  {0, -1},
                                                   {-1, 1}, {1, 1}, {1, -1}, {-1, -1}};

bool valid_cell(char ch) {
  return ch == '.' || ch == '#' || ch == '~' || ch == 'G' || ch == 'S';
}

bool valid_action_count(int32_t n) {
  return n == 4 || n == 5 || n == 8 || n == 9;
}

[[noreturn]] void parse_fail(const std::string& source, size_t line, size_t column,
                             const std::string& what) {
  std::ostringstream os;
  os << source << ": line " << line << ", column " << column << ": " << what;
  fail(ErrorCode::Parse, os.str());
}

}  // namespace

// ---------------------------------------------------------------------------------------------
// GridMap

GridMap GridMap::parse(const std::string& text, const std::string& source) {
  // Split into lines; drop one '\r' before each '\n' (and at the very end).
  std::vector<std::string> lines;
  size_t pos = 0;
  while (true) {
    size_t nl = text.find('\n', pos);
    std::string line = text.substr(pos, nl == std::string::npos ? std::string::npos : nl - pos);
    if (!line.empty() && line.back() == '\r') line.pop_back();
    lines.push_back(std::move(line));
    if (nl == std::string::npos) break;
    pos = nl + 1;
  }
  while (!lines.empty() && lines.back().empty()) lines.pop_back();
  if (lines.empty()) parse_fail(source, 1, 1, "empty map (no cells)");

  const size_t width = lines[0].size();
  if (lines.size() > static_cast<size_t>(kMaxFineCells) ||
      width > static_cast<size_t>(kMaxFineCells) ||
      lines.size() * width > static_cast<size_t>(kMaxFineCells)) {
    std::ostringstream os;
    os << source << ": map too large (" << lines.size() << " rows x " << width
       << " columns, at most " << kMaxFineCells << " cells)";
    fail(ErrorCode::Parse, os.str());
  }

  GridMap map;
  map.rows = static_cast<int32_t>(lines.size());
  map.cols = static_cast<int32_t>(width);
  map.cells.reserve(lines.size() * width);
  bool have_start = false, have_goal = false;
  for (size_t r = 0; r < lines.size(); ++r) {
    const std::string& line = lines[r];
    const size_t n = line.size() < width ? line.size() : width;
    for (size_t c = 0; c < n; ++c) {
      const char ch = line[c];
      if (!valid_cell(ch)) {
        parse_fail(source, r + 1, c + 1,
                   "unknown character " + describe_char(static_cast<unsigned char>(ch)) +
                       " (a cell is one of . # ~ G S)");
      }
      if (ch == 'S') {
        if (have_start) {
          std::ostringstream os;
          os << "second start 'S' (the first is at line " << map.start_row + 1 << ", column "
             << map.start_col + 1 << "); a map has exactly one start";
          parse_fail(source, r + 1, c + 1, os.str());
        }
        have_start = true;
        map.start_row = static_cast<int32_t>(r);
        map.start_col = static_cast<int32_t>(c);
      }
      if (ch == 'G') have_goal = true;
      map.cells.push_back(static_cast<Cell>(ch));
    }
    if (line.size() != width) {
      std::ostringstream os;
      os << "ragged row: " << line.size() << " cells, expected " << width
         << " (the length of line 1)";
      if (line.size() > width) {
        os << "; extra character " << describe_char(static_cast<unsigned char>(line[width]));
      }
      parse_fail(source, r + 1, n + 1, os.str());
    }
  }
  if (!have_start) {
    std::ostringstream os;
    os << source << ": no start 'S' in the " << map.rows << " x " << map.cols
       << " map; a map has exactly one start";
    fail(ErrorCode::Parse, os.str());
  }
  if (!have_goal) {
    std::ostringstream os;
    os << source << ": no goal 'G' in the " << map.rows << " x " << map.cols
       << " map; a map has at least one goal";
    fail(ErrorCode::Parse, os.str());
  }
  return map;
}

GridMap GridMap::load(const std::string& path) {
  // A regular file of at most kMapMaxBytes (a FIFO or /dev/zero is refused, not read).
  return parse(read_text_file(path, kMapMaxBytes, "map file"), path);
}

std::string GridMap::to_string() const {
  std::string out;
  out.reserve(static_cast<size_t>(rows) * (static_cast<size_t>(cols) + 1));
  for (int32_t r = 0; r < rows; ++r) {
    for (int32_t c = 0; c < cols; ++c) out.push_back(static_cast<char>(at(r, c)));
    out.push_back('\n');
  }
  return out;
}

// ---------------------------------------------------------------------------------------------
// Feature readings

StateFeatures parse_state_features(const std::string& text, const std::string& key) {
  return parse_choice<StateFeatures>("value of configuration key '" + key + "':", text,
                                     {{"unit", StateFeatures::Unit},
                                      {"cells", StateFeatures::Cells},
                                      {"fine", StateFeatures::Fine}});
}

ActionFeatures parse_action_features(const std::string& text, const std::string& key) {
  return parse_choice<ActionFeatures>(
      "value of configuration key '" + key + "':", text,
      {{"vector", ActionFeatures::Vector}, {"length", ActionFeatures::Length}});
}

const char* to_string(StateFeatures f) {
  switch (f) {
    case StateFeatures::Unit:
      return "unit";
    case StateFeatures::Cells:
      return "cells";
    case StateFeatures::Fine:
      return "fine";
  }
  return "unknown";
}

const char* to_string(ActionFeatures f) {
  switch (f) {
    case ActionFeatures::Vector:
      return "vector";
    case ActionFeatures::Length:
      return "length";
  }
  return "unknown";
}

// ---------------------------------------------------------------------------------------------
// Scenarios

// "Map B": chosen among 309 random 7 x 7 maps by Q-learning's results alone (docs/gridworld.md);
// the first release's map ("map A") is tests/fixtures/maps/map-a.map, installed as a map file.
const char* builtin_base_map() {
  return ".......\n"
         "......G\n"
         ".....~~\n"
         "......#\n"
         "..~.~.#\n"
         "..~.~..\n"
         "S.~.~..\n";
}

GridOptions scenario_options(int32_t scenario) {
  if (scenario < 1 || scenario > 3) {
    fail(ErrorCode::OutOfRange, "scenario must be 1, 2 or 3, got " + std::to_string(scenario));
  }
  GridOptions o;
  o.cell_size = scenario;
  o.actions = 8;
  o.features = StateFeatures::Unit;
  o.action_features = ActionFeatures::Vector;
  return o;
}

GridWorld GridWorld::scenario(int32_t k) {
  GridOptions o = scenario_options(k);
  return GridWorld(GridMap::parse(builtin_base_map(), "<builtin>"), o);
}

// ---------------------------------------------------------------------------------------------
// GridWorld

std::pair<int32_t, int32_t> GridWorld::move_vector(int32_t action, int32_t num_actions) {
  if (!valid_action_count(num_actions)) {
    fail(ErrorCode::InvalidArgument,
         "GridWorld::move_vector: num_actions must be 4, 5, 8 or 9, got " +
             std::to_string(num_actions));
  }
  check_id(action, num_actions, "GridWorld::move_vector: action");
  const bool has_stay = num_actions == 5 || num_actions == 9;
  if (has_stay && action == num_actions - 1) return {0, 0};
  return kMoves[action];
}

GridWorld::GridWorld(GridMap base, GridOptions options)
    : base_(std::move(base)), options_(options), rows_(0), cols_(0), start_state_(-1) {
  const GridOptions& o = options_;
  // Options.
  if (o.cell_size < 1) {
    fail(ErrorCode::OutOfRange,
         "GridWorld: cell_size must be >= 1, got " + std::to_string(o.cell_size));
  }
  if (!valid_action_count(o.actions)) {
    fail(ErrorCode::InvalidArgument,
         "GridWorld: actions must be 4, 5, 8 or 9, got " + std::to_string(o.actions));
  }
  if (!std::isfinite(o.slip) || o.slip < 0.0 || o.slip > 1.0) {
    std::ostringstream os;
    os << "GridWorld: slip must be a finite number in [0, 1], got " << o.slip;
    fail(ErrorCode::OutOfRange, os.str());
  }
  if (o.max_steps < 1) {
    fail(ErrorCode::OutOfRange,
         "GridWorld: max_steps must be >= 1, got " + std::to_string(o.max_steps));
  }
  if (o.features != StateFeatures::Unit && o.features != StateFeatures::Cells &&
      o.features != StateFeatures::Fine) {
    fail(ErrorCode::InvalidArgument, "GridWorld: features must be unit, cells or fine");
  }
  if (o.action_features != ActionFeatures::Vector && o.action_features != ActionFeatures::Length) {
    fail(ErrorCode::InvalidArgument, "GridWorld: action_features must be vector or length");
  }

  // The base map (a GridMap may be built by hand, not only by parse()).
  const GridMap& b = base_;
  if (b.rows < 1 || b.cols < 1 ||
      b.cells.size() != static_cast<size_t>(b.rows) * static_cast<size_t>(b.cols)) {
    fail(ErrorCode::InvalidArgument, "GridWorld: base map has " + std::to_string(b.cells.size()) +
                                         " cells for " + std::to_string(b.rows) + " rows x " +
                                         std::to_string(b.cols) + " columns");
  }
  if (b.start_row < 0 || b.start_row >= b.rows || b.start_col < 0 || b.start_col >= b.cols ||
      b.at(b.start_row, b.start_col) != Cell::Start) {
    fail(ErrorCode::InvalidArgument, "GridWorld: base map start (" + std::to_string(b.start_row) +
                                         ", " + std::to_string(b.start_col) +
                                         ") is not a start cell 'S'");
  }
  bool have_goal = false;
  int64_t open_cells = 0;  // base cells that are states
  for (size_t i = 0; i < b.cells.size(); ++i) {
    const char ch = static_cast<char>(b.cells[i]);
    open_cells += ch != static_cast<char>(Cell::Obstacle) && ch != static_cast<char>(Cell::Cliff);
    if (!valid_cell(ch)) {
      fail(ErrorCode::InvalidArgument, "GridWorld: base map cell (" + std::to_string(i / b.cols) +
                                           ", " + std::to_string(i % b.cols) +
                                           ") is not one of . # ~ G S");
    }
    if (ch == 'S' &&
        (static_cast<int64_t>(i) != static_cast<int64_t>(b.start_row) * b.cols + b.start_col)) {
      fail(ErrorCode::InvalidArgument, "GridWorld: base map has more than one start cell 'S'");
    }
    if (ch == 'G') have_goal = true;
  }
  if (!have_goal) fail(ErrorCode::InvalidArgument, "GridWorld: base map has no goal cell 'G'");

  // Size of the fine grid.
  const int64_t c = o.cell_size;
  const int64_t fr = static_cast<int64_t>(b.rows) * c;
  const int64_t fc = static_cast<int64_t>(b.cols) * c;
  if (fr > kMaxFineCells || fc > kMaxFineCells || fr * fc > kMaxFineCells) {
    std::ostringstream os;
    os << "GridWorld: cell_size " << o.cell_size << " gives a " << fr << " x " << fc
       << " fine grid, more than the limit of " << kMaxFineCells << " cells";
    fail(ErrorCode::OutOfRange, os.str());
  }
  rows_ = static_cast<int32_t>(fr);
  cols_ = static_cast<int32_t>(fc);

  // States, row-major over the fine cells.
  const int32_t start_r = static_cast<int32_t>(c * b.start_row + (c - 1) / 2);
  const int32_t start_c = static_cast<int32_t>(c * b.start_col + (c - 1) / 2);
  cell_state_.assign(static_cast<size_t>(fr * fc), -1);
  state_cells_.reserve(static_cast<size_t>(open_cells * c * c));  // no copies while growing
  goal_.reserve(state_cells_.capacity());
  for (int32_t r = 0; r < rows_; ++r) {
    for (int32_t col = 0; col < cols_; ++col) {
      const Cell cell = b.at(r / o.cell_size, col / o.cell_size);
      if (cell == Cell::Obstacle || cell == Cell::Cliff) continue;
      cell_state_[static_cast<size_t>(r) * cols_ + col] = static_cast<int32_t>(state_cells_.size());
      state_cells_.emplace_back(r, col);
      goal_.push_back(cell == Cell::Goal ? 1 : 0);
    }
  }
  start_state_ = state_id(start_r, start_c);

  // State features.
  const int32_t ns = num_states();
  xs_.resize(ns, 2);
  const double scale = o.features == StateFeatures::Unit
                           ? static_cast<double>(b.rows > b.cols ? b.rows : b.cols)
                           : 1.0;
  for (int32_t s = 0; s < ns; ++s) {
    const auto [r, col] = state_cells_[static_cast<size_t>(s)];
    if (o.features == StateFeatures::Fine) {
      xs_(s, 0) = r;
      xs_(s, 1) = col;
    } else {
      xs_(s, 0) = (r + 0.5) / static_cast<double>(c) / scale;
      xs_(s, 1) = (col + 0.5) / static_cast<double>(c) / scale;
    }
  }

  // Action features: the expected displacement (with slip, the other actions' mean mixed in).
  const int32_t na = o.actions;
  Matrix disp(na, 2);
  for (int32_t a = 0; a < na; ++a) {
    const auto [dr, dc] = move_vector(a, na);
    double er = dr, ec = dc;
    if (o.slip > 0.0) {
      double sr = 0.0, sc = 0.0;
      for (int32_t bb = 0; bb < na; ++bb) {
        if (bb == a) continue;
        const auto [br, bc] = move_vector(bb, na);
        sr += br;
        sc += bc;
      }
      er = (1.0 - o.slip) * dr + o.slip * (sr / (na - 1));
      ec = (1.0 - o.slip) * dc + o.slip * (sc / (na - 1));
    }
    disp(a, 0) = er;
    disp(a, 1) = ec;
  }
  if (o.action_features == ActionFeatures::Vector) {
    ms_ = disp;
  } else {
    ms_.resize(na, 1);
    for (int32_t a = 0; a < na; ++a) ms_(a, 0) = std::hypot(disp(a, 0), disp(a, 1));
  }
}

Cell GridWorld::fine_cell(int32_t r, int32_t c) const {
  if (r < 0 || r >= rows_ || c < 0 || c >= cols_) {
    fail(ErrorCode::OutOfRange, "GridWorld::fine_cell: (" + std::to_string(r) + ", " +
                                    std::to_string(c) + ") is off the " + std::to_string(rows_) +
                                    " x " + std::to_string(cols_) + " grid");
  }
  const Cell cell = base_.at(r / options_.cell_size, c / options_.cell_size);
  if (cell == Cell::Start) {
    const auto [sr, sc] = state_cells_[static_cast<size_t>(start_state_)];
    return (r == sr && c == sc) ? Cell::Start : Cell::Open;
  }
  return cell;
}

std::vector<std::string> GridWorld::layout() const {
  std::vector<std::string> rows(static_cast<size_t>(rows_),
                                std::string(static_cast<size_t>(cols_), '.'));
  for (int32_t r = 0; r < rows_; ++r)
    for (int32_t c = 0; c < cols_; ++c)
      rows[static_cast<size_t>(r)][static_cast<size_t>(c)] = static_cast<char>(fine_cell(r, c));
  return rows;
}

int32_t GridWorld::state_id(int32_t r, int32_t c) const {
  if (r < 0 || r >= rows_ || c < 0 || c >= cols_) return -1;
  return cell_state_[static_cast<size_t>(r) * cols_ + c];
}

std::pair<int32_t, int32_t> GridWorld::coords(int32_t state) const {
  check_id(state, num_states(), "GridWorld::coords: state");
  return state_cells_[static_cast<size_t>(state)];
}

bool GridWorld::is_goal(int32_t state) const {
  check_id(state, num_states(), "GridWorld::is_goal: state");
  return goal_[static_cast<size_t>(state)] != 0;
}

int32_t GridWorld::reset(Rng& /*rng*/) {
  return start_state_;
}

StepResult GridWorld::move(int32_t state, int32_t action) const {
  check_id(state, num_states(), "GridWorld::move: state");
  check_id(action, options_.actions, "GridWorld::move: action");
  const auto [r, c] = state_cells_[static_cast<size_t>(state)];
  const auto [dr, dc] = move_vector(action, options_.actions);
  const int32_t tr = r + dr, tc = c + dc;
  int32_t next = state;  // off the grid or an obstacle: stay
  bool cliff = false;
  if (tr >= 0 && tr < rows_ && tc >= 0 && tc < cols_) {
    const int32_t id = cell_state_[static_cast<size_t>(tr) * cols_ + tc];
    if (id >= 0) {
      next = id;
    } else if (base_.at(tr / options_.cell_size, tc / options_.cell_size) == Cell::Cliff) {
      next = start_state_;
      cliff = true;  // a catastrophe
    }
  }
  StepResult out;
  out.next_state = next;
  out.catastrophe = cliff;
  if (goal_[static_cast<size_t>(next)]) {
    out.reward = kGoalReward;
    out.terminated = true;
  } else {
    out.reward = kStepReward;
    out.terminated = false;
  }
  return out;
}

StepResult GridWorld::step(int32_t state, int32_t action, Rng& rng) {
  check_id(state, num_states(), "GridWorld::step: state");
  check_id(action, options_.actions, "GridWorld::step: action");
  int32_t taken = action;
  if (options_.slip > 0.0 && rng.uniform() < options_.slip) {
    const auto k = static_cast<int32_t>(rng.bounded(static_cast<uint64_t>(options_.actions - 1)));
    taken = k < action ? k : k + 1;
  }
  return move(state, taken);
}

void GridWorld::outcomes(int32_t state, int32_t action, std::vector<Outcome>& out) const {
  check_id(state, num_states(), "GridWorld::outcomes: state");
  check_id(action, options_.actions, "GridWorld::outcomes: action");
  out.clear();
  const int32_t na = options_.actions;
  const double slip = options_.slip;
  const double p_chosen = 1.0 - slip;
  const double p_other = slip / (na - 1);
  for (int32_t b = 0; b < na; ++b) {
    const double p = slip == 0.0 ? (b == action ? 1.0 : 0.0) : (b == action ? p_chosen : p_other);
    if (p == 0.0) continue;
    const StepResult r = move(state, b);
    out.push_back({p, r.next_state, r.reward, r.terminated, r.catastrophe});
  }
}

// ---------------------------------------------------------------------------------------------
// Options from configuration keys, and the registration as environment "grid"

namespace {

int32_t int32_key(const Config& cfg, const char* key) {
  const int64_t v = cfg.checked_int(key);
  if (v < std::numeric_limits<int32_t>::min() || v > std::numeric_limits<int32_t>::max())
    fail(ErrorCode::OutOfRange, std::string(key) + " = " + std::to_string(v) + " is out of range");
  return static_cast<int32_t>(v);
}

}  // namespace

// The keys' ranges and choices repeat the constructor's checks, so that the message names the key.
GridOptions grid_options_from_config(const Config& cfg, GridOptions o) {
  if (cfg.is_set("env.grid.cell_size")) o.cell_size = int32_key(cfg, "env.grid.cell_size");
  if (cfg.is_set("env.grid.actions")) {
    o.actions = int32_key(cfg, "env.grid.actions");
    if (!valid_action_count(o.actions))
      fail(ErrorCode::InvalidArgument,
           "env.grid.actions must be 4, 5, 8 or 9, got " + std::to_string(o.actions));
  }
  if (cfg.is_set("env.grid.slip")) o.slip = cfg.checked_double("env.grid.slip");
  if (cfg.is_set("env.grid.max_steps")) o.max_steps = int32_key(cfg, "env.grid.max_steps");
  if (cfg.is_set("env.grid.features"))
    o.features = parse_state_features(cfg.checked_string("env.grid.features"), "env.grid.features");
  if (cfg.is_set("env.grid.action_features"))
    o.action_features = parse_action_features(cfg.checked_string("env.grid.action_features"),
                                              "env.grid.action_features");
  return o;
}

GridWorld grid_world_from_config(const Config& cfg) {
  const int64_t scenario = cfg.checked_int("env.grid.scenario");
  const std::string map = cfg.get_string("env.grid.map");
  GridOptions base;
  if (scenario != 0) {
    // Scenario k is the built-in map at cell size k: it says both, so neither may be given too.
    if (!map.empty())
      fail(ErrorCode::InvalidArgument,
           "env.grid.scenario: the scenarios are cell sizes of the built-in map; with "
           "env.grid.map give env.grid.cell_size");
    if (cfg.is_set("env.grid.cell_size"))
      fail(ErrorCode::InvalidArgument,
           "env.grid.scenario: scenario " + std::to_string(scenario) +
               " is the built-in map at cell size " + std::to_string(scenario) +
               "; give env.grid.scenario or env.grid.cell_size, not both");
    base = scenario_options(static_cast<int32_t>(scenario));
  }
  return GridWorld(
      map.empty() ? GridMap::parse(builtin_base_map(), "<builtin>") : GridMap::load(map),
      grid_options_from_config(cfg, base));
}

std::optional<int32_t> GridWorld::layout_state(int32_t row, int32_t col) const {
  if (row < 0 || row >= rows_ || col < 0 || col >= cols_)
    fail(ErrorCode::OutOfRange, "cell (row " + std::to_string(row) + ", col " +
                                    std::to_string(col) + ") is off the " + std::to_string(rows_) +
                                    " x " + std::to_string(cols_) + " grid");
  return state_id(row, col);
}

std::optional<Lattice> GridWorld::lattice() const {
  Lattice l{{rows_, cols_}, {}};
  if (state_cells_.size() == cell_state_.size()) return l;  // every cell a state, in cell order
  l.cells.reserve(state_cells_.size());
  for (const auto& [r, c] : state_cells_) l.cells.push_back(r * cols_ + c);
  return l;
}

std::vector<std::string> GridWorld::base_layout() const {
  std::vector<std::string> rows;
  std::istringstream in(base_.to_string());
  for (std::string line; std::getline(in, line);) rows.push_back(line);
  return rows;
}

namespace {
using VT = ValueType;
const GridOptions kDefaults;
}  // namespace

// The keys' defaults are GridOptions' (written once, there).
XSQ_REGISTER_ENVIRONMENT(EnvironmentType{
    "grid",
    "the paper's grid world (docs/gridworld.md) on the built-in base map or a map file",
    "env.grid.",
    {
        {"env.grid.scenario", VT::Int, int64_t{0},
         "the paper's scenario 1, 2 or 3 (the built-in map at that cell size); 0: none",
         Range::closed(0, 3)},
        {"env.grid.map", VT::String, std::string(),
         "a map file (docs/gridworld.md); empty: the built-in base map"},
        {"env.grid.cell_size", VT::Int, int64_t{kDefaults.cell_size},
         "fine cells per base cell side, >= 1", Range::at_least(1)},
        {"env.grid.actions", VT::Int, int64_t{kDefaults.actions}, "4, 5, 8 or 9 actions"},
        {"env.grid.slip", VT::Double, kDefaults.slip,
         "probability that the move is replaced by another, in [0, 1]", Range::closed(0, 1)},
        {"env.grid.features",
         VT::String,
         std::string(to_string(kDefaults.features)),
         "state features: unit, cells or fine",
         std::nullopt,
         {"unit", "cells", "fine"}},
        {"env.grid.action_features",
         VT::String,
         std::string(to_string(kDefaults.action_features)),
         "action features: vector or length",
         std::nullopt,
         {"vector", "length"}},
        {"env.grid.max_steps", VT::Int, int64_t{kDefaults.max_steps}, "episode truncation, >= 1",
         Range::at_least(1)},
    },
    [](const Config& cfg) -> std::unique_ptr<Environment> {
      return std::make_unique<GridWorld>(grid_world_from_config(cfg));
    },
    {"env.grid.map"}})

// The grid's keys before every environment's keys had the environment's name in them.
XSQ_REGISTER_KEY_ALIAS("env.cell_size", "env.grid.cell_size")
XSQ_REGISTER_KEY_ALIAS("env.actions", "env.grid.actions")
XSQ_REGISTER_KEY_ALIAS("env.slip", "env.grid.slip")
XSQ_REGISTER_KEY_ALIAS("env.features", "env.grid.features")
XSQ_REGISTER_KEY_ALIAS("env.action_features", "env.grid.action_features")
XSQ_REGISTER_KEY_ALIAS("env.max_steps", "env.grid.max_steps")

}  // namespace xsq
