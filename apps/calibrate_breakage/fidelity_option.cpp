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

std::optional<dem::FidelityDefaults> impact_defaults_of_fidelity(const std::string& cli,
                                                                 const TomlDoc& doc) {
  const auto c = coupling::choose_fidelity(cli, TomlTable::root(doc));
  if (!c) return std::nullopt;
  dem::FidelityDefaults d = coupling::impact_fidelity_defaults(*c->preset);
  d.source = c->source;
  return d;
}

std::optional<dem::FidelityDefaults> bed_defaults_of_fidelity(const std::string& cli,
                                                              const TomlDoc& doc) {
  const auto c = coupling::choose_fidelity(cli, TomlTable::root(doc));
  if (!c) return std::nullopt;
  dem::FidelityDefaults d = coupling::bed_fidelity_defaults(c->preset->name, c->file, c->key);
  d.source = c->source;
  return d;
}

std::string fidelity_note(const dem::FidelityRecord& r) {
  if (r.preset.empty()) return "";
  auto join = [](const std::vector<std::string>& v) {
    std::string out;
    for (const auto& x : v) out += (out.empty() ? "" : ", ") + x;
    return out.empty() ? std::string("none") : out;
  };
  const std::string from = r.source == "config"       ? " (from the config key fidelity)"
                           : r.source == "--fidelity" ? " (from --fidelity)"
                                                      : "";
  std::string s = "fidelity preset " + r.preset + from +
                  "; from the preset: " + join(r.from_preset) +
                  "; from the config (wins over the preset): " + join(r.from_config);
  if (!r.not_applied.empty())
    s += "; not applied (packing file used as it is): " + join(r.not_applied);
  return s;
}

}  // namespace pulvis::apps
