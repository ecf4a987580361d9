#include "xsq/core/text_file.hpp"

#include <fcntl.h>
#include <sys/stat.h>
#include <unistd.h>

#include <algorithm>
#include <cerrno>
#include <cstring>

#include "xsq/core/error.hpp"

namespace xsq {

namespace {

const char* kind_of(mode_t mode) {
  if (S_ISDIR(mode)) return "a directory";
  if (S_ISFIFO(mode)) return "a FIFO";
  if (S_ISCHR(mode)) return "a character device";
  if (S_ISBLK(mode)) return "a block device";
  if (S_ISSOCK(mode)) return "a socket";
  return "not a regular file";
}

// Closes the descriptor on every path out.
struct Fd {
  int fd;
  ~Fd() {
    if (fd >= 0) ::close(fd);
  }
};

}  // namespace

std::string byte_size_text(size_t bytes) {
  if (bytes % (size_t{1} << 20) == 0) return std::to_string(bytes >> 20) + " MiB";
  return std::to_string(bytes) + " bytes";
}

std::string read_text_file(const std::string& path, size_t max_bytes, const std::string& what) {
  const std::string name = what + " '" + path + "'";
  const auto io = [&](const char* verb, const std::string& why) {
    fail(ErrorCode::Io, std::string(verb) + " " + name + ": " + why);
  };
  // stat() first: it does not open, so a FIFO cannot block it.
  struct stat st {};
  if (::stat(path.c_str(), &st) != 0) io("cannot open", std::strerror(errno));
  if (!S_ISREG(st.st_mode))
    io("cannot open", std::string("it is ") + kind_of(st.st_mode) + ", not a regular file");
  // O_NONBLOCK: should the path have become a FIFO since, opening it does not wait for a writer.
  Fd f{::open(path.c_str(), O_RDONLY | O_NOCTTY | O_NONBLOCK | O_CLOEXEC)};
  if (f.fd < 0) io("cannot open", std::strerror(errno));
  if (::fstat(f.fd, &st) != 0) io("cannot read", std::strerror(errno));
  if (!S_ISREG(st.st_mode))
    io("cannot open", std::string("it is ") + kind_of(st.st_mode) + ", not a regular file");
  const auto too_big = [&](const std::string& size) {
    fail(ErrorCode::Parse, path + ": " + size + " is more than the " + what + " size cap of " +
                               byte_size_text(max_bytes));
  };
  if (static_cast<unsigned long long>(st.st_size) > max_bytes)
    too_big(std::to_string(static_cast<long long>(st.st_size)) + " bytes");
  std::string text;
  text.resize(static_cast<size_t>(st.st_size));
  size_t have = 0;
  // Read to the end, not to the size of fstat: the file may grow (or be a /proc file of size 0),
  // but never past the cap.
  while (true) {
    if (have == text.size()) {
      if (text.size() > max_bytes) too_big("more than " + std::to_string(max_bytes) + " bytes");
      text.resize(std::min(max_bytes + 1, std::max<size_t>(4096, text.size() * 2)));
    }
    const ssize_t n = ::read(f.fd, &text[have], text.size() - have);
    if (n < 0) {
      if (errno == EINTR) continue;
      io("cannot read", std::strerror(errno));
    }
    if (n == 0) break;
    have += static_cast<size_t>(n);
  }
  if (have > max_bytes) too_big("more than " + std::to_string(max_bytes) + " bytes");
  text.resize(have);
  return text;
}

}  // namespace xsq
