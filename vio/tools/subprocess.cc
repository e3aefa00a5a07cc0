#include "vio/tools/subprocess.h"

#include <spawn.h>
#include <sys/wait.h>
#include <unistd.h>

#include <cerrno>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <filesystem>

extern char** environ;  // POSIX: this process's environment, handed to the child

namespace canopy::vio {
namespace {

namespace fs = std::filesystem;

bool isExecutableFile(const fs::path& path) {
  std::error_code ec;
  return fs::is_regular_file(path, ec) && ::access(path.c_str(), X_OK) == 0;
}

// The first `name` in the PATH folders. Empty entries (which POSIX reads as the current
// folder) are skipped: a replay must not run whatever lies in the folder it is started from.
std::string searchPath(const std::string& name) {
  const char* env = std::getenv("PATH");
  const std::string path = env != nullptr ? env : "";
  std::size_t begin = 0;
  while (begin <= path.size()) {
    std::size_t end = path.find(':', begin);
    if (end == std::string::npos) end = path.size();
    if (end > begin) {
      const fs::path candidate = fs::path(path.substr(begin, end - begin)) / name;
      if (isExecutableFile(candidate)) return candidate.string();
    }
    begin = end + 1;
  }
  return "";
}

// "exited with status 3", "was killed by signal 9 (Killed)".
std::string describeWaitStatus(int wstatus) {
  if (WIFEXITED(wstatus)) return "exited with status " + std::to_string(WEXITSTATUS(wstatus));
  if (WIFSIGNALED(wstatus)) {
    const int sig = WTERMSIG(wstatus);
    return "was killed by signal " + std::to_string(sig) + " (" + strsignal(sig) + ")";
  }
  return "ended with wait status " + std::to_string(wstatus);
}

}  // namespace

Expected<std::string> findProgram(const std::string& name) {
  std::error_code ec;
  const fs::path self = fs::read_symlink("/proc/self/exe", ec);
  std::string searched = "PATH";
  if (!ec) {
    const fs::path beside = self.parent_path() / name;
    if (isExecutableFile(beside)) return beside.string();
    searched = self.parent_path().string() + " (next to " + self.filename().string() + ") or PATH";
  }
  const std::string found = searchPath(name);
  if (!found.empty()) return found;
  return Status(StatusCode::kNotFound, name + " not found in " + searched);
}

std::string commandLine(const std::vector<std::string>& argv) {
  std::string line;
  for (const std::string& a : argv) line += (line.empty() ? "" : " ") + a;
  return line;
}

Status runProgram(const std::vector<std::string>& argv) {
  if (argv.empty()) return Status(StatusCode::kInvalidArgument, "runProgram: no program given");
  std::vector<char*> args;
  for (const std::string& a : argv) args.push_back(const_cast<char*>(a.c_str()));
  args.push_back(nullptr);
  posix_spawn_file_actions_t actions;
  posix_spawn_file_actions_init(&actions);
  posix_spawn_file_actions_adddup2(&actions, STDERR_FILENO, STDOUT_FILENO);
  std::fflush(nullptr);  // our buffered output before the child's
  pid_t pid = 0;
  const int err = posix_spawn(&pid, args[0], &actions, nullptr, args.data(), environ);
  posix_spawn_file_actions_destroy(&actions);
  if (err != 0) {
    return Status(StatusCode::kNotFound,
                  "cannot run `" + commandLine(argv) + "`: " + std::strerror(err));
  }
  int wstatus = 0;
  while (::waitpid(pid, &wstatus, 0) < 0) {
    if (errno != EINTR) {
      return Status(StatusCode::kIoError,
                    "waiting for `" + commandLine(argv) + "`: " + std::strerror(errno));
    }
  }
  if (WIFEXITED(wstatus) && WEXITSTATUS(wstatus) == 0) return Status::ok();
  return Status(StatusCode::kFailedPrecondition,
                "`" + commandLine(argv) + "` " + describeWaitStatus(wstatus));
}

}  // namespace canopy::vio
