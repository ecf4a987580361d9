// The MDP file format (docs/mdp-format.md): round trips of built-in environments outcome by
// outcome, every bad case with its line, the size cap, value iteration on a hand-solved MDP, the
// shipped FrozenLake 4x4 file and the environment "mdp" by name.
#include "xsq/core/mdp_file.hpp"

#include <gtest/gtest.h>
#include <unistd.h>

#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <fstream>
#include <sstream>
#include <string>
#include <vector>

#include "test_util.hpp"
#include "xsq/core/environment_registry.hpp"
#include "xsq/core/value_iteration.hpp"

namespace {
using xsq::Config;
using xsq::ErrorCode;
using xsq::test::error_of;

// 0 -a0-> 1 (reward 0); 0 -a1-> 2 (reward 1, ends). 1 -a0-> 2 (10, ends) or 0 (0), 1/2 each;
// 1 -a1-> 2 (2, ends). 2 is terminal.
const char* kThree = R"(xsq-mdp 1
# a hand-solved MDP
states 3 1
actions 2 0
max_steps 50
state 0 0
state 1 0.5   # features
state 2 1
terminal 2
start 0 1
t 0 0  1 1 0 0
t 0 1  1 2 1 1
t 1 0  0.5 2 10 1  0.5 0 0 0
t 1 1  1 2 2 1
)";

std::string message(const std::string& text) {
  return error_of([&] { xsq::parse_mdp(text, "m.mdp"); }, ErrorCode::Parse);
}

// kThree with line `line` (1-based) replaced by `with` ("" drops it).
std::string edit(int line, const std::string& with) {
  std::string out, l;
  std::istringstream in(kThree);
  for (int i = 1; std::getline(in, l); ++i) {
    if (i == line) {
      if (!with.empty()) out += with + "\n";
    } else {
      out += l + "\n";
    }
  }
  return out;
}

void expect_same_model(const xsq::Environment& a, const xsq::Environment& b) {
  ASSERT_EQ(a.num_states(), b.num_states());
  ASSERT_EQ(a.num_actions(), b.num_actions());
  EXPECT_EQ(a.max_steps(), b.max_steps());
  EXPECT_EQ(a.state_features(), b.state_features());
  EXPECT_EQ(a.action_features(), b.action_features());
  const auto& ma = *a.model();
  const auto& mb = *b.model();
  ASSERT_EQ(ma.start_distribution().size(), mb.start_distribution().size());
  for (size_t i = 0; i < ma.start_distribution().size(); ++i) {
    EXPECT_EQ(ma.start_distribution()[i].state, mb.start_distribution()[i].state);
    EXPECT_EQ(ma.start_distribution()[i].probability, mb.start_distribution()[i].probability);
  }
  std::vector<xsq::Outcome> oa, ob;
  for (int32_t s = 0; s < a.num_states(); ++s) {
    ASSERT_EQ(ma.is_terminal(s), mb.is_terminal(s)) << s;
    if (ma.is_terminal(s)) continue;
    for (int32_t act = 0; act < a.num_actions(); ++act) {
      ma.outcomes(s, act, oa);
      mb.outcomes(s, act, ob);
      ASSERT_EQ(oa.size(), ob.size()) << s << " " << act;
      for (size_t i = 0; i < oa.size(); ++i) {
        EXPECT_EQ(oa[i].probability, ob[i].probability);
        EXPECT_EQ(oa[i].next_state, ob[i].next_state);
        EXPECT_EQ(oa[i].reward, ob[i].reward);
        EXPECT_EQ(oa[i].terminated, ob[i].terminated);
        EXPECT_EQ(oa[i].catastrophe, ob[i].catastrophe);
      }
    }
  }
}

}  // namespace

