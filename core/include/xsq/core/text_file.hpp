// Bounded reading of the text files the library and its tools take from users (map files, MDP
// files, experiment part files): only a regular file is opened (a FIFO, a device such as
// /dev/zero or a folder is refused without blocking), and its size is checked against a cap before
// anything is allocated.
#pragma once

#include <cstddef>
#include <string>

namespace xsq {

// The cap GridMap::load applies to a map file: 16 MiB.
inline constexpr size_t kMapMaxBytes = size_t{16} << 20;

// A character as the parsers name it in a message, never copied raw when it is not printable
// ASCII: "'x'" for a printable one, else "with code 0 (0x00)" (a NUL would cut a C string, a CR
// would garble a terminal). The map and MDP parsers' "unknown character ..." messages.
std::string describe_char(unsigned char ch);

// "16 MiB" for a whole number of MiB, else "N bytes".
std::string byte_size_text(size_t bytes);

// The whole content of the regular file `path`. `what` names the file in messages ("map file",
// "MDP file", "part"). Throws Error(Io) "cannot open <what> '<path>': <reason>" when it cannot be
// opened or is not a regular file (naming its kind: "it is a FIFO, not a regular file"), "cannot
// read ..." when reading fails, and Error(Parse) "<path>: N bytes is more than the <what> size cap
// of <max_bytes>" when it is larger than `max_bytes`, before reading it.
std::string read_text_file(const std::string& path, size_t max_bytes, const std::string& what);

// Throws Error(Io) "cannot write <what> '<path>': it is <kind>, not a regular file; only a regular
// file is replaced" when `path` exists and is not a regular file (a FIFO, a character or block
// device, a folder, a socket), and "...: it is a symbolic link; saving replaces the link, not its
// target: give the target's path" for a symbolic link (lstat: the link itself, whatever it points
// to). A path that does not exist passes. What every writer of a file by atomic replace checks.
void check_replaceable(const std::string& path, const std::string& what);

// Replaces the file `path` with `bytes` crash-safely: at every instant `path` is either its old
// content or wholly the new one, also across a kill or a power loss. The bytes go to a temporary
// file ".<name>.tmp-<pid>" in the same folder, which is fsync'ed, renamed over `path`, and the
// folder fsync'ed. Temporary files of that name left by processes that are gone are removed first.
// Only a regular file or nothing is replaced: check_replaceable(path, what) runs before the
// temporary file is made and again before the rename. Throws Error(Io) "cannot write <what>
// '<file>': <reason>" ("cannot write '<file>'" when `what` is empty), the temporary file removed.
void write_file_atomic(const std::string& path, const std::string& bytes, const std::string& what);

// Test-only fault injection (the I/O torture tests, as curl's and SQLite's): every write, fsync,
// open, close, rename or link of write_file_atomic, of the runner's output files and of its final
// move, and one allocation of write_file_atomic, is a fault point. When injection is on, the n-th
// fault point passed fails (an I/O call with EIO, the allocation with std::bad_alloc), once. It is
// on after set_io_fault(n) with n >= 1, or when the environment variable XSQ_FAULT_INJECT=n was set
// when the first fault point was reached (a process of the runner). Not in the C ABI.
namespace testing_only {
// Arms injection at the n-th fault point from now (0: off); resets the count of points passed.
void set_io_fault(long n);
// The fault points passed since set_io_fault (or the start).
long io_fault_points();
// A fault point: true (errno = EIO) when this one is to fail.
bool io_fault();
// A fault point of an allocation: throws std::bad_alloc when this one is to fail.
void alloc_fault();
}  // namespace testing_only

}  // namespace xsq
