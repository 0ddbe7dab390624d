#include "apps/calibrate_breakage/fidelity_option.hpp"

#include "coupling/fidelity.hpp"

namespace pulvis::apps {

void add_fidelity_option(CLI::App* sub, std::string& target, const std::string& what) {
  sub->add_option("--fidelity", target,
                  "preset " + coupling::fidelity_names() + ": " + what +
                      " (explicit config keys win over the preset)");
}

std::string brazilian_preset_of_fidelity(const std::string& fidelity) {
  if (fidelity.empty()) return "";
  const std::string name =
      coupling::campaign_fidelity(fidelity, "(command line)", "--fidelity").name;
  return name == "balanced" ? "default" : name;
}

}  // namespace pulvis::apps
