#include "coupling/fidelity.hpp"

#include <cmath>

#include "common/error.hpp"

namespace pulvis::coupling {

const std::vector<CampaignFidelity>& campaign_fidelity_presets() {
  // The table of coupling/fidelity.hpp, README and docs/kernels.md.
  static const std::vector<CampaignFidelity> presets = {
      {"fast", 12, 0.5, 2, 3},
      {"balanced", 14, 0.4, 3, 4},
      {"accurate", 16, 0.25, 4, 5},
  };
  return presets;
}

std::string fidelity_names() {
  return "fast|balanced|accurate";
}

const CampaignFidelity& campaign_fidelity(const std::string& name, const std::string& file,
                                          const std::string& key) {
  for (const auto& p : campaign_fidelity_presets())
    if (p.name == name) return p;
  throw InputError(file, key, "\"" + name + "\"", "one of " + fidelity_names());
}

std::vector<double> geometric_values(double lo, double hi, int n) {
  if (n == 1) return {std::sqrt(lo * hi)};
  std::vector<double> v;
  for (int k = 0; k < n; ++k) v.push_back(lo * std::pow(hi / lo, double(k) / (n - 1)));
  v.back() = hi;
  return v;
}

}  // namespace pulvis::coupling
