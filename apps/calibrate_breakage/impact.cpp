#include "apps/calibrate_breakage/commands.hpp"
#include "common/error.hpp"

namespace pulvis::apps {
void register_impact(CLI::App& app, Action& run) {
  auto* sub = app.add_subcommand("impact", "(not yet implemented)");
  sub->callback([&run] {
    run = [] () -> int { throw RuntimeError("calibrate_breakage impact is not implemented yet"); };
  });
}
}  // namespace pulvis::apps
