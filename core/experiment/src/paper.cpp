#include "xsq/experiment/paper.hpp"

#include <cerrno>
#include <cmath>
#include <cstdlib>
#include <cstring>
#include <fstream>
#include <sstream>

#include "xsq/core/error.hpp"
#include "xsq/core/text_file.hpp"

namespace xsq {

PaperFigures PaperFigures::load(const std::string& path) {
  // A regular file of at most 1 MiB (the shipped one is under 1 KiB).
  return parse(read_text_file(path, size_t{1} << 20, "file of the paper's figures"), path);
}

PaperFigures PaperFigures::parse(const std::string& text, const std::string& source) {
  PaperFigures f;
  std::vector<std::vector<bool>> seen;
  std::istringstream in(text);
  std::string line;
  size_t n = 0;
  const auto bad = [&](const std::string& why) {
    fail(ErrorCode::Parse, source + ": line " + std::to_string(n) + ": " + why);
  };
  while (std::getline(in, line)) {
    ++n;
    if (!line.empty() && line.back() == '\r') line.pop_back();
    if (line.empty() || line[0] == '#') continue;
    std::vector<std::string> fields;
    size_t start = 0;
    while (true) {
      const size_t tab = line.find('\t', start);
      fields.push_back(
          line.substr(start, tab == std::string::npos ? std::string::npos : tab - start));
      if (tab == std::string::npos) break;
      start = tab + 1;
    }
    if (fields.size() != 7)
      bad("expected 7 tab-separated fields (algorithm, paper name, scenario, reward, reward se, "
          "steps, steps se), got " +
          std::to_string(fields.size()));
    if (fields[0].empty() || fields[1].empty()) bad("empty algorithm or paper name");
    const auto number = [&](size_t i, const char* what) {
      char* end = nullptr;
      const double v = std::strtod(fields[i].c_str(), &end);
      if (fields[i].empty() || *end != '\0' || !std::isfinite(v))
        bad(std::string(what) + " '" + fields[i] + "' is not a number");
      return v;
    };
    const std::string& k = fields[2];
    if (k != "1" && k != "2" && k != "3") bad("scenario '" + k + "' is not 1, 2 or 3");
    const size_t s = static_cast<size_t>(k[0] - '1');
    const PaperCell cell{number(3, "reward"), number(4, "reward se"), number(5, "steps"),
                         number(6, "steps se")};
    size_t r = 0;
    while (r < f.rows_.size() && f.rows_[r].algorithm != fields[0]) ++r;
    if (r == f.rows_.size()) {
      f.rows_.push_back(PaperRow{fields[0], fields[1], {}});
      seen.emplace_back(3, false);
    } else if (f.rows_[r].paper_name != fields[1]) {
      bad("algorithm '" + fields[0] + "' is named '" + f.rows_[r].paper_name +
          "' on an earlier line and '" + fields[1] + "' here");
    }
    if (seen[r][s]) bad("algorithm '" + fields[0] + "', scenario " + k + " is given twice");
    seen[r][s] = true;
    f.rows_[r].scenario[s] = cell;
  }
  for (size_t r = 0; r < f.rows_.size(); ++r)
    for (size_t s = 0; s < 3; ++s)
      if (!seen[r][s])
        fail(ErrorCode::Parse, source + ": algorithm '" + f.rows_[r].algorithm +
                                   "' has no line for scenario " + std::to_string(s + 1));
  return f;
}

const PaperRow* PaperFigures::row(const std::string& algorithm) const {
  for (const auto& r : rows_)
    if (algorithm == r.algorithm) return &r;
  return nullptr;
}

GroupSummary paper_summary(const PaperCell& cell) {
  GroupSummary g;
  g.runs = 20;
  g.failed = (cell.reward == -200.0 && cell.reward_se == 0.0) ? 20 : 0;
  g.reward.n = g.step.n = 20;
  g.reward.mean = cell.reward;
  g.reward.se = cell.reward_se;
  g.reward.sd = cell.reward_se * std::sqrt(20.0);
  g.step.mean = cell.steps;
  g.step.se = cell.steps_se;
  g.step.sd = cell.steps_se * std::sqrt(20.0);
  return g;
}

int paper_scenario(const std::string& label) {
  for (int k = 1; k <= 3; ++k)
    if (label == "grid:scenario=" + std::to_string(k)) return k;
  return 0;
}

}  // namespace xsq
