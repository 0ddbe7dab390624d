#pragma once
// Every program's main goes through run_main: bad input becomes one line on stderr and exit
// code 2, a runtime failure exit code 1, never a stack trace or abort().
#include <exception>
#include <functional>
#include <iostream>

#include "common/error.hpp"

namespace pulvis {

inline int run_main(const char* program, const std::function<int()>& body) {
  try {
    return body();
  } catch (const InputError& e) {
    std::cerr << program << ": error: " << e.what() << '\n';
    return 2;
  } catch (const RuntimeError& e) {
    std::cerr << program << ": failed: " << e.what() << '\n';
    return 1;
  } catch (const std::exception& e) {
    std::cerr << program << ": failed: " << e.what() << '\n';
    return 1;
  }
}

}  // namespace pulvis
