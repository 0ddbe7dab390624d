#include "apps/calibrate_breakage/commands.hpp"
#include "common/error.hpp"

namespace pulvis::apps {
void register_brazilian(CLI::App& app, Action& run) {
  auto* sub = app.add_subcommand("brazilian", "(not yet implemented)");
  sub->callback([&run] {
    run = [] () -> int { throw RuntimeError("calibrate_breakage brazilian is not implemented yet"); };
  });
}
}  // namespace pulvis::apps
