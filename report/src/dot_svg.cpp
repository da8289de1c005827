#include "fmea/report/html_report.hpp"

#include <cerrno>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <fcntl.h>
#include <spawn.h>
#include <stdexcept>
#include <sys/wait.h>
#include <unistd.h>

extern char** environ;

namespace fmea::report {
namespace {

// A temporary file that is removed when this goes out of scope.
struct TempFile {
  std::string path;
  int fd = -1;
  explicit TempFile(const char* suffix_free_template) : path(suffix_free_template) {
    fd = ::mkstemp(path.data());
    if (fd < 0) {
      throw std::runtime_error("graph drawing: cannot create a temporary file in " +
                               std::string(std::getenv("TMPDIR") ? std::getenv("TMPDIR") : "/tmp") +
                               ": " + std::strerror(errno));
    }
  }
  ~TempFile() {
    if (fd >= 0) ::close(fd);
    ::unlink(path.c_str());
  }
  void write_all(const std::string& text) {
    std::size_t done = 0;
    while (done < text.size()) {
      const ssize_t n = ::write(fd, text.data() + done, text.size() - done);
      if (n < 0 && errno == EINTR) continue;
      if (n < 0) throw std::runtime_error("graph drawing: write " + path + ": " + std::strerror(errno));
      done += static_cast<std::size_t>(n);
    }
  }
  std::string read_all() const {
    std::string out;
    char buf[65536];
    ::lseek(fd, 0, SEEK_SET);
    for (;;) {
      const ssize_t n = ::read(fd, buf, sizeof buf);
      if (n < 0 && errno == EINTR) continue;
      if (n < 0) throw std::runtime_error("graph drawing: read " + path + ": " + std::strerror(errno));
      if (n == 0) break;
      out.append(buf, static_cast<std::size_t>(n));
    }
    return out;
  }
};

std::string temp_template() {
  const char* dir = std::getenv("TMPDIR");
  return std::string(dir && *dir ? dir : "/tmp") + "/fmeanet-dot-XXXXXX";
}

}  // namespace

std::string dot_to_svg(const std::string& dot_text) {
  TempFile input(temp_template().c_str());
  input.write_all(dot_text);
  TempFile output(temp_template().c_str());
  TempFile errors(temp_template().c_str());
  const std::string out_flag = "-o" + output.path;
  char* argv[] = {const_cast<char*>("dot"), const_cast<char*>("-Tsvg"),
                  const_cast<char*>(out_flag.c_str()), const_cast<char*>(input.path.c_str()),
                  nullptr};
  posix_spawn_file_actions_t actions;
  posix_spawn_file_actions_init(&actions);
  posix_spawn_file_actions_adddup2(&actions, errors.fd, STDERR_FILENO);
  pid_t pid = 0;
  const int rc = posix_spawnp(&pid, "dot", &actions, nullptr, argv, environ);
  posix_spawn_file_actions_destroy(&actions);
  if (rc != 0) {
    throw std::runtime_error(std::string("graph drawing: cannot run Graphviz's \"dot\": ") +
                             std::strerror(rc) +
                             " (install it: apt-get install graphviz, or scripts/install-deps.sh)");
  }
  int status = 0;
  while (::waitpid(pid, &status, 0) < 0) {
    if (errno != EINTR) throw std::runtime_error("graph drawing: waitpid: " + std::string(std::strerror(errno)));
  }
  if (!WIFEXITED(status) || WEXITSTATUS(status) != 0) {
    std::string message = errors.read_all();
    if (message.size() > 2000) message.resize(2000);
    if (WIFEXITED(status) && WEXITSTATUS(status) == 127) {
      throw std::runtime_error("graph drawing: Graphviz's \"dot\" was not found (install it: "
                               "apt-get install graphviz, or scripts/install-deps.sh)");
    }
    throw std::runtime_error("graph drawing: dot -Tsvg failed (" +
                             (WIFEXITED(status) ? "exit status " + std::to_string(WEXITSTATUS(status))
                                                : std::string("killed by a signal")) +
                             "): " + message);
  }
  std::string svg = output.read_all();
  const auto start = svg.find("<svg");
  if (start == std::string::npos) {
    throw std::runtime_error("graph drawing: dot -Tsvg wrote no <svg> element");
  }
  return svg.substr(start);
}

}  // namespace fmea::report
