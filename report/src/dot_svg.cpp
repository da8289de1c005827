// Graphviz's `dot -Tsvg` as a child process (html_report.hpp): the DOT text goes in through a
// pipe and the SVG comes back through another, so nothing is left on disk however this process
// ends; the child is bounded by a size guard before it starts and a deadline while it runs.
#include "fmea/report/html_report.hpp"

#include <fcntl.h>
#include <poll.h>
#include <signal.h>
#include <spawn.h>
#include <sys/wait.h>
#include <unistd.h>

#include <algorithm>
#include <cerrno>
#include <chrono>
#include <cstdio>
#include <cstring>
#include <stdexcept>
#include <string>

extern char** environ;

namespace fmea::report {
namespace {

using Clock = std::chrono::steady_clock;

// dot's messages are kept up to this many bytes; its SVG up to this many (a drawing within
// DrawingLimits::max_elements is a few megabytes).
constexpr std::size_t kMaxMessageBytes = 2000;
constexpr std::size_t kMaxSvgBytes = std::size_t{256} << 20;

// "300,004".
std::string with_commas(std::size_t n) {
  std::string digits = std::to_string(n), out;
  for (std::size_t i = 0; i < digits.size(); ++i) {
    if (i > 0 && (digits.size() - i) % 3 == 0) out += ',';
    out += digits[i];
  }
  return out;
}

// "1 cause", "3,000 modes".
std::string counted(std::size_t n, const std::string& noun) {
  return with_commas(n) + " " + noun + (n == 1 ? "" : "s");
}

std::string seconds_text(double s) {
  char text[32];
  std::snprintf(text, sizeof text, "%g", s);
  return text;
}

// Statements of a DOT text (nodes, edges, attributes): the semicolons outside quoted strings.
std::size_t count_statements(const std::string& dot) {
  std::size_t n = 0;
  bool quoted = false;
  for (std::size_t i = 0; i < dot.size(); ++i) {
    const char c = dot[i];
    if (quoted) {
      if (c == '\\') {
        ++i;
      } else if (c == '"') {
        quoted = false;
      }
    } else if (c == '"') {
      quoted = true;
    } else if (c == ';') {
      ++n;
    }
  }
  return n;
}

// A pipe whose ends close with it; both ends close-on-exec (the child gets its own copies).
struct Pipe {
  int fd[2] = {-1, -1};
  Pipe() {
    if (::pipe2(fd, O_CLOEXEC) != 0) {
      throw std::runtime_error(std::string("graph drawing: cannot create a pipe: ") +
                               std::strerror(errno));
    }
  }
  ~Pipe() {
    close_end(0);
    close_end(1);
  }
  void close_end(int i) {
    if (fd[i] >= 0) ::close(fd[i]);
    fd[i] = -1;
  }
};

// SIGPIPE blocked in this thread while it writes to dot (a dot that exits early must make the
// write fail with EPIPE, not end this process); a SIGPIPE raised meanwhile is consumed.
class BlockSigpipe {
 public:
  BlockSigpipe() {
    sigemptyset(&pipe_);
    sigaddset(&pipe_, SIGPIPE);
    sigset_t pending;
    sigpending(&pending);
    was_pending_ = sigismember(&pending, SIGPIPE) == 1;
    pthread_sigmask(SIG_BLOCK, &pipe_, &old_);
  }
  ~BlockSigpipe() {
    if (!was_pending_) {
      const timespec zero{0, 0};
      while (sigtimedwait(&pipe_, nullptr, &zero) > 0) {
      }
    }
    pthread_sigmask(SIG_SETMASK, &old_, nullptr);
  }
  const sigset_t& old_mask() const { return old_; }

