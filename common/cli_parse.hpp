#pragma once
// The command line of every program, parsed with CLI11 the same way: --help and --version exit
// 0, a bad command line (unknown option, missing or out-of-range value) is one line on stderr,
// "PROGRAM: error: command line: WHAT", and exit code 2, as every other bad input is
// (cli_main.hpp).
#include <CLI/CLI.hpp>
#include <iostream>
#include <string>

namespace pulvis {

/// Parses argv into `app`. Returns -1 to go on, or the exit code to return: 0 after --help or
/// --version (CLI11 prints them), 2 for a bad command line (the message is already printed).
/// `program` names the program in the message (default: argv[0] without its folder).
inline int parse_command_line(CLI::App& app, int argc, char** argv, std::string program = {}) {
  try {
    app.parse(argc, argv);
    return -1;
  } catch (const CLI::Success& e) {  // --help, --help-all, --version
    return app.exit(e);
  } catch (const CLI::ParseError& e) {
    if (program.empty() && argc > 0 && argv[0]) {
      program = argv[0];
      if (const auto slash = program.rfind('/'); slash != std::string::npos)
        program.erase(0, slash + 1);
    }
    std::cerr << program << ": error: command line: " << e.what() << '\n';
    return 2;
  }
}

}  // namespace pulvis
