#pragma once
// The InputError a reading throws, if any: the config tests' one way of catching it.
#include <optional>
#include <utility>

#include "common/error.hpp"

namespace pulvis::test {

template <class Fn>
std::optional<pulvis::InputError> input_error_of(Fn&& read) {
  try {
    std::forward<Fn>(read)();
  } catch (const pulvis::InputError& e) {
    return e;
  }
  return std::nullopt;
}

}  // namespace pulvis::test