 private:
  sigset_t pipe_{}, old_{};
  bool was_pending_ = false;
};

// The child, killed and reaped if it is still running when this goes out of scope.
struct Child {
  pid_t pid = -1;
  int status = 0;
  ~Child() {
    if (pid > 0) {
      ::kill(pid, SIGKILL);
      reap();
    }
  }
  void reap() {
    while (::waitpid(pid, &status, 0) < 0 && errno == EINTR) {
    }
    pid = -1;
  }
};

}  // namespace

std::string dot_to_svg(const std::string& dot_text, const DrawingLimits& limits) {
  if (!(limits.timeout_seconds > 0.0 && limits.timeout_seconds < 1e6)) {
    throw std::invalid_argument("graph drawing: timeout_seconds must be in (0, 1e6), got " +
                                seconds_text(limits.timeout_seconds));
  }
  const std::size_t statements = count_statements(dot_text);
  if (statements > limits.max_elements) {
    throw DrawingSkipped("graph drawing: not drawn: the DOT text has " + with_commas(statements) +
                         " statements (nodes and links), more than the " +
                         with_commas(limits.max_elements) +
                         " Graphviz lays out in reasonable time");
  }
  Pipe in, out, err;
  BlockSigpipe no_sigpipe;
  posix_spawn_file_actions_t actions;
  posix_spawn_file_actions_init(&actions);
  posix_spawn_file_actions_adddup2(&actions, in.fd[0], STDIN_FILENO);
  posix_spawn_file_actions_adddup2(&actions, out.fd[1], STDOUT_FILENO);
  posix_spawn_file_actions_adddup2(&actions, err.fd[1], STDERR_FILENO);
  // dot starts with this thread's signal mask as it was (SIGPIPE not blocked).
  posix_spawnattr_t attributes;
  posix_spawnattr_init(&attributes);
  posix_spawnattr_setsigmask(&attributes, &no_sigpipe.old_mask());
  posix_spawnattr_setflags(&attributes, POSIX_SPAWN_SETSIGMASK);
  char* argv[] = {const_cast<char*>("dot"), const_cast<char*>("-Tsvg"), nullptr};
  Child child;
  const int rc = posix_spawnp(&child.pid, "dot", &actions, &attributes, argv, environ);
  posix_spawn_file_actions_destroy(&actions);
  posix_spawnattr_destroy(&attributes);
  if (rc != 0) {
    child.pid = -1;
    throw std::runtime_error(std::string("graph drawing: cannot run Graphviz's \"dot\": ") +
                             std::strerror(rc) +
                             " (install it: apt-get install graphviz, or scripts/install-deps.sh)");
  }
  in.close_end(0);
  out.close_end(1);
  err.close_end(1);
  for (const int fd : {in.fd[1], out.fd[0], err.fd[0]}) {
    ::fcntl(fd, F_SETFL, ::fcntl(fd, F_GETFL) | O_NONBLOCK);
  }

  // Feed the DOT text, collect the SVG and the messages, until dot closes its outputs or the
  // deadline passes.
  const auto deadline = Clock::now() + std::chrono::duration_cast<Clock::duration>(
                                           std::chrono::duration<double>(limits.timeout_seconds));
  std::string svg, message;
  std::size_t written = 0;
  if (dot_text.empty()) in.close_end(1);
  char buffer[65536];
  while (out.fd[0] >= 0 || err.fd[0] >= 0) {
    const auto left =
        std::chrono::duration_cast<std::chrono::milliseconds>(deadline - Clock::now());
    if (left.count() <= 0) {
      throw DrawingSkipped("graph drawing: not drawn: Graphviz's dot did not finish within " +
                           seconds_text(limits.timeout_seconds) + " s (stopped; its DOT text has " +
                           with_commas(statements) + " statements)");
    }
    pollfd fds[3];
    nfds_t n = 0;
    if (in.fd[1] >= 0) fds[n++] = {in.fd[1], POLLOUT, 0};
    if (out.fd[0] >= 0) fds[n++] = {out.fd[0], POLLIN, 0};
    if (err.fd[0] >= 0) fds[n++] = {err.fd[0], POLLIN, 0};
    const int ready = ::poll(fds, n, static_cast<int>(std::min<long long>(left.count(), 1000)));
    if (ready < 0 && errno != EINTR) {
      throw std::runtime_error(std::string("graph drawing: poll: ") + std::strerror(errno));
    }
    for (nfds_t i = 0; ready > 0 && i < n; ++i) {
      if (fds[i].revents == 0) continue;
      const int fd = fds[i].fd;
      if (fd == in.fd[1]) {
        const ssize_t k = ::write(fd, dot_text.data() + written, dot_text.size() - written);
        if (k > 0) written += static_cast<std::size_t>(k);
        // EPIPE: dot stopped reading (an error it reports on stderr).
        if (written == dot_text.size() || (k < 0 && errno != EAGAIN && errno != EINTR)) {
          in.close_end(1);
        }
        continue;
      }
      const ssize_t k = ::read(fd, buffer, sizeof buffer);
      if (k < 0 && (errno == EAGAIN || errno == EINTR)) continue;
      if (k <= 0) {
        (fd == out.fd[0] ? out : err).close_end(0);
        continue;
      }
      if (fd == out.fd[0]) {
        svg.append(buffer, static_cast<std::size_t>(k));
        if (svg.size() > kMaxSvgBytes) {
          throw std::runtime_error("graph drawing: dot -Tsvg wrote more than " +
                                   with_commas(kMaxSvgBytes) + " bytes; stopped");
        }
      } else if (message.size() < kMaxMessageBytes) {
        message.append(buffer,
                       std::min(static_cast<std::size_t>(k), kMaxMessageBytes - message.size()));
      }
    }
  }
  in.close_end(1);
  child.reap();
  const int status = child.status;
  if (!WIFEXITED(status) || WEXITSTATUS(status) != 0) {
    if (WIFEXITED(status) && WEXITSTATUS(status) == 127) {
      throw std::runtime_error(
          "graph drawing: Graphviz's \"dot\" was not found (install it: "
          "apt-get install graphviz, or scripts/install-deps.sh)");
    }
    throw std::runtime_error("graph drawing: dot -Tsvg failed (" +
                             (WIFEXITED(status)
                                  ? "exit status " + std::to_string(WEXITSTATUS(status))
                                  : std::string("killed by a signal")) +
                             "): " + message);
  }
  const auto start = svg.find("<svg");
  if (start == std::string::npos) {
    throw std::runtime_error("graph drawing: dot -Tsvg wrote no <svg> element");
  }
  return svg.substr(start);
}

GraphDrawing draw_graph(const semantics::FmeaGraph& graph, const DrawingLimits& limits) {
  GraphDrawing drawing;
  const std::size_t causes = graph.causes().size(), modes = graph.modes().size(),
                    effects = graph.effects().size();
  const std::size_t nodes = causes + modes + effects, links = graph.num_links();
  if (nodes + links > limits.max_elements) {
    drawing.note = "the graph has " + with_commas(nodes) + " nodes (" + counted(causes, "cause") +
                   ", " + counted(modes, "mode") + ", " + counted(effects, "effect") + ") and " +
                   with_commas(links) + " links, more than the " +
                   with_commas(limits.max_elements) +
                   " nodes and links Graphviz lays out in reasonable time; the tables below "
                   "hold every entry";
    return drawing;
  }
  // Its size is checked above, exactly; dot_to_svg's count of DOT statements would add the
  // graph's attributes.
  DrawingLimits unguarded = limits;
  unguarded.max_elements = static_cast<std::size_t>(-1);
  try {
    drawing.svg = dot_to_svg(graph.to_dot(), unguarded);
  } catch (const DrawingSkipped& e) {
    const std::string what = e.what();
    const std::string prefix = "graph drawing: not drawn: ";
    drawing.note = what.rfind(prefix, 0) == 0 ? what.substr(prefix.size()) : what;
  }
  return drawing;
}

}  // namespace fmea::report
