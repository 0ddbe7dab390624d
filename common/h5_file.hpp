#pragma once
// A small RAII wrapper over the HDF5 C API: every call checked, HDF5's own error printing off,
// failures thrown with the file name. Writing failures are RuntimeError; reading a file the
// user gave us (missing, truncated, wrong layout) is InputError. HDF5 here holds a global
// lock: do all I/O from one thread.
#include <cstdint>
#include <string>
#include <vector>

#include <hdf5.h>

namespace pulvis {

class H5File {
 public:
  /// Creates (truncates) PATH for writing.
  static H5File create(const std::string& path);
  /// Opens PATH read-only; throws InputError if it is missing or not a readable HDF5 file.
  static H5File open_read(const std::string& path);

  H5File(H5File&& o) noexcept : id_(o.id_), path_(std::move(o.path_)) { o.id_ = -1; }
  H5File& operator=(H5File&&) = delete;
  H5File(const H5File&) = delete;
  ~H5File();

  const std::string& path() const { return path_; }

  /// Creates group NAME ("a/b" creates intermediate groups).
  void create_group(const std::string& name);
  bool exists(const std::string& name) const;

  /// Datasets: DIMS is row-major; its product must equal data.size(). Empty DIMS = 1-D.
  void write(const std::string& name, const std::vector<double>& data,
             std::vector<std::size_t> dims = {});
  void write(const std::string& name, const std::vector<std::int64_t>& data,
             std::vector<std::size_t> dims = {});
  void write(const std::string& name, const std::vector<std::int32_t>& data,
             std::vector<std::size_t> dims = {});

  std::vector<double> read_doubles(const std::string& name, std::vector<std::size_t>* dims = nullptr) const;
  std::vector<std::int64_t> read_int64(const std::string& name, std::vector<std::size_t>* dims = nullptr) const;

  /// Attributes on OBJECT ("/" for the root, or a group or dataset path).
  void set_attr(const std::string& object, const std::string& name, const std::string& value);
  void set_attr(const std::string& object, const std::string& name, double value);
  void set_attr(const std::string& object, const std::string& name, std::int64_t value);
  bool has_attr(const std::string& object, const std::string& name) const;
  std::string attr_string(const std::string& object, const std::string& name) const;
  double attr_double(const std::string& object, const std::string& name) const;
  std::int64_t attr_int(const std::string& object, const std::string& name) const;

 private:
  H5File(hid_t id, std::string path) : id_(id), path_(std::move(path)) {}
  [[noreturn]] void fail_write(const std::string& what) const;
  [[noreturn]] void fail_read(const std::string& what) const;
  template <class T>
  void write_impl(const std::string& name, const std::vector<T>& data, std::vector<std::size_t> dims,
                  hid_t type);
  template <class T>
  std::vector<T> read_impl(const std::string& name, std::vector<std::size_t>* dims, hid_t type) const;
  hid_t open_object(const std::string& object) const;
  hid_t id_;
  std::string path_;
};

}  // namespace pulvis
