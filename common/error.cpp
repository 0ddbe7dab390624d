#include "common/error.hpp"

namespace pulvis {

namespace {
std::string compose(const std::string& file, const std::string& key, const std::string& value,
                    const std::string& expected) {
  std::string m = file.empty() ? std::string("input") : file;
  if (!key.empty()) m += ": key '" + key + "'";
  if (!value.empty()) m += " = " + value;
  m += ": expected " + expected;
  return m;
}
}  // namespace

InputError::InputError(std::string file, std::string key, std::string value, std::string expected)
    : std::runtime_error(compose(file, key, value, expected)),
      file_(std::move(file)),
      key_(std::move(key)) {}

InputError::InputError(std::string file, std::string message)
    : std::runtime_error((file.empty() ? std::string("input") : file) + ": " + message),
      file_(std::move(file)) {}

}  // namespace pulvis