TEST(MdpFile, HandSolvedValueIteration) {
  const xsq::TabularMdp mdp = xsq::parse_mdp(kThree, "three");
  EXPECT_EQ(mdp.num_states(), 3);
  EXPECT_EQ(mdp.num_actions(), 2);
  EXPECT_EQ(mdp.max_steps(), 50);
  EXPECT_EQ(mdp.state_features()(1, 0), 0.5);
  EXPECT_EQ(mdp.action_features().cols(), 0);
  EXPECT_TRUE(mdp.is_terminal(2));
  // gamma 0.9: V(1) = 5 + 0.45 V(0), V(0) = 0.9 V(1), so V(1) = 5 / 0.595, V(0) = 4.5 / 0.595.
  const xsq::Solution sol = xsq::solve(mdp, 0.9);
  EXPECT_NEAR(sol.q(0, 0), 4.5 / 0.595, 1e-9);
  EXPECT_NEAR(sol.q(0, 1), 1.0, 1e-12);
  EXPECT_NEAR(sol.q(1, 0), 5.0 / 0.595, 1e-9);
  EXPECT_NEAR(sol.q(1, 1), 2.0, 1e-12);
  EXPECT_EQ(sol.policy[0], 0);
  EXPECT_EQ(sol.policy[1], 0);
  // Within 1 step: 1 (take the exit); within 2: 5 (go to 1, then gamble).
  EXPECT_DOUBLE_EQ(xsq::finite_horizon_value(mdp, 1), 1.0);
  EXPECT_DOUBLE_EQ(xsq::finite_horizon_value(mdp, 2), 5.0);
}

TEST(MdpFile, StepSamplesTheModel) {
  xsq::TabularMdp mdp = xsq::parse_mdp(kThree, "three");
  xsq::Rng rng(11);
  EXPECT_EQ(mdp.reset(rng), 0);
  int ends = 0;
  const int n = 20000;
  for (int i = 0; i < n; ++i) {
    const xsq::StepResult r = mdp.step(1, 0, rng);
    if (r.next_state == 2) {
      ++ends;
      EXPECT_EQ(r.reward, 10.0);
      EXPECT_TRUE(r.terminated);
    } else {
      EXPECT_EQ(r.next_state, 0);
      EXPECT_FALSE(r.terminated);
    }
  }
  EXPECT_NEAR(static_cast<double>(ends) / n, 0.5, 0.02);
  const xsq::StepResult t = mdp.step(2, 1, rng);
  EXPECT_EQ(t.next_state, 2);
  EXPECT_TRUE(t.terminated);
}

TEST(MdpFile, RoundTripOfBuiltInEnvironments) {
  for (const char* name : {"frozenlake", "cliffwalking", "taxi", "grid"}) {
    const auto env = xsq::make_environment(name, Config{});
    const std::string text = xsq::write_mdp_string(*env);
    const xsq::TabularMdp back = xsq::parse_mdp(text, name);
    SCOPED_TRACE(name);
    expect_same_model(*env, back);
    EXPECT_EQ(xsq::write_mdp_string(back), text);
    EXPECT_EQ(xsq::solve(*env, 0.99).q, xsq::solve(back, 0.99).q);
  }
  const xsq::TabularMdp three = xsq::parse_mdp(kThree, "three");
  expect_same_model(three, xsq::parse_mdp(xsq::write_mdp_string(three), "again"));
}

TEST(MdpFile, ShippedFrozenLakeFile) {
  const std::string path = std::string(XSQ_TEST_FIXTURES) + "/mdps/frozenlake-4x4.mdp";
  const auto builtin = xsq::make_environment("frozenlake", Config{});
  // The file is the writer's output (XSQ_UPDATE_DOCS=1 rewrites it).
  const std::string written = xsq::write_mdp_string(*builtin);
  if (std::getenv("XSQ_UPDATE_DOCS") != nullptr) std::ofstream(path, std::ios::binary) << written;
  std::ifstream in(path, std::ios::binary);
  std::ostringstream shipped;
  shipped << in.rdbuf();
  EXPECT_EQ(shipped.str(), written);
  const xsq::TabularMdp mdp = xsq::read_mdp_file(path);
  EXPECT_NEAR(xsq::finite_horizon_value(mdp, 100), 0.7442, 1e-4);
  expect_same_model(*builtin, mdp);
  EXPECT_EQ(xsq::finite_horizon_value(mdp, 100), xsq::finite_horizon_value(*builtin, 100));
  // By name, as the runner makes it.
  Config cfg;
  cfg.set("env.mdp.file", path);
  const auto named = xsq::make_environment("mdp", cfg);
  expect_same_model(*builtin, *named);
  EXPECT_CONTAINS(
      error_of([] { xsq::make_environment("mdp", Config{}); }, ErrorCode::InvalidArgument),
      "env.mdp.file: no MDP file given");
}

