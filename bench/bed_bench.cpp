// Benchmark (issue 7): particle-steps per second of a periodic bed of bonded agglomerates under
// confined simple shear, about 20,000 spheres, on 1 and 2 threads. Throughput only, never asserted.
#include <CLI/CLI.hpp>
#include <chrono>
#include <cstdio>
#include <ctime>
#include <iostream>

#include "common/cli_main.hpp"
#include "dem/bed.hpp"

using namespace pulvis::dem;

namespace {
double cpu_seconds() {
  timespec t{};
  clock_gettime(CLOCK_PROCESS_CPUTIME_ID, &t);
  return double(t.tv_sec) + 1e-9 * double(t.tv_nsec);
}
}  // namespace

int main(int argc, char** argv) {
  return pulvis::run_main("bed_bench", [&]() -> int {
    CLI::App app{"bed_bench: particle-steps/s of a sheared periodic bed of agglomerates"};
    int target_spheres = 20000;
    double diameter_mm = 2.4;
    long steps = 2000;
    std::vector<int> threads{1, 2};
    std::string loading = "shear_servo";
    app.add_option("--spheres", target_spheres, "approximate number of spheres");
    app.add_option("--diameter-mm", diameter_mm, "agglomerate diameter");
    app.add_option("--steps", steps, "loading steps timed per thread count");
    app.add_option("--threads", threads, "thread counts to time");
    app.add_option("--loading", loading, "shear | compression | shear_servo");
    CLI11_PARSE(app, argc, argv);

    const double R = 100e-6;
    const auto t0 = std::chrono::steady_clock::now();
    const Packing src = quick_dense_packing(4000, R, 7);
    const double t_pack =
        std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
    BedSpec s;
    s.material.young_Pa = 3.66e9;  // panel 8939 coal (data/coal/panel_8939.toml)
    s.material.stiffness_ratio = 0.46;
    s.material.density_kg_m3 = 1350;
    s.material.friction_deg = 29.89;
    s.material.normal_cohesion_Pa = 7.9e6;
    s.material.shear_cohesion_Pa = 3.95e6;
    s.material.interaction_ratio = 1.05;
    s.sphere_radius_m = R;
    const double D = diameter_mm * 1e-3;
    const double phi_in = 0.62;  // quick_dense_packing is ≈ 0.63 dense
    const double per_agg = phi_in * std::pow(D / (2 * R), 3);
    s.feed = {{D, 1.0}};
    s.agglomerates = std::max(1, static_cast<int>(std::lround(target_spheres / per_agg)));
    // Dilute enough that the agglomerates are placed directly (no preparatory compression): the
    // servo's compression is then part of the timed loading.
    s.solid_fraction = 0.1;
    s.loading = loading == "shear"         ? BedLoading::shear
                : loading == "compression" ? BedLoading::compression
                                           : BedLoading::shear_servo;
    s.strain_rate_1_s = 50;
    s.confining_stress_Pa = 0.5e6;
    s.samples = 10;
    s.confine_max_strain = 1e-9;  // no confining stage: only the loading is timed
    std::printf("# source packing: %zu spheres in %.1f s\n", src.size(), t_pack);
    std::printf(
        "threads,spheres,agglomerates,steps,wall_s,particle_steps_per_s,cpu_s,"
        "particle_steps_per_cpu_s\n");
    for (int nt : threads) {
      s.threads = nt;
      const double dt = BedSimulation(s, src).sim().time_step();
      s.end_strain = s.strain_rate_1_s * dt * static_cast<double>(steps);
      BedSimulation run(s, src);
      run.prepare();
      // Process CPU time of the loading (all threads): on a loaded machine the wall-clock
      // throughput understates the code, the CPU throughput does not depend on other jobs.
      const double cpu0 = cpu_seconds();
      run.load();
      const double cpu = cpu_seconds() - cpu0;
      const BedResult r = run.result();
      std::printf("%d,%zu,%zu,%ld,%.3f,%.4g,%.3f,%.4g\n", nt, r.spheres, r.parents.size(), r.steps,
                  r.wall_s, r.particle_steps_per_s, cpu,
                  cpu > 0 ? double(r.spheres) * double(r.steps) / cpu : 0.0);
      std::fflush(stdout);
    }
    return 0;
  });
}
