// The grid world of docs/gridworld.md: map parsing and its errors, scaling, dynamics, slip,
// features and option validation.
#include <gtest/gtest.h>

#include <cmath>
#include <limits>
#include <map>
#include <set>
#include <string>

#include "test_util.hpp"
#include "xsq/core/error.hpp"
#include "xsq/core/gridworld.hpp"
#include "xsq/core/rng.hpp"

namespace {
using xsq::test::error_of;
using xsq::test::map_a;
using xsq::test::map_a_scenario;

using xsq::ActionFeatures;
using xsq::Cell;
using xsq::Error;
using xsq::ErrorCode;
using xsq::GridMap;
using xsq::GridOptions;
using xsq::GridWorld;
using xsq::Rng;
using xsq::StateFeatures;

std::string parse_error(const std::string& text, const std::string& source = "<string>") {
  return error_of([&] { GridMap::parse(text, source); }, ErrorCode::Parse);
}

bool starts_with(const std::string& s, const std::string& prefix) {
  return s.compare(0, prefix.size(), prefix) == 0;
}

GridWorld make_world(const std::string& map, GridOptions o) {
  return GridWorld(GridMap::parse(map), o);
}

GridOptions opts(int32_t cell_size, int32_t actions = 8, double slip = 0.0) {
  GridOptions o;
  o.cell_size = cell_size;
  o.actions = actions;
  o.slip = slip;
  return o;
}

// ---------------------------------------------------------------------------------------------
// Map parsing

TEST(MapParse, BuiltinMap) {
  // Map B (docs/gridworld.md): start at the bottom-left corner, the goal on the right edge.
  const GridMap m = GridMap::parse(xsq::builtin_base_map());
  EXPECT_EQ(m.rows, 7);
  EXPECT_EQ(m.cols, 7);
  EXPECT_EQ(m.start_row, 6);
  EXPECT_EQ(m.start_col, 0);
  EXPECT_EQ(m.at(6, 0), Cell::Start);
  EXPECT_EQ(m.at(1, 6), Cell::Goal);
  EXPECT_EQ(m.at(2, 5), Cell::Cliff);
  EXPECT_EQ(m.at(3, 6), Cell::Obstacle);
  EXPECT_EQ(m.at(6, 2), Cell::Cliff);
  EXPECT_EQ(m.at(0, 0), Cell::Open);
  EXPECT_EQ(m.to_string(), std::string(xsq::builtin_base_map()));
}

TEST(MapParse, BuiltinMapIsSpecMap) {
  EXPECT_EQ(std::string(xsq::builtin_base_map()),
            ".......\n"
            "......G\n"
            ".....~~\n"
            "......#\n"
            "..~.~.#\n"
            "..~.~..\n"
            "S.~.~..\n");
  // The shipped map files: map-b.map is the built-in map, map-a.map the first release's.
  const std::string dir = std::string(XSQ_TEST_FIXTURES) + "/maps/";
  EXPECT_EQ(GridMap::load(dir + "map-b.map").to_string(), std::string(xsq::builtin_base_map()));
  EXPECT_EQ(map_a().to_string(),
            ".......\n"
            ".S.#...\n"
            "...#.~.\n"
            "...#.~G\n"
            ".....~.\n"
            "~~.....\n"
            "~~~....\n");
}

TEST(MapParse, AllCellTypesAndRoundTrip) {
  const GridMap m = GridMap::parse("S.#\n~G.");
  ASSERT_EQ(m.rows, 2);
  ASSERT_EQ(m.cols, 3);
  EXPECT_EQ(m.at(0, 0), Cell::Start);
  EXPECT_EQ(m.at(0, 1), Cell::Open);
  EXPECT_EQ(m.at(0, 2), Cell::Obstacle);
  EXPECT_EQ(m.at(1, 0), Cell::Cliff);
  EXPECT_EQ(m.at(1, 1), Cell::Goal);
  EXPECT_EQ(m.to_string(), "S.#\n~G.\n");
  const GridMap again = GridMap::parse(m.to_string());
  EXPECT_EQ(again.cells, m.cells);
  EXPECT_EQ(again.rows, m.rows);
  EXPECT_EQ(again.start_col, m.start_col);
}

TEST(MapParse, LineEndings) {
  const GridMap lf = GridMap::parse("S.G\n.#.\n");
  const GridMap none = GridMap::parse("S.G\n.#.");
  const GridMap crlf = GridMap::parse("S.G\r\n.#.\r\n");
  const GridMap crlf_none = GridMap::parse("S.G\r\n.#.");
  const GridMap blank_end = GridMap::parse("S.G\n.#.\n\n");
  for (const GridMap* m : {&none, &crlf, &crlf_none, &blank_end}) {
    EXPECT_EQ(m->rows, 2);
    EXPECT_EQ(m->cols, 3);
    EXPECT_EQ(m->cells, lf.cells);
  }
}

TEST(MapParse, EmptyMap) {
  for (const char* text : {"", "\n", "\r\n", "\n\n"}) {
    const std::string msg = parse_error(text);
    EXPECT_TRUE(starts_with(msg, "<string>: line 1, column 1")) << msg;
    EXPECT_CONTAINS(msg, "empty map");
  }
}

TEST(MapParse, RaggedShortRow) {
  const std::string msg = parse_error("S.G\n..\n...\n");
  EXPECT_TRUE(starts_with(msg, "<string>: line 2, column 3")) << msg;
  EXPECT_CONTAINS(msg, "ragged");
  EXPECT_CONTAINS(msg, "2 cells, expected 3");
}

TEST(MapParse, RaggedLongRow) {
  const std::string msg = parse_error("S.G\n...\n..#.\n");
  EXPECT_TRUE(starts_with(msg, "<string>: line 3, column 4")) << msg;
  EXPECT_CONTAINS(msg, "4 cells, expected 3");
  EXPECT_CONTAINS(msg, "'.'");
}

TEST(MapParse, EmptyLineInsideIsRagged) {
  const std::string msg = parse_error("S.G\n\n...\n");
  EXPECT_TRUE(starts_with(msg, "<string>: line 2, column 1")) << msg;
  EXPECT_CONTAINS(msg, "0 cells, expected 3");
}

TEST(MapParse, NoStart) {
  const std::string msg = parse_error("..G\n...\n");
  EXPECT_TRUE(starts_with(msg, "<string>: ")) << msg;
  EXPECT_CONTAINS(msg, "no start 'S'");
  EXPECT_CONTAINS(msg, "the 2 x 3 map");
}

TEST(MapParse, TwoStarts) {
  const std::string msg = parse_error("S.G\n...\n.S.\n");
  EXPECT_TRUE(starts_with(msg, "<string>: line 3, column 2")) << msg;
  EXPECT_CONTAINS(msg, "second start 'S'");
  EXPECT_CONTAINS(msg, "line 1, column 1");
}

TEST(MapParse, NoGoal) {
  const std::string msg = parse_error("S..\n.#.\n");
  EXPECT_TRUE(starts_with(msg, "<string>: ")) << msg;
  EXPECT_CONTAINS(msg, "no goal 'G'");
}

TEST(MapParse, UnknownPrintableCharacter) {
  const std::string msg = parse_error("S.G\n.x.\n");
  EXPECT_TRUE(starts_with(msg, "<string>: line 2, column 2")) << msg;
  EXPECT_CONTAINS(msg, "unknown character 'x'");
  const std::string space = parse_error("S G\n");
  EXPECT_TRUE(starts_with(space, "<string>: line 1, column 2")) << space;
  EXPECT_CONTAINS(space, "' '");
}

TEST(MapParse, UnknownUnprintableCharacter) {
  const std::string tab = parse_error("S.G\n..\t\n");
  EXPECT_TRUE(starts_with(tab, "<string>: line 2, column 3")) << tab;
  EXPECT_CONTAINS(tab, "code 9 (0x09)");
  const std::string cr = parse_error("S\r.G\n");  // a '\r' not before '\n' is a character
  EXPECT_TRUE(starts_with(cr, "<string>: line 1, column 2")) << cr;
  EXPECT_CONTAINS(cr, "code 13");
  const std::string high = parse_error("S.G\n.\xC3\xA9\n");
  EXPECT_TRUE(starts_with(high, "<string>: line 2, column 2")) << high;
  EXPECT_CONTAINS(high, "code 195 (0xC3)");
  const std::string nul = parse_error(std::string("S.G\n.\0.\n", 8));
  EXPECT_TRUE(starts_with(nul, "<string>: line 2, column 2")) << nul;
  EXPECT_CONTAINS(nul, "code 0 (0x00)");
}

TEST(MapParse, SourceStartsTheMessage) {
  const std::string msg = parse_error("S.G\n.?.\n", "maps/my.map");
  EXPECT_TRUE(starts_with(msg, "maps/my.map: line 2, column 2")) << msg;
  EXPECT_CONTAINS(msg, "'?'");
}

TEST(MapLoad, FixtureFile) {
  const GridMap m = GridMap::load(std::string(XSQ_TEST_FIXTURES) + "/maps/corridor.map");
  EXPECT_EQ(m.rows, 2);
  EXPECT_EQ(m.cols, 3);
  EXPECT_EQ(m.at(0, 1), Cell::Cliff);
  EXPECT_EQ(m.to_string(), "S~G\n...\n");
}

TEST(MapLoad, ParseErrorNamesPath) {
  const std::string path = std::string(XSQ_TEST_FIXTURES) + "/maps/two_starts.map";
  const std::string msg = error_of([&] { GridMap::load(path); }, ErrorCode::Parse);
  EXPECT_TRUE(starts_with(msg, path + ": line 3, column 2")) << msg;
  EXPECT_CONTAINS(msg, "line 1, column 2");
}

TEST(MapLoad, MissingFileIsIo) {
  const std::string path = std::string(XSQ_TEST_FIXTURES) + "/maps/does_not_exist.map";
  const std::string msg = error_of([&] { GridMap::load(path); }, ErrorCode::Io);
  EXPECT_CONTAINS(msg, path);
}

TEST(MapLoad, DirectoryIsIo) {
  const std::string path = std::string(XSQ_TEST_FIXTURES) + "/maps";
  const std::string msg = error_of([&] { GridMap::load(path); }, ErrorCode::Io);
  EXPECT_CONTAINS(msg, path);
}

// ---------------------------------------------------------------------------------------------
// Feature-reading names

TEST(GridFeatureNames, ParseAndPrint) {
  EXPECT_EQ(xsq::parse_state_features("unit", "k"), StateFeatures::Unit);
  EXPECT_EQ(xsq::parse_state_features("cells", "k"), StateFeatures::Cells);
  EXPECT_EQ(xsq::parse_state_features("fine", "k"), StateFeatures::Fine);
  EXPECT_EQ(xsq::parse_action_features("vector", "k"), ActionFeatures::Vector);
  EXPECT_EQ(xsq::parse_action_features("length", "k"), ActionFeatures::Length);
  for (auto f : {StateFeatures::Unit, StateFeatures::Cells, StateFeatures::Fine}) {
    EXPECT_EQ(xsq::parse_state_features(xsq::to_string(f), "k"), f);
  }
  for (auto f : {ActionFeatures::Vector, ActionFeatures::Length}) {
    EXPECT_EQ(xsq::parse_action_features(xsq::to_string(f), "k"), f);
  }
}

TEST(GridFeatureNames, UnknownNamesKeyAndChoices) {
  const std::string s = error_of([] { xsq::parse_state_features("Unit", "env.state_features"); },
                                 ErrorCode::InvalidArgument);
  EXPECT_CONTAINS(s, "env.state_features");
  EXPECT_CONTAINS(s, "'Unit'");
  EXPECT_CONTAINS(s, "unit, cells, fine");
  const std::string a = error_of([] { xsq::parse_action_features("", "env.grid.action_features"); },
                                 ErrorCode::InvalidArgument);
  EXPECT_CONTAINS(a, "env.grid.action_features");
  EXPECT_CONTAINS(a, "vector, length");
}

// ---------------------------------------------------------------------------------------------
// Scenarios and scaling

TEST(GridScenario, Options) {
  for (int32_t k = 1; k <= 3; ++k) {
    const GridOptions o = xsq::scenario_options(k);
    EXPECT_EQ(o.cell_size, k);
    EXPECT_EQ(o.actions, 8);
    EXPECT_EQ(o.features, StateFeatures::Unit);
    EXPECT_EQ(o.action_features, ActionFeatures::Vector);
    EXPECT_EQ(o.slip, 0.0);
    EXPECT_EQ(o.max_steps, 200);
  }
  for (int32_t k : {0, 4, -1}) {
    const std::string msg = error_of([&] { xsq::scenario_options(k); }, ErrorCode::OutOfRange);
    EXPECT_CONTAINS(msg, "scenario");
    const std::string msg2 = error_of([&] { GridWorld::scenario(k); }, ErrorCode::OutOfRange);
    EXPECT_CONTAINS(msg2, "scenario");
  }
}

TEST(GridScenario, StateCounts) {
  const int32_t expected[] = {39, 156, 351};  // map B: 49 cells less 10 cliffs/obstacles, times k^2
  const int32_t map_a_states[] = {38, 152, 342};
  for (int32_t k = 1; k <= 3; ++k) {
    EXPECT_EQ(map_a_scenario(k).num_states(), map_a_states[k - 1]) << "map A, scenario " << k;
    const GridWorld w = GridWorld::scenario(k);
    EXPECT_EQ(w.num_states(), expected[k - 1]) << "scenario " << k;
    EXPECT_EQ(w.num_actions(), 8);
    EXPECT_EQ(w.rows(), 7 * k);
    EXPECT_EQ(w.cols(), 7 * k);
    EXPECT_EQ(w.max_steps(), 200);
    EXPECT_EQ(w.state_features().rows(), expected[k - 1]);
    EXPECT_EQ(w.state_features().cols(), 2);
    EXPECT_EQ(w.action_features().rows(), 8);
    EXPECT_EQ(w.action_features().cols(), 2);
  }
}

TEST(GridScaling, StartCell) {
  // (c*r_S + (c-1)/2, c*col_S + (c-1)/2) with the start at base (1, 1).
  const std::pair<int32_t, int32_t> expected[] = {{1, 1}, {2, 2}, {4, 4}};
  for (int32_t k = 1; k <= 3; ++k) {
    const GridWorld w = map_a_scenario(k);
    EXPECT_EQ(w.coords(w.start_state()), expected[k - 1]) << "scenario " << k;
    EXPECT_EQ(w.fine_cell(expected[k - 1].first, expected[k - 1].second), Cell::Start);
  }
  // Non-square, start not at the origin, c = 4: (4*2 + 1, 4*3 + 1).
  const GridWorld w = make_world("G...\n....\n...S\n", opts(4));
  EXPECT_EQ(w.coords(w.start_state()), std::make_pair(9, 13));
}

TEST(GridScaling, OnlyOneStartFineCell) {
  for (int32_t k = 1; k <= 3; ++k) {
    const GridWorld w = map_a_scenario(k);
    int32_t starts = 0, opens_in_base_start = 0;
    for (int32_t r = 0; r < w.rows(); ++r) {
      for (int32_t c = 0; c < w.cols(); ++c) {
        if (w.fine_cell(r, c) == Cell::Start) ++starts;
        if (r / k == 1 && c / k == 1) {
          if (w.fine_cell(r, c) == Cell::Open) ++opens_in_base_start;
          EXPECT_GE(w.state_id(r, c), 0);
        }
      }
    }
    EXPECT_EQ(starts, 1);
    EXPECT_EQ(opens_in_base_start, k * k - 1);
  }
}

TEST(GridScaling, FineCellsKeepTheirType) {
  const GridWorld w = map_a_scenario(3);
  const GridMap& b = w.base();
  for (int32_t r = 0; r < w.rows(); ++r) {
    for (int32_t c = 0; c < w.cols(); ++c) {
      const Cell base = b.at(r / 3, c / 3);
      const Cell fine = w.fine_cell(r, c);
      if (base == Cell::Start) {
        EXPECT_TRUE(fine == Cell::Start || fine == Cell::Open);
      } else {
        EXPECT_EQ(fine, base) << r << "," << c;
      }
    }
  }
  EXPECT_THROW(w.fine_cell(-1, 0), Error);
  EXPECT_THROW(w.fine_cell(0, 21), Error);
}

TEST(GridScaling, GoalCells) {
  for (int32_t k = 1; k <= 3; ++k) {
    const GridWorld w = map_a_scenario(k);
    std::set<std::pair<int32_t, int32_t>> goals;
    for (int32_t s = 0; s < w.num_states(); ++s) {
      if (w.is_goal(s)) goals.insert(w.coords(s));
    }
    std::set<std::pair<int32_t, int32_t>> expected;  // base goal (3, 6)
    for (int32_t r = 3 * k; r < 4 * k; ++r) {
      for (int32_t c = 6 * k; c < 7 * k; ++c) expected.insert({r, c});
    }
    EXPECT_EQ(goals, expected) << "scenario " << k;
  }
}

TEST(GridStates, IdCoordsRoundTripRowMajor) {
  for (int32_t k = 1; k <= 3; ++k) {
    const GridWorld w = map_a_scenario(k);
    std::pair<int32_t, int32_t> prev{-1, -1};
    for (int32_t s = 0; s < w.num_states(); ++s) {
      const auto rc = w.coords(s);
      EXPECT_EQ(w.state_id(rc.first, rc.second), s);
      EXPECT_LT(prev, rc);  // row-major order
      prev = rc;
    }
    int32_t count = 0;
    for (int32_t r = 0; r < w.rows(); ++r) {
      for (int32_t c = 0; c < w.cols(); ++c) {
        const Cell cell = w.fine_cell(r, c);
        const bool is_state = cell != Cell::Obstacle && cell != Cell::Cliff;
        EXPECT_EQ(w.state_id(r, c) >= 0, is_state) << r << "," << c;
        count += is_state;
      }
    }
    EXPECT_EQ(count, w.num_states());
    EXPECT_EQ(w.state_id(-1, 0), -1);
    EXPECT_EQ(w.state_id(0, -1), -1);
    EXPECT_EQ(w.state_id(w.rows(), 0), -1);
    EXPECT_EQ(w.state_id(0, w.cols()), -1);
  }
  const GridWorld w = map_a_scenario(1);
  EXPECT_EQ(w.state_id(1, 3), -1);  // obstacle
  EXPECT_EQ(w.state_id(2, 5), -1);  // cliff
  EXPECT_EQ(w.state_id(0, 0), 0);
  EXPECT_EQ(w.state_id(1, 4), 10);  // row 0 has 7 states, row 1 has (1,0),(1,1),(1,2)
  const std::string msg = error_of([&] { w.coords(38); }, ErrorCode::OutOfRange);
  EXPECT_CONTAINS(msg, "38");
  EXPECT_THROW(w.coords(-1), Error);
  EXPECT_THROW(w.is_goal(38), Error);
}

// ---------------------------------------------------------------------------------------------
// Actions and dynamics

TEST(GridActions, MoveVectors) {
  using P = std::pair<int32_t, int32_t>;
  const P eight[] = {{-1, 0}, {0, 1}, {1, 0}, {0, -1}, {-1, 1}, {1, 1}, {1, -1}, {-1, -1}};
  for (int32_t n : {4, 5, 8, 9}) {
    const int32_t moves = (n == 5 || n == 9) ? n - 1 : n;
    for (int32_t a = 0; a < moves; ++a) EXPECT_EQ(GridWorld::move_vector(a, n), eight[a]);
    if (moves != n) {
      EXPECT_EQ(GridWorld::move_vector(n - 1, n), P(0, 0));
    }
    EXPECT_THROW(GridWorld::move_vector(n, n), Error);
    EXPECT_THROW(GridWorld::move_vector(-1, n), Error);
  }
  EXPECT_EQ(GridWorld::move_vector(4), P(-1, 1));  // default: the 9-action ids
  EXPECT_EQ(GridWorld::move_vector(8), P(0, 0));
  EXPECT_THROW(GridWorld::move_vector(0, 6), Error);
}

TEST(GridActions, ActionCounts) {
  for (int32_t n : {4, 5, 8, 9}) {
    const GridWorld w(map_a(), opts(1, n));
    EXPECT_EQ(w.num_actions(), n);
    EXPECT_EQ(w.action_features().rows(), n);
    // From the start (1,1), every action with a non-zero move reaches a distinct open neighbour.
    std::set<int32_t> next;
    for (int32_t a = 0; a < n; ++a) next.insert(w.move(w.start_state(), a).next_state);
    EXPECT_EQ(static_cast<int32_t>(next.size()), n);
    EXPECT_THROW(w.move(w.start_state(), n), Error);
  }
}

TEST(GridDynamics, DirectionsNorthIsRowMinusOne) {
  const GridWorld w = map_a_scenario(1);
  const int32_t s = w.start_state();                                   // (1, 1)
  EXPECT_EQ(w.coords(w.move(s, 0).next_state), std::make_pair(0, 1));  // N
  EXPECT_EQ(w.coords(w.move(s, 1).next_state), std::make_pair(1, 2));  // E
  EXPECT_EQ(w.coords(w.move(s, 2).next_state), std::make_pair(2, 1));  // S
  EXPECT_EQ(w.coords(w.move(s, 3).next_state), std::make_pair(1, 0));  // W
  EXPECT_EQ(w.coords(w.move(s, 4).next_state), std::make_pair(0, 2));  // NE
  EXPECT_EQ(w.coords(w.move(s, 5).next_state), std::make_pair(2, 2));  // SE
  EXPECT_EQ(w.coords(w.move(s, 6).next_state), std::make_pair(2, 0));  // SW
  EXPECT_EQ(w.coords(w.move(s, 7).next_state), std::make_pair(0, 0));  // NW
}

TEST(GridDynamics, StepRewardOnOrdinaryMove) {
  const GridWorld w = map_a_scenario(1);
  const auto r = w.move(w.start_state(), 1);
  EXPECT_EQ(r.reward, -1.0);
  EXPECT_FALSE(r.terminated);
}

TEST(GridDynamics, StayAtTheEdge) {
  const GridWorld w = map_a_scenario(1);
  const int32_t corner = w.state_id(0, 0);
  for (int32_t a : {0, 3, 7, 4, 6}) {  // N, W, NW, NE, SW leave the grid
    const auto r = w.move(corner, a);
    EXPECT_EQ(r.next_state, corner) << a;
    EXPECT_EQ(r.reward, -1.0);
    EXPECT_FALSE(r.terminated);
  }
  const int32_t bottom_right = w.state_id(6, 6);
  for (int32_t a : {1, 2, 5}) EXPECT_EQ(w.move(bottom_right, a).next_state, bottom_right);
}

TEST(GridDynamics, StayOnObstacle) {
  const GridWorld w = map_a_scenario(1);
  const int32_t s = w.state_id(1, 2);
  for (int32_t a : {1, 5}) {  // E -> (1,3) '#', SE -> (2,3) '#'
    const auto r = w.move(s, a);
    EXPECT_EQ(r.next_state, s);
    EXPECT_EQ(r.reward, -1.0);
    EXPECT_FALSE(r.terminated);
  }
}

TEST(GridDynamics, CliffSendsToStart) {
  for (int32_t k = 1; k <= 3; ++k) {
    const GridWorld w = map_a_scenario(k);
    // The fine cell just west of the base cliff (2, 5), moving east.
    const int32_t s = w.state_id(2 * k, 5 * k - 1);
    ASSERT_GE(s, 0);
    const auto r = w.move(s, 1);
    EXPECT_EQ(r.next_state, w.start_state());
    EXPECT_EQ(r.reward, -1.0);
    EXPECT_FALSE(r.terminated);
  }
  const GridWorld w = map_a_scenario(1);
  const auto r = w.move(w.state_id(4, 2), 6);  // SW -> (5, 1) '~'
  EXPECT_EQ(r.next_state, w.start_state());
}

TEST(GridDynamics, EnteringGoal) {
  const GridWorld w = map_a_scenario(1);
  const int32_t goal = w.state_id(3, 6);
  ASSERT_TRUE(w.is_goal(goal));
  for (auto [s, a] : {std::make_pair(w.state_id(2, 6), 2), std::make_pair(w.state_id(4, 6), 0)}) {
    const auto r = w.move(s, a);
    EXPECT_EQ(r.next_state, goal);
    EXPECT_EQ(r.reward, 100.0);
    EXPECT_TRUE(r.terminated);
  }
  EXPECT_FALSE(w.is_goal(w.state_id(2, 6)));
  EXPECT_FALSE(w.is_goal(w.start_state()));
}

TEST(GridDynamics, SteppingFromGoalIsLikeAnyState) {
  // Documented: reward and termination depend on the state the step ends in.
  const GridWorld w(map_a(), opts(1, 9));
  const int32_t goal = w.state_id(3, 6);
  const auto out = w.move(goal, 0);  // N -> (2, 6), an open cell
  EXPECT_EQ(out.next_state, w.state_id(2, 6));
  EXPECT_EQ(out.reward, -1.0);
  EXPECT_FALSE(out.terminated);
  const auto blocked = w.move(goal, 1);  // E is off the grid: stays in the goal
  EXPECT_EQ(blocked.next_state, goal);
  EXPECT_EQ(blocked.reward, 100.0);
  EXPECT_TRUE(blocked.terminated);
  const auto cliff = w.move(goal, 3);  // W -> (3, 5) '~'
  EXPECT_EQ(cliff.next_state, w.start_state());
  EXPECT_EQ(cliff.reward, -1.0);
  const auto stay = w.move(goal, 8);
  EXPECT_EQ(stay.next_state, goal);
  EXPECT_TRUE(stay.terminated);
}

TEST(GridDynamics, StayAction) {
  for (int32_t n : {5, 9}) {
    const GridWorld w(map_a(), opts(2, n));
    const auto r = w.move(w.start_state(), n - 1);
    EXPECT_EQ(r.next_state, w.start_state());
    EXPECT_EQ(r.reward, -1.0);
    EXPECT_FALSE(r.terminated);
  }
}

TEST(GridDynamics, ScaledMovesAreOneFineCell) {
  const GridWorld w = map_a_scenario(3);
  const int32_t s = w.start_state();  // (4, 4)
  EXPECT_EQ(w.coords(w.move(s, 1).next_state), std::make_pair(4, 5));
  EXPECT_EQ(w.coords(w.move(s, 5).next_state), std::make_pair(5, 5));
  // (3*1 + 2, 3*3 - 1) = (5, 8) moving east hits the wall at column 9.
  const int32_t wall = w.state_id(5, 8);
  EXPECT_EQ(w.move(wall, 1).next_state, wall);
}

TEST(GridDynamics, ResetDrawsNothingAndStepIsValidated) {
  GridWorld w = map_a_scenario(2);
  Rng a(42), b(42);
  EXPECT_EQ(w.reset(a), w.start_state());
  EXPECT_EQ(a.next_u64(), b.next_u64());
  Rng rng(1);
  EXPECT_CONTAINS(error_of([&] { w.step(w.num_states(), 0, rng); }, ErrorCode::OutOfRange),
                  "state");
  EXPECT_CONTAINS(error_of([&] { w.step(0, 8, rng); }, ErrorCode::OutOfRange), "action");
  EXPECT_CONTAINS(error_of([&] { w.step(0, -1, rng); }, ErrorCode::OutOfRange), "action");
  EXPECT_CONTAINS(error_of([&] { w.move(-1, 0); }, ErrorCode::OutOfRange), "state");
}

TEST(GridDynamics, StepWithoutSlipDrawsNothing) {
  GridWorld w = map_a_scenario(1);
  Rng a(7), b(7);
  for (int32_t a_id = 0; a_id < 8; ++a_id) {
    const auto r = w.step(w.start_state(), a_id, a);
    EXPECT_EQ(r.next_state, w.move(w.start_state(), a_id).next_state);
  }
  EXPECT_EQ(a.next_u64(), b.next_u64());
}

// ---------------------------------------------------------------------------------------------
// Slip

TEST(GridSlip, DrawOrder) {
  // One uniform() for the slip test, then bounded(A - 1) among the other actions.
  const double slip = 0.4;
  GridWorld w(map_a(), opts(1, 8, slip));
  Rng rng(123), mirror(123);
  const int32_t s = w.start_state();
  int32_t slipped = 0;
  for (int32_t i = 0; i < 2000; ++i) {
    const int32_t action = i % 8;
    int32_t taken = action;
    if (mirror.uniform() < slip) {
      const auto k = static_cast<int32_t>(mirror.bounded(7));
      taken = k < action ? k : k + 1;
      ++slipped;
    }
    const auto r = w.step(s, action, rng);
    ASSERT_EQ(r.next_state, w.move(s, taken).next_state) << i;
  }
  EXPECT_EQ(rng.next_u64(), mirror.next_u64());
  EXPECT_GT(slipped, 0);
}

TEST(GridSlip, Frequencies) {
  // From the start (1, 1) the 8 moves reach 8 distinct cells; the chosen one (N) should occur with
  // probability 0.7 and each of the 7 others with 0.3 / 7.
  const double slip = 0.3;
  const int32_t n = 100000;
  GridWorld w(map_a(), opts(1, 8, slip));
  const int32_t s = w.start_state();
  std::map<int32_t, int32_t> direction_of;
  for (int32_t a = 0; a < 8; ++a) direction_of[w.move(s, a).next_state] = a;
  ASSERT_EQ(direction_of.size(), 8u);
  int32_t counts[8] = {0};
  Rng rng(2024);
  for (int32_t i = 0; i < n; ++i) ++counts[direction_of.at(w.step(s, 0, rng).next_state)];
  // 5 standard deviations: sqrt(n p (1-p)) = 145 for p = 0.7 and 64 for p = 0.3/7.
  EXPECT_NEAR(counts[0], 0.7 * n, 725.0);
  for (int32_t a = 1; a < 8; ++a) EXPECT_NEAR(counts[a], 0.3 / 7 * n, 320.0) << "action " << a;
  // The other actions are equally likely: chi-square with 6 degrees of freedom, p = 0.0001 -> 27.9.
  double mean = 0.0;
  for (int32_t a = 1; a < 8; ++a) mean += counts[a];
  mean /= 7.0;
  double chi2 = 0.0;
  for (int32_t a = 1; a < 8; ++a) chi2 += (counts[a] - mean) * (counts[a] - mean) / mean;
  EXPECT_LT(chi2, 27.9);
}

TEST(GridSlip, SlipOneNeverTakesTheChosenAction) {
  GridWorld w(map_a(), opts(1, 4, 1.0));
  const int32_t s = w.start_state();
  const int32_t north = w.move(s, 0).next_state;
  Rng rng(9);
  std::set<int32_t> seen;
  for (int32_t i = 0; i < 1000; ++i) {
    const int32_t next = w.step(s, 0, rng).next_state;
    EXPECT_NE(next, north);
    seen.insert(next);
  }
  EXPECT_EQ(seen.size(), 3u);
}

TEST(GridSlip, DeterministicGivenTheRng) {
  GridWorld w(map_a(), opts(2, 8, 0.25));
  Rng a(77), b(77);
  int32_t sa = w.reset(a), sb = w.reset(b);
  for (int32_t i = 0; i < 500; ++i) {
    const auto ra = w.step(sa, i % 8, a);
    const auto rb = w.step(sb, i % 8, b);
    ASSERT_EQ(ra.next_state, rb.next_state);
    ASSERT_EQ(ra.reward, rb.reward);
    sa = ra.terminated ? w.reset(a) : ra.next_state;
    sb = rb.terminated ? w.reset(b) : rb.next_state;
  }
}

// ---------------------------------------------------------------------------------------------
// Features

TEST(GridFeatures, StateFeaturesUnitCellsFine) {
  GridOptions o = opts(2);
  o.features = StateFeatures::Unit;
  const GridWorld unit(map_a(), o);
  o.features = StateFeatures::Cells;
  const GridWorld cells(map_a(), o);
  o.features = StateFeatures::Fine;
  const GridWorld fine(map_a(), o);
  const int32_t s0 = 0;                    // fine (0, 0)
  const int32_t st = unit.start_state();   // fine (2, 2)
  const int32_t g = unit.state_id(7, 13);  // a fine goal cell
  EXPECT_NEAR(unit.state_features()(s0, 0), 0.25 / 7, 1e-15);
  EXPECT_NEAR(unit.state_features()(s0, 1), 0.25 / 7, 1e-15);
  EXPECT_NEAR(unit.state_features()(st, 0), 1.25 / 7, 1e-15);
  EXPECT_NEAR(unit.state_features()(g, 0), 3.75 / 7, 1e-15);
  EXPECT_NEAR(unit.state_features()(g, 1), 6.75 / 7, 1e-15);
  EXPECT_DOUBLE_EQ(cells.state_features()(s0, 0), 0.25);
  EXPECT_DOUBLE_EQ(cells.state_features()(st, 1), 1.25);
  EXPECT_DOUBLE_EQ(cells.state_features()(g, 0), 3.75);
  EXPECT_DOUBLE_EQ(cells.state_features()(g, 1), 6.75);
  EXPECT_EQ(fine.state_features()(st, 0), 2.0);
  EXPECT_EQ(fine.state_features()(st, 1), 2.0);
  EXPECT_EQ(fine.state_features()(g, 0), 7.0);
  EXPECT_EQ(fine.state_features()(g, 1), 13.0);
}

TEST(GridFeatures, CellsAtCellSizeThreeCentreTheBaseCell) {
  GridOptions o = opts(3);
  o.features = StateFeatures::Cells;
  const GridWorld w(map_a(), o);
  const int32_t st = w.start_state();  // (4, 4): the centre of base cell (1, 1)
  EXPECT_DOUBLE_EQ(w.state_features()(st, 0), 1.5);
  EXPECT_DOUBLE_EQ(w.state_features()(st, 1), 1.5);
}

TEST(GridFeatures, UnitUsesTheLongerSide) {
  GridOptions o = opts(1);
  const GridWorld w = make_world("S..G\n....\n", o);  // 2 x 4: divide by 4
  const int32_t s = w.state_id(1, 3);
  EXPECT_DOUBLE_EQ(w.state_features()(s, 0), 1.5 / 4);
  EXPECT_DOUBLE_EQ(w.state_features()(s, 1), 3.5 / 4);
  const GridWorld tall = make_world("S.\n..\n..\n.G\n..\n", o);  // 5 x 2: divide by 5
  const int32_t t = tall.state_id(3, 1);
  EXPECT_DOUBLE_EQ(tall.state_features()(t, 0), 3.5 / 5);
  EXPECT_DOUBLE_EQ(tall.state_features()(t, 1), 1.5 / 5);
}

TEST(GridFeatures, ActionVectorsWithoutSlip) {
  const GridWorld w = map_a_scenario(1);
  const auto& m = w.action_features();
  ASSERT_EQ(m.cols(), 2);
  EXPECT_EQ(m(0, 0), -1.0);
  EXPECT_EQ(m(0, 1), 0.0);
  EXPECT_EQ(m(1, 0), 0.0);
  EXPECT_EQ(m(1, 1), 1.0);
  EXPECT_EQ(m(5, 0), 1.0);
  EXPECT_EQ(m(5, 1), 1.0);
  EXPECT_EQ(m(7, 0), -1.0);
  EXPECT_EQ(m(7, 1), -1.0);
  // The paper's delta_a = 1.4 reading: N and NE are 1 apart, N and E sqrt(2).
  EXPECT_NEAR((m.row(0) - m.row(4)).norm(), 1.0, 1e-15);
  EXPECT_NEAR((m.row(0) - m.row(1)).norm(), std::sqrt(2.0), 1e-15);
}

TEST(GridFeatures, ActionVectorsWithSlip) {
  // 8 actions, slip 0.3: N -> 0.7*(-1, 0) + 0.3*mean(others); the others sum to (1, 0), so
  // (-0.7 + 0.3/7, 0) = (-0.657142857..., 0).
  const GridWorld w(map_a(), opts(1, 8, 0.3));
  const auto& m = w.action_features();
  EXPECT_NEAR(m(0, 0), -0.7 + 0.3 / 7, 1e-15);
  EXPECT_NEAR(m(0, 1), 0.0, 1e-15);
  EXPECT_NEAR(m(4, 0), -0.657142857142857, 1e-14);  // NE
  EXPECT_NEAR(m(4, 1), 0.657142857142857, 1e-14);
  // 5 actions, slip 0.2: N -> 0.8*(-1, 0) + 0.2*((0,1)+(1,0)+(0,-1)+(0,0))/4 = (-0.75, 0);
  // stay -> 0.2 * mean of the 4 moves = (0, 0).
  const GridWorld five(map_a(), opts(1, 5, 0.2));
  EXPECT_NEAR(five.action_features()(0, 0), -0.75, 1e-15);
  EXPECT_NEAR(five.action_features()(0, 1), 0.0, 1e-15);
  EXPECT_NEAR(five.action_features()(2, 0), 0.75, 1e-15);
  EXPECT_NEAR(five.action_features()(4, 0), 0.0, 1e-15);
  EXPECT_NEAR(five.action_features()(4, 1), 0.0, 1e-15);
}

TEST(GridFeatures, ActionLengths) {
  GridOptions o = opts(1, 8);
  o.action_features = ActionFeatures::Length;
  const GridWorld w(map_a(), o);
  ASSERT_EQ(w.action_features().cols(), 1);
  EXPECT_DOUBLE_EQ(w.action_features()(0, 0), 1.0);
  EXPECT_DOUBLE_EQ(w.action_features()(3, 0), 1.0);
  EXPECT_DOUBLE_EQ(w.action_features()(5, 0), std::sqrt(2.0));
  o.slip = 0.3;
  const GridWorld s(map_a(), o);
  EXPECT_NEAR(s.action_features()(0, 0), 0.657142857142857, 1e-14);
  EXPECT_NEAR(s.action_features()(6, 0), 0.657142857142857 * std::sqrt(2.0), 1e-14);
  o.slip = 0.0;
  o.actions = 9;
  const GridWorld nine(map_a(), o);
  EXPECT_EQ(nine.action_features()(8, 0), 0.0);
}

// ---------------------------------------------------------------------------------------------
// Option validation

TEST(GridOptionsCheck, CellSize) {
  const GridMap m = map_a();
  for (int32_t c : {0, -1, std::numeric_limits<int32_t>::min()}) {
    EXPECT_CONTAINS(error_of([&] { GridWorld(m, opts(c)); }, ErrorCode::OutOfRange), "cell_size");
  }
  for (int32_t c : {1011, 100000, std::numeric_limits<int32_t>::max()}) {  // 7077^2 > 5e7
    EXPECT_CONTAINS(error_of([&] { GridWorld(m, opts(c)); }, ErrorCode::OutOfRange), "cell_size");
  }
  EXPECT_NO_THROW(GridWorld(GridMap::parse("SG"), opts(1000)));  // 1000 x 2000 fine cells
}

TEST(GridOptionsCheck, Actions) {
  const GridMap m = map_a();
  for (int32_t a : {0, 3, 6, 7, 10, -4}) {
    const std::string msg = error_of([&] { GridWorld(m, opts(1, a)); }, ErrorCode::InvalidArgument);
    EXPECT_CONTAINS(msg, "actions");
    EXPECT_CONTAINS(msg, std::to_string(a));
  }
}

TEST(GridOptionsCheck, Slip) {
  const GridMap m = map_a();
  for (double s : {-0.01, 1.01, std::numeric_limits<double>::quiet_NaN(),
                   std::numeric_limits<double>::infinity()}) {
    EXPECT_CONTAINS(error_of([&] { GridWorld(m, opts(1, 8, s)); }, ErrorCode::OutOfRange), "slip");
  }
  EXPECT_NO_THROW(GridWorld(m, opts(1, 8, 0.0)));
  EXPECT_NO_THROW(GridWorld(m, opts(1, 8, 1.0)));
}

TEST(GridOptionsCheck, MaxSteps) {
  const GridMap m = map_a();
  GridOptions o = opts(1);
  o.max_steps = 0;
  EXPECT_CONTAINS(error_of([&] { GridWorld(m, o); }, ErrorCode::OutOfRange), "max_steps");
  o.max_steps = 1;
  EXPECT_EQ(GridWorld(m, o).max_steps(), 1);
  o.max_steps = 1000;
  EXPECT_EQ(GridWorld(m, o).max_steps(), 1000);
}

TEST(GridOptionsCheck, FeatureEnums) {
  const GridMap m = map_a();
  GridOptions o = opts(1);
  o.features = static_cast<StateFeatures>(7);
  EXPECT_CONTAINS(error_of([&] { GridWorld(m, o); }, ErrorCode::InvalidArgument), "features");
  o = opts(1);
  o.action_features = static_cast<ActionFeatures>(-1);
  EXPECT_CONTAINS(error_of([&] { GridWorld(m, o); }, ErrorCode::InvalidArgument),
                  "action_features");
}

TEST(GridOptionsCheck, HandBuiltBaseMap) {
  GridMap m = GridMap::parse("S.G\n...\n");
  GridMap bad = m;
  bad.cells.pop_back();
  EXPECT_THROW(GridWorld(bad, opts(1)), Error);
  bad = m;
  bad.start_col = 1;  // not an 'S'
  EXPECT_CONTAINS(error_of([&] { GridWorld(bad, opts(1)); }, ErrorCode::InvalidArgument), "start");
  bad = m;
  bad.cells[2] = Cell::Open;  // no goal
  EXPECT_CONTAINS(error_of([&] { GridWorld(bad, opts(1)); }, ErrorCode::InvalidArgument), "goal");
  bad = m;
  bad.cells[4] = static_cast<Cell>('x');
  EXPECT_THROW(GridWorld(bad, opts(1)), Error);
  bad = m;
  bad.cells[4] = Cell::Start;
  EXPECT_THROW(GridWorld(bad, opts(1)), Error);
}

}  // namespace

// layout(): the fine map, one character per fine cell, a single S at the start state's cell, and
// every '.' or 'G' cell a state, every '#' or '~' cell not one.
TEST(GridScaling, LayoutIsTheFineMap) {
  const GridWorld w = make_world("G...\n.#~.\n...S\n", opts(2));
  const std::vector<std::string> layout = w.layout();
  ASSERT_EQ(static_cast<int32_t>(layout.size()), w.rows());
  EXPECT_EQ(layout[0], "GG......");
  EXPECT_EQ(layout[2], "..##~~..");
  EXPECT_EQ(layout[5], "........");
  EXPECT_EQ(layout[4], "......S.");
  for (int32_t r = 0; r < w.rows(); ++r) {
    for (int32_t c = 0; c < w.cols(); ++c) {
      const char ch = layout[static_cast<size_t>(r)][static_cast<size_t>(c)];
      EXPECT_EQ(ch, static_cast<char>(w.fine_cell(r, c)));
      EXPECT_EQ(w.state_id(r, c) >= 0, ch != '#' && ch != '~') << r << "," << c;
    }
  }
  EXPECT_EQ(w.coords(w.start_state()), std::make_pair(4, 6));
}
