// brazilian_bench: cost of the Brazilian calibration (MODEL.md §1.10) against the disc resolution
// n = spheres across D, and how the strength it calibrates depends on n. Figures, never asserted.
//   brazilian_bench [--coal data/coal/shangwan_1-2.toml] [--across 8,12,16,20] [--specimens 3]
//                   [--calibrate-upto 12] [--packing-cache DIR] [--threads 1] [--calibrate]
// For each n: the N specimens of one evaluation (each a crop of its own seeded packing, exactly
// as the calibration builds them) at the coal's starting σ_c; CPU seconds per specimen and per
// evaluation (packing generation excluded: cached, generated once per seed), mean and std of σ_t.
// For n <= --calibrate-upto a full calibration is run and its evaluations counted; above it the
// evaluations per calibration are the mean of the measured ones. Cost of one calibration =
// CPU per evaluation × (evaluations + 2/N) (the quasi-static check is one specimen at half
// speed, i.e. about two specimen runs). σ_c·target/mean σ_t is the calibrated σ_c that a
// proportional σ_t(σ_c) would give; fits: cost ∝ n^p and σ_c ∝ n^k (least squares in log-log).
#include <CLI/CLI.hpp>
#include <cmath>
#include <cstdio>
#include <ctime>
#include <string>
#include <vector>

#include "common/cli_main.hpp"
#include "common/toml_util.hpp"
#include "dem/brazilian.hpp"
#include "dem/scene_config.hpp"

namespace {
double cpu_s() {
  timespec ts{};
  clock_gettime(CLOCK_PROCESS_CPUTIME_ID, &ts);
  return static_cast<double>(ts.tv_sec) + 1e-9 * static_cast<double>(ts.tv_nsec);
}

/// Least-squares slope of log y against log x.
double log_log_slope(const std::vector<double>& x, const std::vector<double>& y) {
  double sx = 0, sy = 0, sxx = 0, sxy = 0;
  const double m = static_cast<double>(x.size());
  for (std::size_t i = 0; i < x.size(); ++i) {
    const double lx = std::log(x[i]), ly = std::log(y[i]);
    sx += lx, sy += ly, sxx += lx * lx, sxy += lx * ly;
  }
  return (m * sxy - sx * sy) / (m * sxx - sx * sx);
}
}  // namespace

