// brazilian_bench: wall time of the Brazilian test against the disc resolution (spheres across
// D), and of one full calibration at the default resolution. Throughput figures, never asserted.
//   brazilian_bench [--coal data/coal/shangwan_1-2.toml] [--across 8,12,16,20] [--calibrate]
#include <CLI/CLI.hpp>
#include <cstdio>
#include <string>
#include <vector>

#include "common/cli_main.hpp"
#include "common/toml_util.hpp"
#include "dem/brazilian.hpp"
#include "dem/scene_config.hpp"

int main(int argc, char** argv) {
  return pulvis::run_main("brazilian_bench", [&]() -> int {
    CLI::App app{"Brazilian test cost against disc resolution"};
    std::string coal = "data/coal/shangwan_1-2.toml";  // run from the repository root
    std::vector<int> across{8, 12, 16, 20};
    std::string cache;
    bool calibrate = false, fast = false;
    int threads = 1;
    app.add_option("--coal", coal, "coal file");
    app.add_option("--across", across, "spheres across the disc")->delimiter(',');
    app.add_option("--packing-cache", cache, "packing cache directory");
    app.add_option("--threads", threads, "threads per specimen");
    app.add_flag("--calibrate", calibrate, "also time one full calibration (default preset)");
    app.add_flag("--fast", fast, "the full calibration at the fast preset instead");
    try {
      app.parse(argc, argv);
    } catch (const CLI::ParseError& e) {
      return app.exit(e) == 0 ? 0 : 2;
    }
    const pulvis::TomlDoc doc = pulvis::load_toml(coal);
    pulvis::dem::BrazilianCalibrationSpec base = pulvis::dem::read_brazilian_config(doc);
    base.specimen.threads = threads;
    if (!cache.empty()) base.specimen.packing_cache_dir = cache;
    const double sigma_c = base.specimen.material.normal_cohesion_Pa;
    std::printf("# one specimen at sigma_c = %.3g MPa, platen speed %.3g m/s, %d thread(s)\n",
                sigma_c * 1e-6, base.specimen.platen_speed_m_s, threads);
    std::printf("%8s %8s %10s %10s %12s %12s %14s\n", "across", "spheres", "steps", "wall_s",
                "sigma_t_MPa", "s_per_step", "particle_st/s");
    for (int n : across) {
      pulvis::dem::BrazilianSpec s = base.specimen;
      s.diameter_m = n * 2 * s.sphere_radius_m;
      const pulvis::dem::BrazilianResult r = pulvis::dem::run_brazilian(s);
      std::printf("%8d %8d %10ld %10.2f %12.4g %12.3g %14.3g\n", n, r.spheres, r.steps, r.wall_s,
                  r.tensile_strength_Pa * 1e-6, r.wall_s / r.steps,
                  static_cast<double>(r.spheres) * r.steps / r.wall_s);
    }
    if (calibrate) {
      pulvis::dem::BrazilianCalibrationSpec c =
          pulvis::dem::read_brazilian_config(doc, fast ? "fast" : "");
      c.specimen.threads = threads;
      if (!cache.empty()) c.specimen.packing_cache_dir = cache;
      const auto r = pulvis::dem::calibrate_brazilian(c);
      std::printf(
          "# calibration (%s preset, %d specimens of %.0f spheres across): %.1f s wall, "
          "%d evaluations, sigma_c = %.4g MPa +- %.2g MPa\n",
          c.preset.c_str(), c.specimens, c.spheres_across, r.wall_s, r.evaluations,
          r.normal_cohesion_Pa * 1e-6, r.normal_cohesion_uncertainty_Pa * 1e-6);
    }
    return 0;
  });
}
