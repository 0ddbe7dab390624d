#include "apps/calibrate_breakage/commands.hpp"
#include "common/error.hpp"

namespace pulvis::apps {
void register_campaign(CLI::App& app, Action& run) {
  auto* sub = app.add_subcommand("campaign", "(not yet implemented)");
  sub->callback([&run] {
    run = [] () -> int { throw RuntimeError("calibrate_breakage campaign is not implemented yet"); };
  });
}
}  // namespace pulvis::apps
