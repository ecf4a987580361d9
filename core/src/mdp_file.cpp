// The MDP file formats "xsq-mdp 1" and "xsq-mdp 2" (docs/mdp-format.md; 2 adds catastrophes):
// TabularMdp, its parser and writer, and the environment "mdp" (key env.mdp.file) that reads one by
// name.
#include "xsq/core/mdp_file.hpp"

#include <cerrno>
#include <charconv>
#include <cmath>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <memory>
#include <ostream>
#include <sstream>
#include <string_view>
#include <utility>

#include "xsq/core/environment_registry.hpp"
#include "xsq/core/error.hpp"
#include "xsq/core/text_file.hpp"

namespace xsq {

TabularMdp::TabularMdp(Matrix state_features, Matrix action_features, int32_t max_steps,
                       std::vector<std::vector<Outcome>> outcomes, std::vector<bool> terminal,
                       std::vector<StartState> start)
    : xs_(std::move(state_features)),
      ms_(std::move(action_features)),
      max_steps_(max_steps),
      outcomes_(std::move(outcomes)),
      terminal_(std::move(terminal)),
      start_(std::move(start)) {
  const auto n = static_cast<size_t>(xs_.rows());
  const auto m = static_cast<size_t>(ms_.rows());
  if (n == 0 || m == 0 || outcomes_.size() != n * m || terminal_.size() != n || start_.empty() ||
      max_steps_ < 0)
    fail(ErrorCode::InvalidArgument,
         "TabularMdp: tables of mismatched sizes (outcomes |S| * |A|, terminal |S|, a start)");
}

int32_t TabularMdp::reset(Rng& rng) {
  if (start_.size() == 1) return start_[0].state;
  const double u = rng.uniform();
  double acc = 0.0;
  for (const auto& s : start_) {
    acc += s.probability;
    if (u < acc) return s.state;
  }
  return start_.back().state;
}

StepResult TabularMdp::step(int32_t state, int32_t action, Rng& rng) {
  check_id(state, num_states(), "mdp: state");
  check_id(action, num_actions(), "mdp: action");
  if (terminal_[static_cast<size_t>(state)]) return {state, 0.0, true};
  const auto& list = outcomes_[static_cast<size_t>(state) * static_cast<size_t>(ms_.rows()) +
                               static_cast<size_t>(action)];
  const Outcome* pick = &list.back();
  if (list.size() > 1) {
    const double u = rng.uniform();
    double acc = 0.0;
    for (const auto& o : list) {
      acc += o.probability;
      if (u < acc) {
        pick = &o;
        break;
      }
    }
  }
  return {pick->next_state, pick->reward, pick->terminated, pick->catastrophe};
}

void TabularMdp::outcomes(int32_t state, int32_t action, std::vector<Outcome>& out) const {
  check_id(state, num_states(), "mdp: state");
  check_id(action, num_actions(), "mdp: action");
  out.clear();
  if (terminal_[static_cast<size_t>(state)]) {
    out.push_back({1.0, state, 0.0, true});
    return;
  }
  const auto& list = outcomes_[static_cast<size_t>(state) * static_cast<size_t>(ms_.rows()) +
                               static_cast<size_t>(action)];
  out.assign(list.begin(), list.end());
}

bool TabularMdp::is_terminal(int32_t state) const {
  check_id(state, num_states(), "mdp: state");
  return terminal_[static_cast<size_t>(state)];
}

namespace {

constexpr double kSumTolerance = 1e-9;

std::string number(double v) {
  char buf[64];
  const auto r = std::to_chars(buf, buf + sizeof buf, v);
  return std::string(buf, r.ptr);
}

class Parser {
 public:
  Parser(const std::string& text, std::string source) : text_(text), source_(std::move(source)) {}

