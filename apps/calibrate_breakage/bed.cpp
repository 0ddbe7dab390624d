#include "apps/calibrate_breakage/commands.hpp"
#include "common/error.hpp"

namespace pulvis::apps {
void register_bed(CLI::App& app, Action& run) {
  auto* sub = app.add_subcommand("bed", "(not yet implemented)");
  sub->callback([&run] {
    run = [] () -> int { throw RuntimeError("calibrate_breakage bed is not implemented yet"); };
  });
}
}  // namespace pulvis::apps
