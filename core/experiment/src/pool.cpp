#include "xsq/experiment/pool.hpp"

#include <unistd.h>

#include <algorithm>
#include <array>
#include <atomic>
#include <chrono>
#include <cmath>
#include <condition_variable>
#include <cstdio>
#include <exception>
#include <mutex>
#include <set>
#include <string>
#include <thread>

namespace xsq {

namespace {

using Clock = std::chrono::steady_clock;

std::string duration_text(double seconds) {
  char buf[32];
  if (seconds < 60.0) {
    std::snprintf(buf, sizeof buf, "%.1fs", seconds);
  } else {
    const long s = std::lround(seconds);
    std::snprintf(buf, sizeof buf, "%ldm%02lds", s / 60, s % 60);
  }
  return buf;
}

class RunProgress {
 public:
  RunProgress(size_t total, bool quiet)
      : total_(total), quiet_(quiet), tty_(isatty(STDERR_FILENO) != 0), start_(Clock::now()) {}

  // Lines printed between the progress updates (a terminal's bar is redrawn after them).
  void note(const std::vector<std::string>& lines) {
    if (quiet_ || lines.empty()) return;
    if (tty_) std::fputs("\r\033[K", stderr);
    for (const std::string& l : lines) std::fprintf(stderr, "%s\n", l.c_str());
    std::fflush(stderr);
  }

  void show(size_t done, bool final) {
    if (quiet_ || total_ == 0) return;
    const double elapsed = std::chrono::duration<double>(Clock::now() - start_).count();
    const double left = done > 0 ? elapsed * static_cast<double>(total_ - done) / done : 0.0;
    if (tty_) {
      constexpr int kWidth = 30;
      const int filled = static_cast<int>(kWidth * done / total_);
      std::string bar(static_cast<size_t>(filled), '#');
      bar.append(static_cast<size_t>(kWidth - filled), '.');
      std::fprintf(stderr, "\r[%s] %zu/%zu runs  %s elapsed  %s left   ", bar.c_str(), done, total_,
                   duration_text(elapsed).c_str(), done > 0 ? duration_text(left).c_str() : "?");
      if (final) std::fputc('\n', stderr);
      std::fflush(stderr);
    } else {
      // A line at every tenth of the runs, at least once a minute, and at the end.
      const size_t tenth = done * 10 / total_;
      const auto now = Clock::now();
      if (tenth <= last_tenth_ && !final && now - last_line_ < std::chrono::seconds(60)) return;
      if (final && done == last_done_) return;
      last_tenth_ = tenth;
      last_done_ = done;
      last_line_ = now;
      std::fprintf(stderr, "xsq-experiment: %zu/%zu runs, %s elapsed, %s left\n", done, total_,
                   duration_text(elapsed).c_str(), duration_text(left).c_str());
      std::fflush(stderr);
    }
  }

 private:
  size_t total_;
  bool quiet_;
  bool tty_;
  Clock::time_point start_;
  size_t last_tenth_ = 0;
  size_t last_done_ = static_cast<size_t>(-1);
  Clock::time_point last_line_ = start_;
};

}  // namespace

std::string describe_job(const ExperimentPlan& plan, const Job& job) {
  std::string s;
  if (plan.configs.size() > 1) s += "configuration '" + plan.configs[job.config].label + "', ";
  s += "environment '" + plan.environments[job.environment].label + "', algorithm '" +
       plan.algorithms[job.algorithm] + "', seed " + std::to_string(plan.seeds[job.seed]);
  return s;
}

std::vector<std::vector<EvalPoint>> run_jobs(const ExperimentPlan& plan,
                                             const std::vector<Job>& jobs, size_t threads,
                                             const SimilarityFactory& similarities, bool quiet) {
  // A job whose run would repeat an earlier one's (a --grid key its algorithm does not read) takes
  // that run's curve; only the others run.
  const std::vector<size_t> first = first_equivalent_jobs(plan, jobs);
  std::vector<size_t> distinct;
  for (size_t i = 0; i < jobs.size(); ++i)
    if (first[i] == i) distinct.push_back(i);
  if (!quiet && distinct.size() < jobs.size())
    std::fprintf(stderr,
                 "xsq-experiment: %zu of the %zu runs repeat another run (they differ only in "
                 "keys their algorithm does not read): %zu to run, the others take their curves\n",
                 jobs.size() - distinct.size(), jobs.size(), distinct.size());
  std::vector<std::vector<EvalPoint>> results(jobs.size());
  std::vector<std::string> errors(jobs.size());
  std::atomic<size_t> next{0};
  std::atomic<bool> abort{false};
  std::mutex mutex;
  std::condition_variable cv;
  size_t done = 0;
  std::set<std::array<size_t, 3>> noted;  // under `mutex`
  std::vector<std::string> notes;         // printed by the progress loop

  const auto worker = [&]() {
    while (!abort.load()) {
      const size_t d = next.fetch_add(1);
      if (d >= distinct.size()) break;
      const size_t i = distinct[d];
      try {
        std::string memory;
        results[i] = run_job(plan, jobs[i], similarities, quiet ? nullptr : &memory);
        // The memory of a large agent, once per (configuration, environment, algorithm).
        const std::lock_guard<std::mutex> lock(mutex);
        if (!memory.empty() &&
            noted.insert({jobs[i].config, jobs[i].environment, jobs[i].algorithm}).second) {
          std::string what = "environment '" + plan.environments[jobs[i].environment].label +
                             "', algorithm '" + plan.algorithms[jobs[i].algorithm] + "'";
          if (plan.configs.size() > 1)
            what = "configuration '" + plan.configs[jobs[i].config].label + "', " + what;
          notes.push_back("xsq-experiment: memory of an agent (" + what + "): " + memory);
        }
      } catch (const std::exception& e) {
        errors[i] = e.what();
        if (errors[i].empty()) errors[i] = "unknown error";
        abort.store(true);
      }
      {
        std::lock_guard<std::mutex> lock(mutex);
        ++done;
      }
      cv.notify_one();
    }
    cv.notify_one();
  };

  const size_t n = std::max<size_t>(1, std::min(threads, distinct.size()));
  RunProgress progress(distinct.size(), quiet);
  std::vector<std::thread> pool;
  pool.reserve(n);
  for (size_t t = 0; t < n; ++t) pool.emplace_back(worker);
  {
    std::unique_lock<std::mutex> lock(mutex);
    while (done < distinct.size() && !abort.load()) {
      cv.wait_for(lock, std::chrono::milliseconds(200));
      const size_t now = done;
      std::vector<std::string> lines;
      lines.swap(notes);
      lock.unlock();
      progress.note(lines);
      progress.show(now, false);
      lock.lock();
    }
  }
  for (auto& t : pool) t.join();
  progress.note(notes);
  progress.show(done, true);
  for (size_t i = 0; i < jobs.size(); ++i)
    if (!errors[i].empty())
      throw RunError("run failed (" + describe_job(plan, jobs[i]) + "): " + errors[i]);
  for (size_t i = 0; i < jobs.size(); ++i)
    if (first[i] != i) results[i] = results[first[i]];
  return results;
}

}  // namespace xsq