  TabularMdp run() {
    size_t pos = 0;
    bool header = false;
    while (pos <= text_.size()) {
      size_t end = text_.find('\n', pos);
      if (end == std::string::npos) end = text_.size();
      ++line_;
      std::string_view l(text_.data() + pos, end - pos);
      // One CR just before the line's end is part of it (CRLF files); a CR anywhere else is not.
      if (!l.empty() && l.back() == '\r') l.remove_suffix(1);
      if (const size_t hash = l.find('#'); hash != std::string_view::npos) l = l.substr(0, hash);
      for (size_t c = 0; c < l.size(); ++c) {
        const auto ch = static_cast<unsigned char>(l[c]);
        if ((ch < 0x20 && ch != '\t') || ch == 0x7f)
          bad("text", "column " + std::to_string(c + 1) + ": character " + describe_char(ch) +
                          ": tokens are separated by spaces or tabs, and a line holds no other "
                          "control character (a CR only just before its end)");
      }
      tokens_.clear();
      size_t i = 0;
      while (i < l.size()) {
        while (i < l.size() && is_space(l[i])) ++i;
        const size_t b = i;
        while (i < l.size() && !is_space(l[i])) ++i;
        if (i > b) tokens_.push_back(l.substr(b, i - b));
      }
      if (!tokens_.empty()) {
        if (!header) {
          if (tokens_[0] != "xsq-mdp")
            bad("header", "the first line is not 'xsq-mdp 1' or 'xsq-mdp 2' (not an MDP file)");
          if (tokens_.size() != 2 || (tokens_[1] != "1" && tokens_[1] != "2"))
            bad("header",
                "unsupported version '" + rest(1) + "' (this library reads versions 1 and 2)");
          version_ = tokens_[1] == "2" ? 2 : 1;
          header = true;
        } else {
          line();
        }
      }
      pos = end + 1;
    }
    if (!text_.empty() && text_.back() == '\n') --line_;  // errors at the end name the last line
    if (!header) bad("header", "empty file: no 'xsq-mdp 1' or 'xsq-mdp 2' line");
    return finish();
  }

 private:
  // Spaces and tabs, as docs/mdp-format.md says (a CR, VT or FF is refused above).
  static bool is_space(char c) { return c == ' ' || c == '\t'; }

  [[noreturn]] void bad(const std::string& field, const std::string& what) const {
    fail(ErrorCode::Parse,
         source_ + ": line " + std::to_string(line_) + ": " + field + ": " + what);
  }
  [[noreturn]] void bad_at(int64_t at, const std::string& field, const std::string& what) const {
    fail(ErrorCode::Parse, source_ + ": line " + std::to_string(at) + ": " + field + ": " + what);
  }
  // Records this line as where `what` (empty: the keyword itself) is given; a second time is
  // "<field>: <what> given twice (first on line L)".
  void once(int64_t& seen, const std::string& field, const std::string& what) const {
    if (seen != 0)
      bad(field, (what.empty() ? "" : what + " ") + "given twice (first on line " +
                     std::to_string(seen) + ")");
    seen = line_;
  }
  std::string rest(size_t from) const {
    std::string s;
    for (size_t i = from; i < tokens_.size(); ++i)
      s += (i > from ? " " : "") + std::string(tokens_[i]);
    return s;
  }
  std::string tok(size_t i) const { return std::string(tokens_[i]); }

  int64_t integer(size_t i, const std::string& field, int64_t min, int64_t max) const {
    int64_t v = 0;
    const auto sv = tokens_[i];
    const auto r = std::from_chars(sv.data(), sv.data() + sv.size(), v);
    if (r.ec != std::errc() || r.ptr != sv.data() + sv.size())
      bad(field, "'" + tok(i) + "' is not an integer");
    if (v < min || v > max)
      bad(field, tok(i) + " outside [" + std::to_string(min) + ", " + std::to_string(max) + "]");
    return v;
  }
  double real(size_t i, const std::string& field) const {
    double v = 0;
    const auto sv = tokens_[i];
    const auto r = std::from_chars(sv.data(), sv.data() + sv.size(), v);
    if (r.ec != std::errc() || r.ptr != sv.data() + sv.size())
      bad(field, "'" + tok(i) + "' is not a number");
    if (!std::isfinite(v)) bad(field, "'" + tok(i) + "' is not finite");
    return v;
  }
  double probability(size_t i, const std::string& field) const {
    const double p = real(i, field);
    if (p <= 0.0 || p > 1.0) bad(field, tok(i) + " is not in (0, 1]");
    return p;
  }
  void arity(size_t n, const std::string& usage) const {
    if (tokens_.size() != n) bad(tok(0), "expected '" + usage + "'");
  }
  void need_sizes(const std::string& field) const {
    if (n_ == 0 || m_ == 0) bad(field, "comes before the 'states' and 'actions' lines");
  }
  int32_t state_id(size_t i, const std::string& field) const {
    return static_cast<int32_t>(integer(i, field + " state", 0, n_ - 1));
  }