TEST(MdpFile, BadHeader) {
  EXPECT_CONTAINS(message(""), "m.mdp: line 1: header: empty file");
  EXPECT_CONTAINS(message("# only a comment\n"), "header: empty file");
  EXPECT_CONTAINS(message("states 3 1\n"), "m.mdp: line 1: header: the first line is not");
  EXPECT_CONTAINS(message(edit(1, "xsq-mdp 3")), "m.mdp: line 1: header: unsupported version '3'");
  EXPECT_CONTAINS(message("# c\n\nxsq-mdp 1 extra\n"), "m.mdp: line 3: header: unsupported");
}

TEST(MdpFile, BadProbabilities) {
  EXPECT_CONTAINS(message(edit(13, "t 1 0  0.5 2 10 1  0.4 0 0 0")),
                  "m.mdp: line 13: t probability: the probabilities of state 1, action 0 sum "
                  "to 0.9, not 1");
  EXPECT_CONTAINS(message(edit(13, "t 1 0  1.5 2 10 1  -0.5 0 0 0")),
                  "m.mdp: line 13: t probability: 1.5 is not in (0, 1]");
  EXPECT_CONTAINS(message(edit(13, "t 1 0  nan 2 10 1  0.5 0 0 0")),
                  "line 13: t probability: 'nan' is not finite");
  EXPECT_CONTAINS(message(edit(13, "t 1 0  0.5 2 inf 1  0.5 0 0 0")),
                  "line 13: t reward: 'inf' is not finite");
  EXPECT_CONTAINS(message(edit(13, "t 1 0  0.5 2 x 1  0.5 0 0 0")),
                  "line 13: t reward: 'x' is not a number");
  EXPECT_CONTAINS(message(edit(10, "start 0 0.5")),
                  "start probability: the start probabilities sum to 0.5, not 1");
  EXPECT_CONTAINS(message(edit(10, "start 0 0")), "line 10: start probability: 0 is not in (0, 1]");
  // Within 1e-9 is accepted.
  EXPECT_NO_THROW(xsq::parse_mdp(edit(13, "t 1 0  0.5 2 10 1  0.5000000005 0 0 0"), "m"));
}

TEST(MdpFile, BadValuesAndIds) {
  EXPECT_CONTAINS(message(edit(6, "state 0 nan")), "line 6: state feature: 'nan' is not finite");
  EXPECT_CONTAINS(message(edit(5, "max_steps -1")), "line 5: max_steps: -1 outside [0, ");
  EXPECT_CONTAINS(message(edit(13, "t 1 0  0.5 3 10 1  0.5 0 0 0")),
                  "line 13: t next state: 3 outside [0, 2]");
  EXPECT_CONTAINS(message(edit(13, "t 3 0  1 2 10 1")), "line 13: t state: 3 outside [0, 2]");
  EXPECT_CONTAINS(message(edit(13, "t 1 2  1 2 10 1")), "line 13: t action: 2 outside [0, 1]");
  EXPECT_CONTAINS(message(edit(13, "t 1 0  1 2 10 2")), "line 13: t terminated: 2 outside [0, 1]");
  EXPECT_CONTAINS(message(edit(13, "t 1 0  1 2 10")), "line 13: t: expected 't STATE ACTION'");
  EXPECT_CONTAINS(message(edit(9, "terminal -1")), "line 9: terminal state: -1 outside [0, 2]");
  EXPECT_CONTAINS(message(edit(10, "start 7 1")), "line 10: start state: 7 outside [0, 2]");
  EXPECT_CONTAINS(message(edit(7, "state 1")), "line 7: state: expected the id and 1 feature");
  EXPECT_CONTAINS(message(edit(7, "frobnicate 1")), "line 7: frobnicate: unknown keyword");
  EXPECT_CONTAINS(message(edit(3, "states 2 1x")), "line 3: states feature dimension: '1x' is not");
  EXPECT_CONTAINS(message("xsq-mdp 1\nstart 0 1\n"), "line 2: start: comes before the 'states'");
}

