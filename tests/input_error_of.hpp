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

/// The same, with a read that succeeds as an InputError whose expectation is "(accepted)": for
/// tests that check the key and message of each of many inputs, accepted ones included.
template <class Fn>
pulvis::InputError input_error_or_accepted(Fn&& read) {
  return input_error_of(std::forward<Fn>(read))
      .value_or(pulvis::InputError("", "", "", "(accepted)"));
}

}  // namespace pulvis::test