int main(int argc, char** argv) {
  return pulvis::run_main("brazilian_bench", [&]() -> int {
    namespace dem = pulvis::dem;
    CLI::App app{"Brazilian calibration cost and calibrated strength against disc resolution"};
    std::string coal = "data/coal/shangwan_1-2.toml";  // run from the repository root
    std::vector<int> across{8, 12, 16, 20};
    std::string cache;
    bool calibrate = false, fast = false;
    int threads = 1, specimens = 3, calibrate_upto = 12;
    app.add_option("--coal", coal, "coal file");
    app.add_option("--across", across, "spheres across the disc")->delimiter(',');
    app.add_option("--specimens", specimens, "specimens per evaluation (N)");
    app.add_option("--calibrate-upto", calibrate_upto,
                   "run a full calibration for n <= this to count its evaluations");
    app.add_option("--packing-cache", cache, "packing cache directory");
    app.add_option("--threads", threads, "threads per specimen");
    app.add_flag("--calibrate", calibrate, "also time one full calibration (default preset)");
    app.add_flag("--fast", fast, "that full calibration at the fast preset instead");
    try {
      app.parse(argc, argv);
    } catch (const CLI::ParseError& e) {
      return app.exit(e) == 0 ? 0 : 2;
    }
    std::setvbuf(stdout, nullptr, _IOLBF, 0);  // rows appear as they are measured
    const pulvis::TomlDoc doc = pulvis::load_toml(coal);
    const dem::BrazilianCalibrationSpec base = dem::read_brazilian_config(doc);
    const double sigma_c = base.specimen.material.normal_cohesion_Pa;
    const double target = base.target_tensile_strength_Pa;
    std::printf(
        "# %s: N = %d specimens per evaluation at sigma_c = %.4g MPa, %.0f spheres thick, "
        "platen speed %.3g m/s, %d thread(s); CPU seconds of this process\n",
        coal.c_str(), specimens, sigma_c * 1e-6, base.thickness_spheres,
        base.specimen.platen_speed_m_s, threads);
    std::printf("%6s %8s %10s %10s %10s %10s %12s %12s %6s %12s %12s\n", "across", "spheres",
                "cpu_s/spec", "cpu_s/eval", "sig_t_MPa", "std_MPa", "sem_rel_%", "sigc_prop_MPa",
                "evals", "sigc_cal_MPa", "cpu_s/calib");
    struct Row {
      int n;
      double spheres, cpu_spec, cpu_eval, mean, sd, sigc_prop;
      int evals = 0;  // measured (0: not run)
      double sigc_cal = 0, cpu_cal = 0;
    };
    std::vector<Row> rows;
    for (int n : across) {
      dem::BrazilianCalibrationSpec c = base;
      c.specimens = specimens;
      c.spheres_across = n;
      c.specimen.threads = threads;
      c.specimen.diameter_m = n * 2 * c.specimen.sphere_radius_m;
      if (!cache.empty()) c.specimen.packing_cache_dir = cache;
      Row row{n, 0, 0, 0, 0, 0, 0};
      double cpu = 0, sum = 0, sum2 = 0;
      for (int k = 0; k < specimens; ++k) {
        dem::BrazilianSpec s = c.specimen;
        s.packing_seed = dem::brazilian_packing_seed(c.seed, k);
        s.orientation_seed = dem::brazilian_crop_seed(c.seed, k);
        s.disc = dem::brazilian_disc(s);  // generation (once per seed, cached) not timed
        const double t0 = cpu_s();
        const dem::BrazilianResult r = dem::run_brazilian(s);
        cpu += cpu_s() - t0;
        row.spheres += r.spheres;
        sum += r.tensile_strength_Pa;
        sum2 += r.tensile_strength_Pa * r.tensile_strength_Pa;
      }
      const double nn = specimens;
      row.spheres /= nn;
      row.cpu_eval = cpu;
      row.cpu_spec = cpu / nn;
      row.mean = sum / nn;
      row.sd = nn > 1 ? std::sqrt(std::max(0.0, (sum2 - nn * row.mean * row.mean) / (nn - 1))) : 0;
      row.sigc_prop = sigma_c * target / row.mean;
      if (n <= calibrate_upto) {
        const double t0 = cpu_s();
        const dem::BrazilianCalibrationResult r = dem::calibrate_brazilian(c);
        row.cpu_cal = cpu_s() - t0;
        row.evals = r.evaluations;
        row.sigc_cal = r.normal_cohesion_Pa;
      }
      rows.push_back(row);
    }
    double mean_evals = 0;
    int measured = 0;
    for (const Row& r : rows)
      if (r.evals > 0) mean_evals += r.evals, ++measured;
    mean_evals = measured ? mean_evals / measured : 5;  // 5: σ_c0, the proportional guess, 3 Brent
    std::vector<double> xs, cost, sigc;
    for (Row& r : rows) {
      const double evals = r.evals > 0 ? r.evals : mean_evals;
      const double est = r.cpu_eval * (evals + 2.0 / specimens);
      std::printf("%6d %8.0f %10.3g %10.3g %10.4g %10.3g %12.3g %12.4g %6.3g %12.4g %12.4g%s\n",
                  r.n, r.spheres, r.cpu_spec, r.cpu_eval, r.mean * 1e-6, r.sd * 1e-6,
                  100 * r.sd / std::sqrt(static_cast<double>(specimens)) / r.mean,
                  r.sigc_prop * 1e-6, evals, r.sigc_cal * 1e-6,
                  r.evals > 0 ? r.cpu_cal : est, r.evals > 0 ? "" : " (estimate)");
      xs.push_back(r.n);
      cost.push_back(r.evals > 0 ? r.cpu_cal : est);
      sigc.push_back(r.sigc_cal > 0 ? r.sigc_cal : r.sigc_prop);
    }
    if (rows.size() >= 2) {
      std::printf("# CPU per evaluation ~ n^%.2f; cost of one calibration ~ n^%.2f\n",
                  log_log_slope(xs, [&] {
                    std::vector<double> v;
                    for (const Row& r : rows) v.push_back(r.cpu_eval);
                    return v;
                  }()),
                  log_log_slope(xs, cost));
      std::printf(
          "# calibrated sigma_c ~ n^%.2f (measured where calibrated, proportional estimate "
          "otherwise); at fixed D: sigma_c ~ R^-%.2f\n",
          log_log_slope(xs, sigc), log_log_slope(xs, sigc));
    }
    if (calibrate) {
      dem::BrazilianCalibrationSpec c = dem::read_brazilian_config(doc, fast ? "fast" : "");
      c.specimen.threads = threads;
      if (!cache.empty()) c.specimen.packing_cache_dir = cache;
      const double t0 = cpu_s();
      const auto r = dem::calibrate_brazilian(c);
      std::printf(
          "# calibration (%s preset, %d specimens of %.0f spheres across): %.1f CPU s, %.1f s "
          "wall, %d evaluations, sigma_c = %.4g MPa +- %.2g MPa\n",
          c.preset.c_str(), c.specimens, c.spheres_across, cpu_s() - t0, r.wall_s, r.evaluations,
          r.normal_cohesion_Pa * 1e-6, r.normal_cohesion_uncertainty_Pa * 1e-6);
    }
    return 0;
  });
}
