// Write-then-rename and the temporary-file cleanup on SIGINT/SIGTERM (io/atomic_file.h).
#include "io/atomic_file.h"

#include <gtest/gtest.h>
#include <signal.h>
#include <sys/wait.h>
#include <unistd.h>

#include <fstream>

#include "core/error.h"
#include "testing/testing.h"

namespace pf {
namespace {
namespace fs = std::filesystem;

TEST(AtomicFile, FailedWriteLeavesNoFile) {
  testing::TempDir tmp;
  fs::path seen;
  EXPECT_THROW(write_atomically(tmp / "out.exr",
                                [&](const fs::path& t) {
                                  seen = t;
                                  std::ofstream(t) << "half";
                                  throw Error("disk full");
                                }),
               Error);
  EXPECT_EQ(seen.extension(), ".exr");
  EXPECT_FALSE(fs::exists(seen));
  EXPECT_FALSE(fs::exists(tmp / "out.exr"));
  write_text_atomically(tmp / "ok.txt", "whole");
  EXPECT_EQ(std::distance(fs::directory_iterator(tmp.path()), fs::directory_iterator()), 1);
}

// A child process is interrupted in the middle of a write (its temporary file exists, checked): it
// dies of the signal, and neither the temporary nor the destination is left behind.
void interrupt_mid_write(int sig) {
  testing::TempDir tmp;
  int fds[2];
  ASSERT_EQ(pipe(fds), 0);
  pid_t pid = fork();
  if (pid == 0) {
    close(fds[0]);
    remove_temporaries_on_signal();
    write_atomically(tmp / "field.pfield", [&](const fs::path& t) {
      std::ofstream(t) << "partial";
      std::string s = t.string() + "\n";
      if (write(fds[1], s.data(), s.size()) < 0) _exit(3);
      for (;;) pause();
    });
    _exit(2);
  }
  close(fds[1]);
  std::string line;
  char c;
  while (read(fds[0], &c, 1) == 1 && c != '\n') line += c;
  close(fds[0]);
  ASSERT_FALSE(line.empty());
  EXPECT_TRUE(fs::exists(line)) << "the temporary file should exist before the signal";
  kill(pid, sig);
  int status = 0;
  waitpid(pid, &status, 0);
  EXPECT_TRUE(WIFSIGNALED(status) && WTERMSIG(status) == sig) << status;
  EXPECT_FALSE(fs::exists(line)) << "left " << line;
  EXPECT_FALSE(fs::exists(tmp / "field.pfield"));
}

TEST(AtomicFile, SigintRemovesTheTemporaryFile) { interrupt_mid_write(SIGINT); }
TEST(AtomicFile, SigtermRemovesTheTemporaryFile) { interrupt_mid_write(SIGTERM); }

}  // namespace
}  // namespace pf