// Tokens are separated by spaces or tabs only; any other control character (a NUL, a CR inside a
// line, a VT or FF) is refused naming its line, column and code, never copied into the message
// (a NUL would cut it in C). A CR just before the line's end (CRLF) is part of the line end.
TEST(MdpFile, ControlCharactersAndLineEnds) {
  const std::string nul = message(edit(11, std::string("t 0 0  1 1 0 0") + '\0'));
  EXPECT_CONTAINS(nul, "m.mdp: line 11: text: column 15: character with code 0 (0x00): ");
  EXPECT_EQ(nul.find('\0'), std::string::npos);
  const std::string cr = message("xsq-mdp\r1\n");
  EXPECT_CONTAINS(cr, "m.mdp: line 1: text: column 8: character with code 13 (0x0D): ");
  EXPECT_CONTAINS(cr, "tokens are separated by spaces or tabs");
  EXPECT_EQ(cr.find('\r'), std::string::npos);
  EXPECT_CONTAINS(message(edit(3, "states\v3 1")),
                  "m.mdp: line 3: text: column 7: character with code 11 (0x0B): ");
  EXPECT_CONTAINS(message(edit(3, "states 3 1\f")),
                  "line 3: text: column 11: character with code 12");
  EXPECT_CONTAINS(message(edit(3, "states 3 1\r\r")),
                  "line 3: text: column 11: character with code 13");
  // A control character in a comment is not refused (the comment is not read); tabs separate.
  EXPECT_NO_THROW(xsq::parse_mdp(edit(2, std::string("# a \x01 comment")), "m"));
  EXPECT_NO_THROW(xsq::parse_mdp(edit(3, "states\t3\t1"), "m"));
  // CRLF line ends, also on the last line without a final LF: the same MDP.
  std::string crlf;
  for (const char* c = kThree; *c != '\0'; ++c)
    crlf += *c == '\n' ? std::string("\r\n") : std::string(1, *c);
  const xsq::TabularMdp plain = xsq::parse_mdp(kThree, "m");
  expect_same_model(xsq::parse_mdp(crlf, "m"), plain);
  crlf.pop_back();
  expect_same_model(xsq::parse_mdp(crlf, "m"), plain);
}

// Rewards are bounded (|R| <= 1e12, xsq::kMdpMaxAbsReward) so that every return and value
// function of the MDP stays finite (max_steps x |R| <= 2^31 x 1e12): a finite reward of 1e308 is
// refused, naming the file, the line and the field.
TEST(MdpFile, RewardsAreBounded) {
  EXPECT_CONTAINS(message(edit(13, "t 1 0  0.5 2 1e308 1  0.5 0 0 0")),
                  "m.mdp: line 13: t reward: 1e308 is outside [-1e12, 1e12] (the bound that "
                  "keeps returns and values finite, docs/mdp-format.md)");
  EXPECT_CONTAINS(message(edit(13, "t 1 0  0.5 2 -1.0000001e12 1  0.5 0 0 0")),
                  "line 13: t reward: -1.0000001e12 is outside [-1e12, 1e12]");
  const xsq::TabularMdp edge = xsq::parse_mdp(edit(13, "t 1 0  0.5 2 1e12 1  0.5 0 -1e12 0"), "m");
  std::vector<xsq::Outcome> out;
  edge.outcomes(1, 0, out);
  ASSERT_EQ(out.size(), 2u);
  EXPECT_EQ(out[0].reward, 1e12);
  EXPECT_EQ(out[1].reward, -1e12);
}

