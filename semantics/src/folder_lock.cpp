// FolderLock (folder_lock.hpp): flock(2) on FOLDER/.lock, the holder's record in the file.
#include "fmea/semantics/folder_lock.hpp"

#include <nlohmann/json.hpp>

#include <fcntl.h>
#include <sys/file.h>
#include <sys/stat.h>
#include <unistd.h>

#include <cctype>
#include <cerrno>
#include <cstring>
#include <ctime>
#include <filesystem>
#include <stdexcept>
#include <utility>

namespace fmea::semantics {
namespace {

namespace fs = std::filesystem;
using nlohmann::json;

// A descriptor of the lock file and whether the lock was refused (then the descriptor is kept
// open to read the holder's record, and closed by the caller).
struct Attempt {
  int fd = -1;
  bool refused = false;
};

// Opens `path` (created if missing) and takes `operation` (LOCK_EX or LOCK_SH) without waiting.
Attempt try_lock(const std::string& path, int operation) {
  for (;;) {
    // O_NONBLOCK: a FIFO in the lock file's place must not block the open; O_NOFOLLOW: nor may a
    // symbolic link send the record elsewhere.
    const int fd =
        ::open(path.c_str(), O_RDWR | O_CREAT | O_CLOEXEC | O_NOFOLLOW | O_NONBLOCK, 0644);
    if (fd < 0) {
      throw std::runtime_error(path + ": cannot open the lock file: " + std::strerror(errno));
    }
    struct stat held {};
    if (::fstat(fd, &held) != 0 || !S_ISREG(held.st_mode)) {
      ::close(fd);
      throw std::runtime_error(path + ": the lock file is not a regular file; remove it");
    }
    if (::flock(fd, operation | LOCK_NB) != 0) {
      const int err = errno;
      if (err == EWOULDBLOCK) return {fd, true};
      ::close(fd);
      if (err == EINTR) continue;
      throw std::runtime_error(path + ": cannot lock: " + std::strerror(err));
    }
    // A holder that ended removed the file after it was opened here: this lock is on a file
    // nobody will open again. Take the one the name leads to now.
    struct stat named {};
    if (::stat(path.c_str(), &named) == 0 && named.st_dev == held.st_dev &&
        named.st_ino == held.st_ino) {
      return {fd, false};
    }
    ::close(fd);
  }
}

std::string utc_now() {
  const std::time_t now = std::time(nullptr);
  std::tm tm{};
  ::gmtime_r(&now, &tm);
  char text[32];
  std::strftime(text, sizeof text, "%Y-%m-%dT%H:%M:%SZ", &tm);
  return text;
}

std::string host_name() {
  char name[256] = {};
  if (::gethostname(name, sizeof name - 1) != 0) return "?";
  return name;
}

void write_record(int fd, const std::string& path, const std::string& holder) {
  const std::string record = json{{"pid", static_cast<long long>(::getpid())},
                                  {"host", host_name()},
                                  {"since", utc_now()},
                                  {"holder", holder}}
                                 .dump(-1, ' ', false, json::error_handler_t::replace) +
                             "\n";
  if (::ftruncate(fd, 0) != 0 ||
      ::pwrite(fd, record.data(), record.size(), 0) != static_cast<ssize_t>(record.size())) {
    throw std::runtime_error(path + ": cannot write the lock file: " + std::strerror(errno));
  }
}

// "fmeanet train, pid 1234 on host x since 2026-12-22T02:10:00Z" from a lock file's record;
// empty if there is none (a holder that has not written it yet, or a share: see FolderLock).
std::string describe_record(int fd) {
  char bytes[4096];
  const ssize_t n = ::pread(fd, bytes, sizeof bytes, 0);
  if (n <= 0) return "";
  const json record = json::parse(bytes, bytes + n, nullptr, /*allow_exceptions=*/false);
  if (!record.is_object()) return "a process whose lock record cannot be read";
  const auto text = [&](const char* key) {
    const auto it = record.find(key);
    return it != record.end() && it->is_string() ? it->get<std::string>() : std::string("?");
  };
  const auto pid = record.find("pid");
  return text("holder") + ", pid " +
         (pid != record.end() && pid->is_number_integer() ? std::to_string(pid->get<long long>())
                                                          : std::string("?")) +
         " on host " + text("host") + " since " + text("since");
}

// The records of the shares of a split run in `folder` (FOLDER/.lock.<share>), "; "-separated.
// Read, not probed with a lock (a probe could refuse a share starting at that moment): a share
// killed earlier may still be listed.
std::string describe_shares(const std::string& folder) {
  const std::string prefix = std::string(kFolderLockFile) + ".";
  std::string shares;
  std::error_code ec;
  for (const auto& entry : fs::directory_iterator(folder, ec)) {
    const std::string name = entry.path().filename().string();
    if (name.rfind(prefix, 0) != 0) continue;
    const int fd = ::open(entry.path().c_str(), O_RDONLY | O_CLOEXEC | O_NOFOLLOW | O_NONBLOCK);
    if (fd < 0) continue;
    struct stat st {};
    const std::string who = ::fstat(fd, &st) == 0 && S_ISREG(st.st_mode) ? describe_record(fd) : "";
    ::close(fd);
    if (!who.empty()) shares += (shares.empty() ? "" : "; ") + who;
  }
  return shares;
}

[[noreturn]] void refuse(const std::string& folder, std::string who, const std::string& lock_file) {
  if (who.empty()) who = "a process that has not recorded itself in the lock file yet";
  throw FolderInUseError(folder + " is in use by another run (" + who + "; lock file " + lock_file +
                         "); one run per folder: wait for that run to end, or choose another "
                         "output folder");
}

}  // namespace

FolderLock::FolderLock(const std::string& folder, const std::string& holder,
                       const std::string& share) {
  if (folder.empty()) throw std::invalid_argument("folder lock: the folder path is empty");
  for (const char c : share) {
    if (!std::isalnum(static_cast<unsigned char>(c)) && c != '-' && c != '_') {
      throw std::invalid_argument("folder lock share '" + share +
                                  "': expected letters, digits, '-' and '_' only");
    }
  }
  std::error_code ec;
  if (fs::exists(folder, ec) && !fs::is_directory(folder, ec)) {
    throw std::runtime_error(folder + ": exists and is not a folder");
  }
  fs::create_directories(folder, ec);
  if (ec) throw std::runtime_error(folder + ": cannot create the folder: " + ec.message());
  whole_path_ = (fs::path(folder) / kFolderLockFile).string();
  const Attempt whole = try_lock(whole_path_, share.empty() ? LOCK_EX : LOCK_SH);
  if (whole.refused) {
    std::string who = describe_record(whole.fd);
    ::close(whole.fd);
    // Held shared: the shares of a split run, each recorded in its own file.
    if (who.empty() && share.empty()) who = describe_shares(folder);
    refuse(folder, who, whole_path_);
  }
  whole_fd_ = whole.fd;
  try {
    if (share.empty()) {
      write_record(whole_fd_, whole_path_, holder);
      return;
    }
    // A share never records itself here; a record left by a whole-folder run that was killed
    // would name it as the holder of a lock it no longer has.
    if (::ftruncate(whole_fd_, 0) != 0) {
      throw std::runtime_error(whole_path_ +
                               ": cannot clear the lock file: " + std::strerror(errno));
    }
    share_path_ = whole_path_ + "." + share;
    const Attempt mine = try_lock(share_path_, LOCK_EX);
    if (mine.refused) {
      const std::string who = describe_record(mine.fd);
      ::close(mine.fd);
      refuse(folder, who, share_path_);
    }
    share_fd_ = mine.fd;
    write_record(share_fd_, share_path_, holder + " (share " + share + ")");
  } catch (...) {
    release();
    throw;
  }
}

FolderLock::~FolderLock() { release(); }

FolderLock::FolderLock(FolderLock&& other) noexcept
    : whole_path_(std::move(other.whole_path_)),
      share_path_(std::move(other.share_path_)),
      whole_fd_(std::exchange(other.whole_fd_, -1)),
      share_fd_(std::exchange(other.share_fd_, -1)) {}

FolderLock& FolderLock::operator=(FolderLock&& other) noexcept {
  if (this != &other) {
    release();
    whole_path_ = std::move(other.whole_path_);
    share_path_ = std::move(other.share_path_);
    whole_fd_ = std::exchange(other.whole_fd_, -1);
    share_fd_ = std::exchange(other.share_fd_, -1);
  }
  return *this;
}

void FolderLock::release() noexcept {
  // A file is removed only under an exclusive lock, so no other holder has it; one that opened
  // it meanwhile finds the name gone or leading to a new file, and takes that (try_lock).
  if (share_fd_ >= 0) {
    ::unlink(share_path_.c_str());
    ::close(share_fd_);
    share_fd_ = -1;
  }
  if (whole_fd_ >= 0) {
    // The last share removes FOLDER/.lock too (a failed upgrade only means others remain).
    if (share_path_.empty() || ::flock(whole_fd_, LOCK_EX | LOCK_NB) == 0) {
      ::unlink(whole_path_.c_str());
    }
    ::close(whole_fd_);
    whole_fd_ = -1;
  }
}

}  // namespace fmea::semantics