  void line() {
    const std::string_view k = tokens_[0];
    const size_t size = text_.size();
    if (k == "states" || k == "actions") {
      const bool states = k == "states";
      arity(3, states ? "states COUNT FEATURE_DIM" : "actions COUNT FEATURE_DIM");
      int64_t& count = states ? n_ : m_;
      int64_t& dim = states ? ds_ : da_;
      if (count != 0) bad(tok(0), "given twice");
      count = integer(1, tok(0) + " count", 1, INT32_MAX);
      dim = integer(2, tok(0) + " feature dimension", 0, INT32_MAX);
      // Every (s, a), state row and action row takes at least a byte of the text.
      if (static_cast<uint64_t>(count) > size || static_cast<uint64_t>(count) * dim > size)
        bad(tok(0), std::to_string(count) + " x " + std::to_string(dim) +
                        " features cannot be in a text of " + std::to_string(size) + " bytes");
      if (n_ > 0 && m_ > 0) {
        if (static_cast<uint64_t>(n_) * static_cast<uint64_t>(m_) > size)
          bad(tok(0), std::to_string(n_) + " states x " + std::to_string(m_) +
                          " actions cannot be in a text of " + std::to_string(size) + " bytes");
        xs_ = Matrix::Zero(n_, ds_);
        ms_ = Matrix::Zero(m_, da_);
        state_line_.assign(static_cast<size_t>(n_), 0);
        action_line_.assign(static_cast<size_t>(m_), 0);
        terminal_line_.assign(static_cast<size_t>(n_), 0);
        start_line_.assign(static_cast<size_t>(n_), 0);
        t_line_.assign(static_cast<size_t>(n_ * m_), 0);
        outcomes_.assign(static_cast<size_t>(n_ * m_), {});
      }
    } else if (k == "max_steps") {
      arity(2, "max_steps COUNT (0: never truncated)");
      once(max_steps_line_, "max_steps", "");
      max_steps_ = static_cast<int32_t>(integer(1, "max_steps", 0, INT32_MAX));
    } else if (k == "state" || k == "action") {
      need_sizes(tok(0));
      const bool st = k == "state";
      const int64_t dim = st ? ds_ : da_;
      if (tokens_.size() != static_cast<size_t>(2 + dim))
        bad(tok(0), "expected the id and " + std::to_string(dim) + " feature values, got " +
                        std::to_string(tokens_.size() - 1) + " values");
      const auto id = integer(1, tok(0) + " id", 0, (st ? n_ : m_) - 1);
      once((st ? state_line_ : action_line_)[static_cast<size_t>(id)], tok(0),
           tok(0) + " " + std::to_string(id));
      Matrix& f = st ? xs_ : ms_;
      for (int64_t j = 0; j < dim; ++j)
        f(id, j) = real(static_cast<size_t>(2 + j), tok(0) + " feature");
    } else if (k == "terminal") {
      need_sizes("terminal");
      arity(2, "terminal STATE");
      const int32_t s = state_id(1, "terminal");
      once(terminal_line_[static_cast<size_t>(s)], "terminal", "state " + std::to_string(s));
    } else if (k == "start") {
      need_sizes("start");
      arity(3, "start STATE PROBABILITY");
      const int32_t s = state_id(1, "start");
      once(start_line_[static_cast<size_t>(s)], "start", "state " + std::to_string(s));
      start_.push_back({s, probability(2, "start probability")});
    } else if (k == "t") {
      need_sizes("t");
      if (tokens_.size() < 7 || (tokens_.size() - 3) % 4 != 0)
        bad("t", version_ == 2
                     ? "expected 't STATE ACTION' and groups 'PROBABILITY NEXT REWARD FLAGS'"
                     : "expected 't STATE ACTION' and groups 'PROBABILITY NEXT REWARD "
                       "TERMINATED'");
      const int32_t s = state_id(1, "t");
      const auto a = static_cast<int32_t>(integer(2, "t action", 0, m_ - 1));
      const size_t sa = static_cast<size_t>(s) * static_cast<size_t>(m_) + static_cast<size_t>(a);
      once(t_line_[sa], "t", "state " + std::to_string(s) + ", action " + std::to_string(a));
      double sum = 0.0;
      for (size_t i = 3; i < tokens_.size(); i += 4) {
        Outcome o;
        o.probability = probability(i, "t probability");
        o.next_state = state_id(i + 1, "t next");
        o.reward = real(i + 2, "t reward");
        if (std::fabs(o.reward) > kMdpMaxAbsReward)
          bad("t reward", tok(i + 2) +
                              " is outside [-1e12, 1e12] (the bound that keeps returns "
                              "and values finite, docs/mdp-format.md)");
        if (version_ == 2) {
          // FLAGS: 1 terminates, 2 a catastrophe, 3 both (docs/mdp-format.md).
          const int64_t flags = integer(i + 3, "t flags", 0, 3);
          o.terminated = (flags & 1) != 0;
          o.catastrophe = (flags & 2) != 0;
        } else {
          o.terminated = integer(i + 3, "t terminated", 0, 1) == 1;
        }
        sum += o.probability;
        outcomes_[sa].push_back(o);
      }
      if (std::fabs(sum - 1.0) > kSumTolerance)
        bad("t probability", "the probabilities of state " + std::to_string(s) + ", action " +
                                 std::to_string(a) + " sum to " + number(sum) +
                                 ", not 1 (within 1e-9)");
    } else {
      bad(tok(0),
          "unknown keyword (expected states, actions, max_steps, state, action, terminal, "
          "start or t)");
    }
  }

