#pragma once
// --fidelity fast|balanced|accurate of the calibrate_breakage subcommands, in one place: the
// campaign presets are coupling/fidelity.hpp, the Brazilian ones dem/brazilian.hpp
// (apply_brazilian_preset), mapped here.
#include <CLI/CLI.hpp>
#include <string>

namespace pulvis::apps {

/// Adds --fidelity NAME to SUB, stored in TARGET (checked when the command runs: an unknown
/// name is an InputError, exit code 2). WHAT says which knobs the preset sets.
void add_fidelity_option(CLI::App* sub, std::string& target, const std::string& what);

/// The Brazilian preset of a fidelity name: fast -> "fast", balanced -> "default",
/// accurate -> "accurate"; "" -> "". An unknown name is an InputError naming --fidelity.
std::string brazilian_preset_of_fidelity(const std::string& fidelity);

}  // namespace pulvis::apps
