// campaign_bench: wall time per DEM impact of a campaign at several resolutions (spheres per
// agglomerate, set by the sphere radius at a fixed agglomerate size) and thread counts (cases
// run at once, each DEM on one thread). The source packing is generated and cached first, so the
// times are those of the impacts (crop, bonds, integration, fragments, case file).
#include <CLI/CLI.hpp>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <iostream>
#include <string>
#include <vector>

#include "common/cli_main.hpp"
#include "common/cli_parse.hpp"
#include "common/toml_util.hpp"
#include "coupling/campaign.hpp"
#include "coupling/campaign_config.hpp"
#include "coupling/campaign_dem.hpp"

namespace fs = std::filesystem;
using namespace pulvis;
using namespace pulvis::coupling;

int main(int argc, char** argv) {
  return run_main("campaign_bench", [&]() -> int {
    CLI::App app{"campaign_bench: campaign wall time per impact vs resolution and threads"};
    std::string config = "data/campaigns/ci_tiny.toml";  // run from the source folder
    std::vector<double> radii_um = {100, 70, 50};
    std::vector<int> threads = {1, 2};
    double diameter_mm = 1.2, energy = 3000;
    int impacts = 4;
    std::string out = "out/bench/campaign";
    app.add_option("--config", config, "campaign config giving material and run settings");
    app.add_option("--radii-um", radii_um, "sphere radii (resolutions) to time");
    app.add_option("--threads", threads, "thread counts to time");
    app.add_option("--diameter-mm", diameter_mm, "agglomerate diameter");
    app.add_option("--energy", energy, "impact energy W_m [J/kg]");
    app.add_option("--impacts", impacts, "impacts per timed run (repeats of one cell)");
    app.add_option("--out", out, "scratch folder");
    if (const int rc = pulvis::parse_command_line(app, argc, argv); rc >= 0) return rc;

    CampaignConfig base = read_campaign_config(load_toml(config));
    std::printf(
        "campaign_bench: %d impacts of a %.3g mm agglomerate at W_m = %.4g J/kg "
        "(plane), material from %s\n",
        impacts, diameter_mm, energy, config.c_str());
    std::printf("%12s %10s %8s %14s %14s %10s\n", "radius_um", "spheres", "threads", "wall_s",
                "s_per_impact", "speedup");
    for (double r_um : radii_um) {
      CampaignConfig c = base;
      c.grid.sizes_m = {diameter_mm * 1e-3};
      c.grid.W_m_J_per_kg = {energy};
      c.speeds_m_s = {impact_speed_m_s(energy, c.impact.target)};
      c.grid.repeats = impacts;
      c.grid.packings = 1;
      c.impact.agglomerate.sphere_radius_m = r_um * 1e-6;
      const fs::path dir = fs::path(out) / ("r" + std::to_string(static_cast<int>(r_um)) + "um");
      fs::remove_all(dir / "cases");
      // Warm-up: one impact generates and caches the source packing, and gives the size.
      const CampaignCase first = campaign_case(c.grid, 0);
      const dem::ImpactResult warm = dem::run_impact(case_impact_spec(c, first, dir / "packings"));
      double t1 = 0;
      for (int t : threads) {
        fs::remove_all(dir / "cases");
        CampaignRunOptions opt;
        opt.threads = t;
        opt.progress = false;
        const CampaignRunReport rep = run_campaign_cases(c.grid, dir, dem_case_runner(c, dir), opt);
        const double per = rep.wall_s / static_cast<double>(rep.ran);
        if (t == threads.front()) t1 = per;
        std::printf("%12.4g %10d %8d %14.3f %14.3f %10.2f\n", r_um, warm.spheres, t, rep.wall_s,
                    per, t1 / per);
      }
    }
    std::printf(
        "(speedup: time per impact at the first thread count / at this one; each impact "
        "runs its DEM on one thread)\n");
    return 0;
  });
}