  TabularMdp finish() {
    if (n_ == 0) bad("states", "no 'states COUNT FEATURE_DIM' line");
    if (m_ == 0) bad("actions", "no 'actions COUNT FEATURE_DIM' line");
    if (max_steps_line_ == 0) bad("max_steps", "no 'max_steps COUNT' line");
    if (ds_ > 0)
      for (int64_t s = 0; s < n_; ++s)
        if (state_line_[static_cast<size_t>(s)] == 0)
          bad("state", "no features for state " + std::to_string(s));
    if (da_ > 0)
      for (int64_t a = 0; a < m_; ++a)
        if (action_line_[static_cast<size_t>(a)] == 0)
          bad("action", "no features for action " + std::to_string(a));
    if (start_.empty()) bad("start", "no 'start STATE PROBABILITY' line");
    double sum = 0.0;
    for (const auto& s : start_) sum += s.probability;
    if (std::fabs(sum - 1.0) > kSumTolerance)
      bad("start probability",
          "the start probabilities sum to " + number(sum) + ", not 1 (within 1e-9)");
    std::vector<bool> terminal(static_cast<size_t>(n_));
    for (int64_t s = 0; s < n_; ++s)
      terminal[static_cast<size_t>(s)] = terminal_line_[static_cast<size_t>(s)] != 0;
    for (int64_t s = 0; s < n_; ++s) {
      for (int64_t a = 0; a < m_; ++a) {
        const size_t sa = static_cast<size_t>(s * m_ + a);
        const std::string what = "state " + std::to_string(s) + ", action " + std::to_string(a);
        if (terminal[static_cast<size_t>(s)]) {
          if (t_line_[sa] != 0)
            bad_at(t_line_[sa], "t",
                   what + ": state " + std::to_string(s) + " is terminal (line " +
                       std::to_string(terminal_line_[static_cast<size_t>(s)]) +
                       "); a terminal state has no transitions");
          continue;
        }
        if (t_line_[sa] == 0)
          bad("t", "no transitions for " + what +
                       " (every action of a non-terminal state needs a "
                       "'t' line; declare a state without them 'terminal " +
                       std::to_string(s) + "')");
        for (const auto& o : outcomes_[sa])
          if (terminal[static_cast<size_t>(o.next_state)] && !o.terminated)
            bad_at(t_line_[sa], version_ == 2 ? "t flags" : "t terminated",
                   what + ": a step into the terminal state " + std::to_string(o.next_state) +
                       (version_ == 2 ? " must terminate (flags 1 or 3)" : " must terminate (1)"));
      }
    }
    return TabularMdp(std::move(xs_), std::move(ms_), max_steps_, std::move(outcomes_),
                      std::move(terminal), std::move(start_));
  }

