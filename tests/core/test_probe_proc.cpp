// The plugin probe reads other processes' /proc/<pid>/stat files while they may end. A process
// that ends between open and read makes read(2) fail with ESRCH; that must be a skipped file, not
// an exception (libstdc++'s filebuf throws from underflow there, and a plugin load then failed as
// an internal error about one time in ten under load).
#include <gtest/gtest.h>

#include <fcntl.h>
#include <signal.h>
#include <sys/wait.h>
#include <unistd.h>

#include <string>

#include "plugins/probe.hpp"

namespace {

TEST(ProbeProc, ReadsTheStatOfALiveProcess) {
  const std::string file = "/proc/" + std::to_string(::getpid()) + "/stat";
  const int fd = ::open(file.c_str(), O_RDONLY | O_CLOEXEC);
  ASSERT_GE(fd, 0);
  const std::string text = xsq::plugins::read_text_or_empty(fd);
  ::close(fd);
  EXPECT_EQ(text.rfind(std::to_string(::getpid()) + " (", 0), 0u) << text;
  EXPECT_NE(text.find(')'), std::string::npos);
}

TEST(ProbeProc, AProcessThatEndedBeforeTheReadGivesEmptyText) {
  const pid_t child = ::fork();
  ASSERT_GE(child, 0);
  if (child == 0) {
    ::pause();
    ::_exit(0);
  }
  const std::string file = "/proc/" + std::to_string(child) + "/stat";
  const int fd = ::open(file.c_str(), O_RDONLY | O_CLOEXEC);
  ASSERT_GE(fd, 0);
  ASSERT_EQ(::kill(child, SIGKILL), 0);
  int status = 0;
  ASSERT_EQ(::waitpid(child, &status, 0), child);  // reaped: its /proc entry is gone
  std::string text = "unchanged";
  EXPECT_NO_THROW(text = xsq::plugins::read_text_or_empty(fd));
  EXPECT_EQ(text, "");
  ::close(fd);
}

TEST(ProbeProc, ABadDescriptorGivesEmptyText) {
  EXPECT_EQ(xsq::plugins::read_text_or_empty(-1), "");
}

}  // namespace
