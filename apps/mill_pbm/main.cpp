// mill_pbm: kernels + mill scene -> product PSD, compared with measured data.
#include "common/cli_main.hpp"
#include "common/error.hpp"

int main(int, char**) {
  return pulvis::run_main("mill_pbm", []() -> int {
    throw pulvis::RuntimeError("mill_pbm is not implemented yet");
  });
}
