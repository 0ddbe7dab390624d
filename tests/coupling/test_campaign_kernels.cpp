// Campaign -> kernels with an injected fake runner: an interrupted and resumed campaign, and a
// campaign split over two "ranks", give exactly the kernels of one uninterrupted run. The truth
// is independent of our fits: extraction is a pure function of the case files, so equal case
// files (same outcome for the same case, whoever ran it) must give bit-equal kernels.
#include <catch2/catch.hpp>
#include <cmath>
#include <filesystem>
#include <fstream>
#include <iterator>
#include <set>
#include <sstream>

#include "common/error.hpp"
#include "common/toml_util.hpp"
#include "coupling/campaign.hpp"
#include "coupling/campaign_config.hpp"
#include "coupling/campaign_kernels.hpp"
#include "coupling/kernels_file.hpp"
#include "tests/test_tmp.hpp"

using namespace pulvis::coupling;
namespace fs = std::filesystem;

namespace {

const char* kConfig = R"(
[material]
young_Pa = 1e9
stiffness_ratio = 0.3
density_kg_m3 = 1300
friction_deg = 30
normal_cohesion_Pa = 5e6
shear_cohesion_Pa = 2.5e6
alpha_r = 2
alpha_tw = 2
interaction_ratio = 1.05
[campaign]
sizes_mm = [2, 1, 0.6]
energies_J_per_kg = [50, 200]
repeats = 6
target = "plane"
seed = 5
)";

fs::path fresh_dir(const std::string& name) {
  // This process's private scratch directory: concurrent test processes never share it.
  fs::path d = pulvis::test::tmp_path("campaign_kernels_" + name);
  fs::remove_all(d);
  return d;
}

// Broken with the Vogel-Peukert probability (f = 10 kg/(J m), x W_min = 0.02 J m/kg) of a
// seed-derived uniform; a broken parent keeps a large piece and sheds fines finer than x/10 whose
// mass fraction rises with energy, so t10 > 0 and the JK fit is identified.
ImpactOutcome fake_outcome(const CampaignCase& c) {
  ImpactOutcome o;
  o.size_m = c.size_m;
  o.W_m_J_per_kg = c.W_m_J_per_kg;
  o.repeat = c.repeat;
  o.seed = c.seed;
  o.parent_mass_kg = 1e-6;
  const double u = static_cast<double>(splitmix64(c.seed) >> 11) * 0x1.0p-53;
  const double P = 1 - std::exp(-10 * c.size_m * std::max(0.0, c.W_m_J_per_kg - 0.02 / c.size_m));
  o.broken = u < P;
  std::vector<double> frac = {1.0};
  if (o.broken) {
    const int n_fine =
        static_cast<int>(std::lround(0.3 * (1 - std::exp(-c.W_m_J_per_kg / 300)) / 5e-4));
    const double big = 0.4 + 0.1 * u;
    frac = {big, 1 - big - n_fine * 5e-4};
    for (int k = 0; k < n_fine; ++k) frac.push_back(5e-4);  // (5e-4)^(1/3) x = 0.079 x < x/10
  }
  double largest = 0, fine = 0;
  for (double f : frac) {
    o.fragment_mass_kg.push_back(f * o.parent_mass_kg);
    o.fragment_size_m.push_back(c.size_m * std::cbrt(f));
    largest = std::max(largest, f);
    if (std::cbrt(f) <= 0.1) fine += f;
  }
  o.largest_fraction = largest;
  o.t10 = fine;
  o.x_res_m = c.size_m * std::cbrt(1e-4);
  return o;
}

std::string text_of(const fs::path& p) {
  std::ifstream in(p);
  std::stringstream s;
  s << in.rdbuf();
  return s.str();
}

}  // namespace

TEST_CASE("campaign kernels: resumed and rank-split campaigns give the uninterrupted kernels") {
  const CampaignConfig cfg =
      read_campaign_config(pulvis::parse_toml(kConfig, "campaign_kernels_test.toml"));
  const CaseRunner runner = [](const CampaignCase& c) { return fake_outcome(c); };
  CampaignKernelsOptions kopt;
  kopt.plots = false;
  CampaignRunOptions opt;
  opt.progress = false;

  const fs::path full = fresh_dir("full");
  run_campaign_cases(cfg.grid, full, runner, opt);
  const CampaignKernelsReport ref = extract_campaign_kernels(cfg, full, kopt);
  CHECK(ref.impacts == case_count(cfg.grid));
  CHECK(ref.broken > 0);
  CHECK(ref.broken < ref.impacts);
  // The fake fines follow t10 = 0.3 (1 - exp(-W/300 J/kg)), i.e. A = 0.3, b = 3600/300 = 12 t/kWh;
  // rounding the fines to whole 5e-4 fragments shifts t10 by < 2.5e-4 / 0.046 = 0.6 %.
  CHECK(ref.jk.A == Approx(0.3).epsilon(0.01));
  CHECK(ref.jk.b_per_kWh_per_t == Approx(12).epsilon(0.01));
  const Kernels kref = read_kernels(full / "kernels.h5");
  CHECK(kref.probability.f_mat_kg_per_J_m == ref.probability.f_mat_kg_per_J_m);
  CHECK(kref.outcomes.size() == ref.impacts);

  // Interrupted after 10 cases, 2 saved files lost, resumed on 2 threads.
  const fs::path part = fresh_dir("part");
  opt.max_new_cases = 10;
  run_campaign_cases(cfg.grid, part, runner, opt);
  CHECK_THROWS_AS(extract_campaign_kernels(cfg, part, kopt), pulvis::InputError);
  const std::set<std::size_t> saved = finished_cases(part);
  REQUIRE(saved.size() == 10);
  REQUIRE(fs::remove(case_path(part, *saved.begin())));
  REQUIRE(fs::remove(case_path(part, *std::next(saved.begin(), 7))));
  opt.max_new_cases = -1;
  opt.threads = 2;
  run_campaign_cases(cfg.grid, part, runner, opt);
  const CampaignKernelsReport res = extract_campaign_kernels(cfg, part, kopt);
  // Same case files -> same doubles through the same deterministic fits: exact equality.
  CHECK(res.probability.f_mat_kg_per_J_m == ref.probability.f_mat_kg_per_J_m);
  CHECK(res.probability.x_w_min_J_m_per_kg == ref.probability.x_w_min_J_m_per_kg);
  CHECK(res.jk.A == ref.jk.A);
  CHECK(res.jk.b_per_kWh_per_t == ref.jk.b_per_kWh_per_t);
  CHECK(text_of(part / "kernels_summary.csv") == text_of(full / "kernels_summary.csv"));

  // Two "ranks" (case i on rank i % 2) into one folder, then extraction once.
  const fs::path ranks = fresh_dir("ranks");
  opt.threads = 1;
  for (int r = 0; r < 2; ++r) {
    opt.rank = r;
    opt.ranks = 2;
    run_campaign_cases(cfg.grid, ranks, runner, opt);
  }
  extract_campaign_kernels(cfg, ranks, kopt);
  CHECK(text_of(ranks / "kernels_summary.csv") == text_of(full / "kernels_summary.csv"));
}

