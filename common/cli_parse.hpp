#pragma once
// The command line of every program, parsed with CLI11 the same way: --help and --version exit
// 0, a bad command line (unknown option, missing or out-of-range value) prints CLI11's message
// and exits 2, as every other bad input does (cli_main.hpp).
#include <CLI/CLI.hpp>

namespace pulvis {

/// Parses argv into `app`. Returns -1 to go on, or the exit code to return: 0 after --help or
/// --version, 2 for a bad command line (the message is already printed).
inline int parse_command_line(CLI::App& app, int argc, char** argv) {
  try {
    app.parse(argc, argv);
    return -1;
  } catch (const CLI::ParseError& e) {
    return app.exit(e) == 0 ? 0 : 2;
  }
}

}  // namespace pulvis
