// One run per folder (issue 30, class 5): FolderLock refuses a second holder, in this process or
// another, naming the first; a holder killed with SIGKILL leaves the folder free (a resumed run
// needs no clean-up); child processes do not inherit the lock; shares of a split run coexist.
#include "fmea/semantics/folder_lock.hpp"

#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include <signal.h>
#include <spawn.h>
#include <sys/stat.h>
#include <sys/wait.h>
#include <unistd.h>

#include <cerrno>
#include <filesystem>
#include <fstream>
#include <optional>
#include <sstream>
#include <string>

extern char** environ;

namespace fmea::semantics {
namespace {

namespace fs = std::filesystem;
using ::testing::AllOf;
using ::testing::HasSubstr;
using ::testing::Not;

std::string read_text(const fs::path& path) {
  std::ifstream in(path);
  std::stringstream text;
  text << in.rdbuf();
  return text.str();
}

// A process that takes the lock of a folder (optionally starting a `sleep` child first, which
// would inherit the lock if its descriptor were inheritable) and then waits to be killed.
class Holder {
 public:
  Holder(const std::string& folder, const std::string& holder, bool with_child = false) {
    int ready[2];
    if (::pipe(ready) != 0) throw std::runtime_error("pipe failed");
    pid_ = ::fork();
    if (pid_ < 0) throw std::runtime_error("fork failed");
    if (pid_ == 0) {
      ::close(ready[0]);
      try {
        FolderLock lock(folder, holder);
        pid_t child = 0;
        if (with_child) {
          char* argv[] = {const_cast<char*>("sleep"), const_cast<char*>("60"), nullptr};
          if (posix_spawnp(&child, "sleep", nullptr, nullptr, argv, environ) != 0) ::_exit(3);
        }
        if (::write(ready[1], &child, sizeof child) != sizeof child) ::_exit(2);
        for (;;) ::pause();
      } catch (...) {
        ::_exit(1);
      }
    }
    ::close(ready[1]);
    pid_t child = 0;
    const bool locked = ::read(ready[0], &child, sizeof child) == sizeof child;
    ::close(ready[0]);
    if (!locked) {
      wait();
      throw std::runtime_error("the holder process could not take the lock of " + folder);
    }
    if (child > 0) child_ = child;
  }
  ~Holder() {
    if (pid_ > 0) {
      ::kill(pid_, SIGKILL);
      wait();
    }
    if (child_) {
      ::kill(*child_, SIGKILL);
      ::waitpid(*child_, nullptr, 0);
    }
  }
  Holder(const Holder&) = delete;
  Holder& operator=(const Holder&) = delete;

  pid_t pid() const { return pid_; }
  // SIGKILL, as a crash or the OOM killer would end it: no destructor, no clean-up.
  void kill() {
    ::kill(pid_, SIGKILL);
    wait();
  }

 private:
  void wait() {
    while (::waitpid(pid_, nullptr, 0) < 0 && errno == EINTR) {
    }
    pid_ = -1;
  }
  pid_t pid_ = -1;
  std::optional<pid_t> child_;  // the holder's `sleep`, which outlives it (reparented)
};

class FolderLockTest : public ::testing::Test {
 protected:
  void SetUp() override {
    dir_ = fs::temp_directory_path() /
           ("fmea_folder_lock_" + std::to_string(::getpid()) + "_" +
            ::testing::UnitTest::GetInstance()->current_test_info()->name());
    fs::remove_all(dir_);
    fs::create_directories(dir_);
  }
  void TearDown() override { fs::remove_all(dir_); }

  // The message of the refusal of `folder` (a failure if the lock is taken).
  static std::string refusal(const std::string& folder, const std::string& share = "") {
    try {
      FolderLock lock(folder, "the second run", share);
    } catch (const FolderInUseError& e) {
      return e.what();
    }
    ADD_FAILURE() << folder << " was locked a second time";
    return "";
  }