  const std::string& text_;
  std::string source_;
  int64_t line_ = 0;
  int version_ = 1;  // of the header
  std::vector<std::string_view> tokens_;
  int64_t n_ = 0, m_ = 0, ds_ = 0, da_ = 0;
  int32_t max_steps_ = 0;
  int64_t max_steps_line_ = 0;
  Matrix xs_, ms_;
  std::vector<int64_t> state_line_, action_line_, terminal_line_, start_line_, t_line_;
  std::vector<std::vector<Outcome>> outcomes_;
  std::vector<StartState> start_;
};

std::string cap_text(size_t max_bytes) {
  if (max_bytes % (size_t{1} << 20) == 0) return std::to_string(max_bytes >> 20) + " MiB";
  return std::to_string(max_bytes) + " bytes";
}

}  // namespace

TabularMdp parse_mdp(const std::string& text, const std::string& source, size_t max_bytes) {
  if (text.size() > max_bytes)
    fail(ErrorCode::Parse, source + ": " + std::to_string(text.size()) +
                               " bytes is more than the MDP file size cap of " +
                               cap_text(max_bytes));
  return Parser(text, source).run();
}

TabularMdp read_mdp_file(const std::string& path, size_t max_bytes) {
  // A regular file of at most max_bytes (a FIFO or /dev/zero is refused, not read).
  return parse_mdp(read_text_file(path, max_bytes, "MDP file"), path, max_bytes);
}

void write_mdp(const Environment& env, std::ostream& out) {
  const FiniteModel* model = env.model();
  if (model == nullptr)
    fail(ErrorCode::InvalidArgument, "write_mdp: the environment has no exact model");
  const int32_t n = env.num_states();
  const int32_t m = env.num_actions();
  const Matrix& xs = env.state_features();
  const Matrix& ms = env.action_features();
  // Version 1 unless an outcome is a catastrophe (which only version 2 can say): a file that a
  // reader of version 1 can read stays readable by it.
  std::vector<Outcome> list;
  bool flagged = false;
  for (int32_t i = 0; i < n && !flagged; ++i) {
    if (model->is_terminal(i)) continue;
    for (int32_t a = 0; a < m && !flagged; ++a) {
      model->outcomes(i, a, list);
      for (const auto& o : list) flagged = flagged || o.catastrophe;
    }
  }
  std::string s = std::string(flagged ? "xsq-mdp 2" : "xsq-mdp 1") +
                  "\n# written by xsq::write_mdp (docs/mdp-format.md)\n";
  s += "states " + std::to_string(n) + " " + std::to_string(xs.cols()) + "\n";
  s += "actions " + std::to_string(m) + " " + std::to_string(ms.cols()) + "\n";
  s += "max_steps " + std::to_string(env.max_steps()) + "\n";
  for (int32_t i = 0; i < n; ++i) {
    s += "state " + std::to_string(i);
    for (Eigen::Index j = 0; j < xs.cols(); ++j) s += " " + number(xs(i, j));
    s += "\n";
  }
  for (int32_t i = 0; i < m; ++i) {
    s += "action " + std::to_string(i);
    for (Eigen::Index j = 0; j < ms.cols(); ++j) s += " " + number(ms(i, j));
    s += "\n";
  }
  for (int32_t i = 0; i < n; ++i)
    if (model->is_terminal(i)) s += "terminal " + std::to_string(i) + "\n";
  for (const auto& st : model->start_distribution())
    s += "start " + std::to_string(st.state) + " " + number(st.probability) + "\n";
  for (int32_t i = 0; i < n; ++i) {
    if (model->is_terminal(i)) continue;
    for (int32_t a = 0; a < m; ++a) {
      model->outcomes(i, a, list);
      s += "t " + std::to_string(i) + " " + std::to_string(a);
      for (const auto& o : list)
        s += " " + number(o.probability) + " " + std::to_string(o.next_state) + " " +
             number(o.reward) + " " +
             std::to_string((o.terminated ? 1 : 0) + (o.catastrophe ? 2 : 0));
      s += "\n";
    }
  }
  out << s;
  if (!out) fail(ErrorCode::Io, "write_mdp: the output stream failed");
}

std::string write_mdp_string(const Environment& env) {
  std::ostringstream os;
  write_mdp(env, os);
  return os.str();
}

XSQ_REGISTER_ENVIRONMENT(EnvironmentType{
    "mdp",
    "any finite MDP from a file in the xsq-mdp format (docs/mdp-format.md)",
    "env.mdp.",
    {
        {"env.mdp.file", ValueType::String, std::string(),
         "the MDP file (docs/mdp-format.md); required"},
    },
    [](const Config& cfg) -> std::unique_ptr<Environment> {
      const std::string path = cfg.checked_string("env.mdp.file");
      if (path.empty())
        fail(ErrorCode::InvalidArgument,
             "env.mdp.file: no MDP file given (set env.mdp.file, docs/mdp-format.md)");
      return std::make_unique<TabularMdp>(read_mdp_file(path));
    },
    {"env.mdp.file"}})

}  // namespace xsq
