#pragma once
// Private scratch paths for the C++ unit tests. Each test process makes its own directory,
// PULVIS_TEST_TMP_DIR/<pid>-XXXXXX (mkdtemp), under its build tree: two build trees never share
// one, and neither do two processes of one binary (ctest -j runs every test case as a process of
// its own). The directory and all in it is removed when the process exits; one left by a process
// that died without exiting is removed by the next test process of the build tree once that pid
// is gone. PULVIS_KEEP_TEST_TMP (set to anything) keeps it, to look at after a failure.
#include <sys/types.h>
#include <unistd.h>

#include <cctype>
#include <cerrno>
#include <csignal>
#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <string>
#include <system_error>

namespace pulvis::test {

namespace detail {

class ProcessTmpDir {
 public:
  ProcessTmpDir() {
    const std::filesystem::path root = PULVIS_TEST_TMP_DIR;
    std::filesystem::create_directories(root);
    remove_orphans(root);
    std::string name = (root / (std::to_string(owner_) + "-XXXXXX")).string();
    if (!::mkdtemp(name.data()))
      throw std::system_error(errno, std::generic_category(), "mkdtemp " + name);
    path_ = name;
  }
  ~ProcessTmpDir() {
    if (::getpid() != owner_) return;  // a forked child exiting leaves its parent's directory
    if (std::getenv("PULVIS_KEEP_TEST_TMP")) {
      std::fprintf(stderr, "test scratch directory kept: %s\n", path_.c_str());
      return;
    }
    std::error_code ec;  // at exit: report nothing, throw nothing
    std::filesystem::remove_all(path_, ec);
  }
  ProcessTmpDir(const ProcessTmpDir&) = delete;
  ProcessTmpDir& operator=(const ProcessTmpDir&) = delete;
  const std::filesystem::path& path() const { return path_; }

 private:
  // Directories of processes that no longer exist (killed, crashed: no exit handlers ran).
  static void remove_orphans(const std::filesystem::path& root) {
    std::error_code ec;
    for (const auto& e : std::filesystem::directory_iterator(root, ec)) {
      const std::string n = e.path().filename().string();
      const auto dash = n.find('-');
      if (dash == 0 || dash == std::string::npos || dash > 9) continue;
      bool digits = true;
      for (std::size_t k = 0; k < dash; ++k) digits = digits && std::isdigit((unsigned char)n[k]);
      if (!digits) continue;
      const auto pid = static_cast<pid_t>(std::stol(n.substr(0, dash)));
      if (pid > 0 && ::kill(pid, 0) != 0 && errno == ESRCH)
        std::filesystem::remove_all(e.path(), ec);
    }
  }

  pid_t owner_ = ::getpid();
  std::filesystem::path path_;
};

}  // namespace detail

/// This process's private scratch directory (made on first use, removed at exit).
inline const std::filesystem::path& process_tmp_dir() {
  static const detail::ProcessTmpDir dir;
  return dir.path();
}

/// NAME (a file or a directory, not created here) in this process's private scratch directory.
inline std::filesystem::path tmp_path(const std::string& name) {
  return process_tmp_dir() / name;
}

}  // namespace pulvis::test
