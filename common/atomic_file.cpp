#include "common/atomic_file.hpp"

#include <unistd.h>

#include <fstream>

#include "common/error.hpp"

namespace pulvis {

namespace fs = std::filesystem;

namespace {
fs::path temp_name(const fs::path& path) {
  return path.string() + ".tmp-" + std::to_string(::getpid());
}
}  // namespace

void write_path_atomically(const fs::path& path,
                           const std::function<void(const fs::path& tmp)>& write) {
  const fs::path tmp = temp_name(path);
  try {
    write(tmp);
    std::error_code ec;
    fs::rename(tmp, path, ec);
    if (ec) throw RuntimeError("cannot rename " + tmp.string() + " to " + path.string() + ": " + ec.message());
  } catch (...) {
    std::error_code ignore;
    fs::remove(tmp, ignore);
    throw;
  }
}

void write_file_atomically(const fs::path& path, const std::function<void(std::ostream&)>& write) {
  write_path_atomically(path, [&](const fs::path& tmp) {
    std::ofstream out(tmp, std::ios::binary | std::ios::trunc);
    if (!out) throw RuntimeError("cannot open " + tmp.string() + " for writing");
    write(out);
    out.flush();
    if (!out) throw RuntimeError("write failed for " + path.string() + " (disk full?)");
  });
}

void ensure_directory(const fs::path& dir) {
  std::error_code ec;
  fs::create_directories(dir, ec);
  if (ec || !fs::is_directory(dir))
    throw RuntimeError("cannot create output directory " + dir.string() +
                       (ec ? ": " + ec.message() : std::string()));
}

}  // namespace pulvis
