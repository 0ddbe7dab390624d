#pragma once
// Nothing half-written: outputs go to a temporary name beside the target and are renamed into
// place only when complete, so an interrupted run leaves either the old file or the new one.
#include <filesystem>
#include <functional>
#include <ostream>
#include <string>

namespace pulvis {

/// Calls WRITE with a stream to "PATH.tmp-PID", flushes, checks the stream, renames to PATH.
/// Throws RuntimeError (naming PATH) on any failure and removes the temporary.
void write_file_atomically(const std::filesystem::path& path,
                           const std::function<void(std::ostream&)>& write);

/// For writers that need a file name (HDF5): WRITE gets the temporary path to create.
void write_path_atomically(const std::filesystem::path& path,
                           const std::function<void(const std::filesystem::path& tmp)>& write);

/// Creates DIR (and parents) or throws RuntimeError naming it.
void ensure_directory(const std::filesystem::path& dir);

}  // namespace pulvis