TEST_CASE("campaign kernels: outcomes that cannot identify the fits are a clear InputError") {
  const CampaignConfig cfg =
      read_campaign_config(pulvis::parse_toml(kConfig, "campaign_kernels_test.toml"));
  CampaignKernelsOptions kopt;
  kopt.plots = false;
  CampaignRunOptions opt;
  opt.progress = false;
  const fs::path none = fresh_dir("none_broke");
  run_campaign_cases(
      cfg.grid, none,
      [](const CampaignCase& c) {
        ImpactOutcome o = fake_outcome(c);
        o.broken = false;
        o.fragment_mass_kg = {o.parent_mass_kg};
        o.fragment_size_m = {o.size_m};
        o.largest_fraction = 1;
        o.t10 = 0;
        return o;
      },
      opt);
  CHECK_THROWS_WITH(extract_campaign_kernels(cfg, none, kopt), Catch::Contains("none of"));
}

TEST_CASE("campaign kernels: energies that miss the breakage transition name the config's key") {
  CampaignKernelsOptions kopt;
  kopt.plots = false;
  CampaignRunOptions opt;
  opt.progress = false;
  // Every impact broken (or none) whatever its size and energy: the likelihood has no optimum.
  auto runner_all = [](bool broken) -> CaseRunner {
    return [broken](const CampaignCase& c) {
      ImpactOutcome o = fake_outcome(c);
      o.broken = broken;
      return o;
    };
  };
  // The message as the command prints it, with the key of the InputError in front.
  auto error_of = [&](const std::string& energy_lines, bool broken, const std::string& name) {
    std::string text = kConfig;
    const std::string from = "energies_J_per_kg = [50, 200]";
    text.replace(text.find(from), from.size(), energy_lines);
    const CampaignConfig cfg = read_campaign_config(pulvis::parse_toml(text, name + ".toml"));
    const fs::path dir = fresh_dir(name);
    run_campaign_cases(cfg.grid, dir, runner_all(broken), opt);
    try {
      extract_campaign_kernels(cfg, dir, kopt);
    } catch (const pulvis::InputError& e) {
      return e.key() + " | " + e.what();
    }
    return std::string("(fitted)");
  };
  // 3 sizes x 2 energies x 6 repeats = 36 impacts. The range [3, 10] with 2 energies per size
  // gives 3 and 10 J/kg; the speeds 10 and 20 m/s against a plane give W = v^2/2 = 50, 200 J/kg.
  struct Case {
    const char* energy_lines;
    bool broken;
    const char* name;
    const char* message_start;  // key | message up to what was seen
    const char* advice;
  };
  const Case cases[] = {
      {"energy_range_J_per_kg = [3, 10]\nenergies_per_size = 2", true, "all_broke_range",
       "campaign.energy_range_J_per_kg | all_broke_range.toml: key "
       "'campaign.energy_range_J_per_kg' = (all 36 impacts broke at 3-10 J/kg, sizes 0.6-2 mm): "
       "expected energies spanning the breakage transition",
       "add lower energies"},
      {"speeds_m_s = [10, 20]", false, "none_broke_speeds",
       "campaign.speeds_m_s | none_broke_speeds.toml: key 'campaign.speeds_m_s' = (none of 36 "
       "impacts broke at 50-200 J/kg (10-20 m/s), sizes 0.6-2 mm): expected energies spanning",
       "add higher energies"},
      {"energies_J_per_kg = [50, 200]", true, "all_broke_list",
       "campaign.energies_J_per_kg | all_broke_list.toml: key 'campaign.energies_J_per_kg' = "
       "(all 36 impacts broke at 50-200 J/kg, sizes 0.6-2 mm): expected energies spanning",
       "add lower energies"},
  };
  for (const Case& k : cases) {
    const std::string m = error_of(k.energy_lines, k.broken, k.name);
    INFO(m);
    CHECK(m.rfind(k.message_start, 0) == 0);
    CHECK(m.find(k.advice) != std::string::npos);
  }
}
