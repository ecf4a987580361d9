// The paper's figures (docs/protocol.md), for the side-by-side columns of the tables: data read
// at run time from a tab-separated file (apps/xsq-experiment/paper-figures.tsv, installed to
// share/xsq/xsq-experiment/), not compiled in.
#pragma once

#include <string>
#include <vector>

#include "xsq/experiment/experiment.hpp"

namespace xsq {

struct PaperCell {
  double reward, reward_se;  // Table 3
  double steps, steps_se;    // Table 4
};
struct PaperRow {
  std::string algorithm;   // our name: q, qlsmooth_act, qlsmooth_obs, qs, xsq
  std::string paper_name;  // the paper's: Q-Learning, QL-SmoothActions, ...
  PaperCell scenario[3];   // scenarios 1, 2, 3
};

class PaperFigures {
 public:
  // No figures: no paper columns, algorithms under their own names.
  PaperFigures() = default;
  // Reads the file: '#' comments and blank lines, then one line per algorithm and scenario,
  // "algorithm<TAB>paper name<TAB>scenario<TAB>reward<TAB>reward se<TAB>steps<TAB>steps se", each
  // (algorithm, scenario 1..3) once, every algorithm with its three scenarios. Throws Error(Io)
  // naming the path when it cannot be read and Error(Parse) "path: line L: ..." for a bad line.
  static PaperFigures load(const std::string& path);
  // The same on text (`source` names it in messages).
  static PaperFigures parse(const std::string& text, const std::string& source);

  // The rows in the file's order.
  const std::vector<PaperRow>& rows() const { return rows_; }
  // nullptr for an algorithm the paper does not report.
  const PaperRow* row(const std::string& algorithm) const;
  // (The names shown in tables are the algorithms' own display names, algorithm_display_name():
  // a new algorithm is shown by its name with or without this file.)

 private:
  std::vector<PaperRow> rows_;
};

// The paper's scenario k (1, 2 or 3) when `label` is the canonical specification of its
// environment, "grid:scenario=k" (the built-in map at cell size k, every other grid key at its
// default); 0 otherwise.
int paper_scenario(const std::string& label);

// The paper's Table 3/4 cell as a GroupSummary of 20 runs (failed = 20 when its reward is -200 with
// standard error 0), for relative_step_difference().
GroupSummary paper_summary(const PaperCell& cell);

}  // namespace xsq
