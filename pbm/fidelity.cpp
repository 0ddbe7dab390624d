#include "pbm/fidelity.hpp"

#include "common/error.hpp"

namespace pulvis::pbm {

const std::vector<MillFidelity>& mill_fidelity_presets() {
  // The table of pbm/fidelity.hpp, README and docs/mill_pbm.md.
  static const std::vector<MillFidelity> presets = {
      {"fast", 1, 1e-4, 1e-8},
      {"balanced", 2, 1e-6, 1e-10},
      {"accurate", 4, 1e-9, 1e-13},
  };
  return presets;
}

const MillFidelity& mill_fidelity(const std::string& name, const std::string& file,
                                  const std::string& key) {
  for (const auto& p : mill_fidelity_presets())
    if (p.name == name) return p;
  throw InputError(file, key, "\"" + name + "\"", "one of fast|balanced|accurate");
}

}  // namespace pulvis::pbm