TEST(MdpFile, MissingAndDuplicateEntries) {
  // Missing (s, a) of a non-terminal state: named at the last line.
  EXPECT_CONTAINS(message(edit(14, "")),
                  "m.mdp: line 13: t: no transitions for state 1, action 1 (every action of a "
                  "non-terminal state needs a 't' line; declare a state without them 'terminal 1'");
  EXPECT_CONTAINS(message(edit(9, "")), "m.mdp: line 13: t: no transitions for state 2, action 0");
  EXPECT_CONTAINS(message(edit(6, "")), "state: no features for state 0");
  EXPECT_CONTAINS(message(edit(10, "")), "start: no 'start STATE PROBABILITY' line");
  EXPECT_CONTAINS(message(edit(5, "")), "max_steps: no 'max_steps COUNT' line");
  EXPECT_CONTAINS(message(edit(4, "")), "line 5: state: comes before the 'states' and 'actions'");
  EXPECT_CONTAINS(message(edit(13, "t 0 1  1 2 1 1")),
                  "m.mdp: line 13: t: state 0, action 1 given twice (first on line 12)");
  EXPECT_CONTAINS(message(edit(7, "state 0 0.5")),
                  "line 7: state: state 0 given twice (first on line 6)");
  EXPECT_CONTAINS(message(edit(10, "terminal 2")),
                  "line 10: terminal: state 2 given twice (first on line 9)");
  EXPECT_CONTAINS(message(edit(9, "start 0 1")),
                  "line 10: start: state 0 given twice (first on line 9)");
  EXPECT_CONTAINS(message(edit(9, "max_steps 3")),
                  "line 9: max_steps: given twice (first on line 5)");
  EXPECT_CONTAINS(message(edit(4, "states 3 1")), "line 4: states: given twice");
  EXPECT_CONTAINS(message(edit(9, "terminal 1")),
                  "m.mdp: line 11: t terminated: state 0, action 0: a step into the terminal state "
                  "1 must terminate (1)");
  EXPECT_CONTAINS(message(edit(9, "terminal 0")),
                  "m.mdp: line 11: t: state 0, action 0: state 0 is terminal (line 9); a terminal "
                  "state has no transitions");
}

TEST(MdpFile, SizeCapAndIo) {
  EXPECT_CONTAINS(error_of([] { xsq::parse_mdp(kThree, "m.mdp", 100); }, ErrorCode::Parse),
                  "m.mdp: " + std::to_string(std::string(kThree).size()) +
                      " bytes is more than the MDP file size cap of 100 bytes");
  EXPECT_EQ(xsq::kMdpMaxBytes, size_t{256} << 20);
  const std::string path =
      ::testing::TempDir() + "xsq_mdp_cap_" + std::to_string(::getpid()) + ".mdp";
  {
    std::ofstream out(path);
    out << kThree;
  }
  EXPECT_CONTAINS(error_of([&] { xsq::read_mdp_file(path, size_t{1} << 7); }, ErrorCode::Parse),
                  path + ": ");
  EXPECT_EQ(xsq::read_mdp_file(path).num_states(), 3);
  std::remove(path.c_str());
  EXPECT_CONTAINS(error_of([&] { xsq::read_mdp_file(path); }, ErrorCode::Io),
                  "cannot open MDP file '" + path + "'");
  EXPECT_CONTAINS(error_of([] { xsq::read_mdp_file(XSQ_TEST_FIXTURES); }, ErrorCode::Io),
                  "it is a directory");
  // Huge declared sizes are refused before anything is allocated.
  EXPECT_CONTAINS(message("xsq-mdp 1\nstates 2000000000 0\n"),
                  "line 2: states: 2000000000 x 0 features cannot be in a text of");
  // No model: nothing to write.
  xsq::CallbackEnvironment cb(
      xsq::Matrix::Zero(1, 1), xsq::Matrix::Zero(1, 1), 1, [](xsq::Rng&) { return 0; },
      [](int32_t, int32_t, xsq::Rng&) {
        return xsq::StepResult{0, 0.0, true};
      });
  EXPECT_CONTAINS(error_of([&] { xsq::write_mdp_string(cb); }, ErrorCode::InvalidArgument),
                  "write_mdp: the environment has no exact model");
}