  fs::path dir_;
};

TEST_F(FolderLockTest, ASecondHolderInThisProcessIsRefusedNamingTheFirst) {
  const std::string out = (dir_ / "run").string();
  const FolderLock first(out, "fmeanet train (fmea-net, seed 3)");
  EXPECT_EQ(first.lock_file(), out + "/.lock");
  EXPECT_THAT(refusal(out),
              AllOf(HasSubstr(out +
                              " is in use by another run (fmeanet train (fmea-net, seed 3), "
                              "pid " +
                              std::to_string(::getpid()) + " on host "),
                    HasSubstr("; lock file " + out + "/.lock); one run per folder")));
}

TEST_F(FolderLockTest, AnotherProcessIsRefusedUntilTheHolderIsKilledThenTheFolderIsFree) {
  const std::string out = (dir_ / "run").string();
  Holder holder(out, "fmeanet train");
  const std::string message = refusal(out);
  EXPECT_THAT(message,
              HasSubstr("(fmeanet train, pid " + std::to_string(holder.pid()) + " on host "));
  EXPECT_THAT(message, HasSubstr(" since 20"));  // the UTC start, 2026-12-22T02:10:00Z
  const pid_t killed = holder.pid();
  holder.kill();
  // The record of the killed run is still there, but no lock: the next run (a resume) takes it
  // and records itself.
  EXPECT_THAT(read_text(dir_ / "run" / ".lock"), HasSubstr("\"pid\":" + std::to_string(killed)));
  const FolderLock resumed(out, "fmeanet train --resume");
  EXPECT_THAT(read_text(dir_ / "run" / ".lock"),
              AllOf(HasSubstr("\"pid\":" + std::to_string(::getpid())),
                    HasSubstr("\"holder\":\"fmeanet train --resume\"")));
}

TEST_F(FolderLockTest, ChildProcessesDoNotInheritTheLock) {
  // The children of `fmeanet reproduce` outlive a parent that was killed; they must not keep its
  // folder locked.
  const std::string out = (dir_ / "reproduce").string();
  Holder holder(out, "fmeanet reproduce", /*with_child=*/true);
  holder.kill();  // its `sleep` child still runs
  EXPECT_NO_THROW(FolderLock(out, "fmeanet reproduce"));
}

TEST_F(FolderLockTest, ALockEndedNormallyRemovesItsFileAndFreesTheFolder) {
  const std::string out = (dir_ / "run").string();
  {
    const FolderLock lock(out, "first");
    EXPECT_TRUE(fs::exists(dir_ / "run" / ".lock"));
  }
  EXPECT_FALSE(fs::exists(dir_ / "run" / ".lock"));
  const FolderLock again(out, "second");
  EXPECT_THAT(read_text(dir_ / "run" / ".lock"), HasSubstr("\"holder\":\"second\""));
}

TEST_F(FolderLockTest, AMovedLockStaysHeld) {
  const std::string out = (dir_ / "run").string();
  std::optional<FolderLock> kept;
  {
    FolderLock lock(out, "first");
    kept.emplace(std::move(lock));
  }
  EXPECT_THAT(refusal(out), HasSubstr("(first, pid "));
  kept.reset();
  EXPECT_NO_THROW(FolderLock(out, "second"));
}

TEST_F(FolderLockTest, SharesRunSideBySideButNotBesideAWholeFolderRun) {
  const std::string out = (dir_ / "reproduce").string();
  {
    std::optional<FolderLock> rank0(std::in_place, out, "fmeanet reproduce", "rank-0-of-2");
    const FolderLock rank1(out, "fmeanet reproduce", "rank-1-of-2");
    // The same share twice is refused, naming its own lock file.
    EXPECT_THAT(refusal(out, "rank-1-of-2"),
                AllOf(HasSubstr("(fmeanet reproduce (share rank-1-of-2), pid "),
                      HasSubstr("lock file " + out + "/.lock.rank-1-of-2)")));
    // A whole-folder run is refused, naming every share.
    const std::string whole = refusal(out);
    EXPECT_THAT(whole, AllOf(HasSubstr("fmeanet reproduce (share rank-0-of-2), pid "),
                             HasSubstr("fmeanet reproduce (share rank-1-of-2), pid "),
                             HasSubstr("lock file " + out + "/.lock)")));
    rank0.reset();
    EXPECT_FALSE(fs::exists(dir_ / "reproduce" / ".lock.rank-0-of-2"));
    EXPECT_TRUE(fs::exists(dir_ / "reproduce" / ".lock"));  // rank 1 still holds it
    EXPECT_THAT(refusal(out), Not(HasSubstr("rank-0-of-2")));
  }
  // The last share removed the folder's lock file; a whole-folder run now keeps shares out.
  EXPECT_FALSE(fs::exists(dir_ / "reproduce" / ".lock"));
  const FolderLock whole(out, "fmeanet reproduce --out x");
  EXPECT_THAT(refusal(out, "rank-0-of-2"), HasSubstr("(fmeanet reproduce --out x, pid "));
}

TEST_F(FolderLockTest, AShareClearsTheRecordOfAKilledWholeFolderRun) {
  const std::string out = (dir_ / "reproduce").string();
  Holder(out, "killed earlier").kill();
  const FolderLock share(out, "fmeanet reproduce", "rank-0-of-2");
  // A whole-folder run refused now names the live share, not the dead run.
  EXPECT_THAT(refusal(out),
              AllOf(HasSubstr("share rank-0-of-2"), Not(HasSubstr("killed earlier"))));
}

TEST_F(FolderLockTest, CreatesTheFolderAndRefusesWhatIsNotAFolderOrALockFile) {
  const std::string nested = (dir_ / "a" / "b" / "run").string();
  { const FolderLock lock(nested, "x"); }
  EXPECT_TRUE(fs::is_directory(nested));

  std::ofstream(dir_ / "file") << "not a folder";
  EXPECT_THAT(
      [&] { FolderLock((dir_ / "file").string(), "x"); },
      ::testing::ThrowsMessage<std::runtime_error>(HasSubstr("file: exists and is not a folder")));
  // A FIFO in the lock file's place is refused at once (opening it must not wait for a writer).
  fs::create_directories(dir_ / "fifo");
  ASSERT_EQ(::mkfifo((dir_ / "fifo" / ".lock").c_str(), 0600), 0);
  EXPECT_THAT([&] { FolderLock((dir_ / "fifo").string(), "x"); },
              ::testing::ThrowsMessage<std::runtime_error>(
                  HasSubstr("fifo/.lock: the lock file is not a regular file")));
  EXPECT_THAT([&] { FolderLock(nested, "x", "../escape"); },
              ::testing::ThrowsMessage<std::invalid_argument>(HasSubstr("'../escape'")));
}

}  // namespace
}  // namespace fmea::semantics
