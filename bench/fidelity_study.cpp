// fidelity_study: the speed-accuracy trade of the fidelity presets (coupling/fidelity.hpp,
// pbm/fidelity.hpp). For each preset and a reference it runs the impact campaign of CONFIG (the
// source packing generated and cached first, timed apart), extracts the kernels, feeds them to
// the vertical spindle mill at the mill preset of the same name, and prints the process CPU time
// and the error against the reference of f_Mat, x*W_m,min, t10 at two energies, S_i and the
// predicted % passing 75 um. Writes OUT/fidelity_study.csv and, with gnuplot, OUT/fidelity.png.
//
// The reference is a preset name (default: accurate, the most accurate setting this machine
// affords within the study's time; README says what was used) or "custom" with the --ref-* knobs.
// With --reuse a setting whose folder holds kernels.h5 and cpu.txt is not run again.
#include <sys/resource.h>

#include <CLI/CLI.hpp>
#include <algorithm>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <iostream>
#include <string>
#include <vector>

#include "common/atomic_file.hpp"
#include "common/cli_main.hpp"
#include "common/toml_util.hpp"
#include "common/version.hpp"
#include "coupling/campaign.hpp"
#include "coupling/campaign_config.hpp"
#include "coupling/campaign_dem.hpp"
#include "coupling/campaign_kernels.hpp"
#include "coupling/fidelity.hpp"
#include "coupling/kernels_file.hpp"
#include "coupling/kernels_to_pbm.hpp"
#include "coupling/stressing.hpp"
#include "pbm/mill_config.hpp"
#include "pbm/mill_run.hpp"
#include "pbm/psd.hpp"

namespace fs = std::filesystem;
using namespace pulvis;
using namespace pulvis::coupling;

namespace {

double process_cpu_s() {
  rusage u{};
  getrusage(RUSAGE_SELF, &u);
  return u.ru_utime.tv_sec + u.ru_stime.tv_sec + 1e-6 * (u.ru_utime.tv_usec + u.ru_stime.tv_usec);
}

struct Setting {
  std::string name;         // folder and row name
  std::string preset;       // campaign and mill preset ("" for custom)
  std::string mill_preset;  // mill preset name
};

struct Row {
  std::string name;
  double spheres_across = 0, radius_um = 0, dt_safety = 0;
  int repeats = 0, energies = 0, spheres = 0;
  double packing_cpu_s = 0, impacts_cpu_s = 0;
  double f_mat = 0, x_w_min = 0, t10_lo = 0, t10_hi = 0, p75 = 0;
  double f_mat_ci_low = 0, f_mat_ci_high = 0, x_w_min_ci_low = 0, x_w_min_ci_high = 0;
  Eigen::VectorXd S;
};

double rel(double v, double ref) {
  return ref != 0 ? (v - ref) / ref : v - ref;
}

}  // namespace

int main(int argc, char** argv) {
  return run_main("fidelity_study", [&]() -> int {
    CLI::App app{"fidelity_study: CPU time and error of the fidelity presets against a reference"};
    std::string config = "data/campaigns/fidelity_study.toml";  // run from the source folder
    std::string mill = "data/mills/vertical_spindle.toml";
    std::string stressing_file = "data/campaigns/vertical_spindle_stressing.toml";
    std::string out = "out/bench/fidelity";
    std::vector<std::string> presets = {"fast", "balanced", "accurate"};
    std::string reference = "accurate";
    double ref_across = 16, ref_dt = 0.25, W_lo = 20, W_hi = 100;
    int ref_repeats = 4, ref_energies = 5, threads = 2;
    bool reuse = false, no_plot = false;
    app.add_option("--config", config, "campaign config without the preset's knobs");
    app.add_option("--mill", mill, "mill config for the % passing 75 um");
    app.add_option("--stressing", stressing_file, "TOML with the mill's [stressing] table");
    app.add_option("--out", out, "folder of the campaigns and the table");
    app.add_option("--presets", presets, "presets to run");
    app.add_option("--reference", reference, "a preset name, or custom (the --ref-* knobs)");
    app.add_option("--ref-spheres-across", ref_across, "custom reference: spheres across");
    app.add_option("--ref-dt-safety", ref_dt, "custom reference: dt safety factor");
    app.add_option("--ref-repeats", ref_repeats, "custom reference: repeats");
    app.add_option("--ref-energies", ref_energies, "custom reference: energies per size");
    app.add_option("--t10-low", W_lo, "lower energy W_m [J/kg] of the t10 error");
    app.add_option("--t10-high", W_hi, "higher energy W_m [J/kg] of the t10 error");
    app.add_option("--threads", threads, "impacts at once");
    app.add_flag("--reuse", reuse, "do not rerun a setting whose folder is complete");
    app.add_flag("--no-plot", no_plot, "no gnuplot figure");
    CLI11_PARSE(app, argc, argv);

    std::vector<Setting> settings;
    const bool ref_is_preset = reference != "custom";
    if (ref_is_preset) (void)campaign_fidelity(reference, "(command line)", "--reference");
    if (!ref_is_preset) settings.push_back({"reference", "", "accurate"});
    for (const auto& p : presets) settings.push_back({p, p, p});

    const TomlDoc base_doc = load_toml(config);
    const pbm::MillConfig base_mill = pbm::load_mill_config(mill, {true, ""});
    const TomlDoc sdoc = load_toml(stressing_file);
    const Stressing stressing = read_stressing(TomlTable::root(sdoc).table("stressing"));
    const fs::path cache = fs::path(out) / "packings";
    ensure_directory(cache);

    std::vector<Row> rows;
    for (const Setting& st : settings) {
      TomlDoc doc = base_doc;
      if (st.preset.empty()) {
        auto* cp = doc.root["campaign"].as_table();
        cp->insert_or_assign("spheres_across", ref_across);
        cp->insert_or_assign("repeats", ref_repeats);
        cp->insert_or_assign("energies_per_size", ref_energies);
        if (!doc.root.contains("run")) doc.root.insert("run", toml::table{});
        doc.root["run"].as_table()->insert_or_assign("dt_safety", ref_dt);
      }
      const CampaignConfig c = read_campaign_config(doc, "", st.preset);
      const fs::path dir = fs::path(out) / st.name;
      Row r;
      r.name = st.name;
      r.radius_um = c.impact.agglomerate.sphere_radius_m * 1e6;
      r.spheres_across = c.grid.sizes_m.front() / (2 * c.impact.agglomerate.sphere_radius_m);
      r.dt_safety = c.impact.dt_safety;
      r.repeats = c.grid.repeats;
      r.energies = static_cast<int>(c.grid.W_m_J_per_kg.size());
      const fs::path cpu_file = dir / "cpu.txt";
      if (reuse && fs::exists(dir / "kernels.h5") && fs::exists(cpu_file)) {
        std::ifstream in(cpu_file);
        in >> r.packing_cpu_s >> r.impacts_cpu_s >> r.spheres;
      } else {
        fs::remove_all(dir);
        prepare_campaign_dir(dir, campaign_record(c));
        std::fprintf(stderr, "fidelity_study: %s: %d energies x %d repeats at R = %.4g um\n",
                     st.name.c_str(), r.energies, r.repeats, r.radius_um);
        // Warm-up: the source packing (generated once per radius and cached) and one impact.
        const double t0 = process_cpu_s();
        const dem::ImpactResult warm =
            dem::run_impact(case_impact_spec(c, campaign_case(c.grid, 0), cache));
        const double t1 = process_cpu_s();
        r.spheres = warm.spheres;
        CampaignRunOptions opt;
        opt.threads = threads;
        opt.progress = true;
        run_campaign_cases(c.grid, dir, dem_case_runner(c, dir, cache), opt);
        const double t2 = process_cpu_s();
        r.impacts_cpu_s = t2 - t1;
        // The warm-up's impact is one of the campaign's (case 0): its packing share is the rest.
        r.packing_cpu_s =
            std::max(0.0, (t1 - t0) - r.impacts_cpu_s / static_cast<double>(case_count(c.grid)));
        CampaignKernelsOptions kopt;
        kopt.plots = false;
        extract_campaign_kernels(c, dir, kopt);
        write_file_atomically(cpu_file, [&](std::ostream& o) {
          o << r.packing_cpu_s << ' ' << r.impacts_cpu_s << ' ' << r.spheres << '\n';
        });
      }
      // Rebuilt from the cases rather than read back from kernels.h5: read_kernels refuses a JK
      // fit with A > 1, which a coarse campaign can give (the kernels.h5 itself is written).
      const Kernels k = build_kernels(collect_outcomes(c.grid, dir), c.kernels_grid);
      r.f_mat = k.probability.f_mat_kg_per_J_m;
      r.x_w_min = k.probability.x_w_min_J_m_per_kg;
      r.f_mat_ci_low = k.probability.f_mat_ci_low;
      r.f_mat_ci_high = k.probability.f_mat_ci_high;
      r.x_w_min_ci_low = k.probability.x_w_min_ci_low;
      r.x_w_min_ci_high = k.probability.x_w_min_ci_high;
      auto t10 = [&](double W) {
        return k.jk.A * (1 - std::exp(-k.jk.b_per_kWh_per_t * W / kJ_per_kg_per_kWh_per_t));
      };
      r.t10_lo = t10(W_lo);
      r.t10_hi = t10(W_hi);
      // S_i on the mill config's own grid (same classes for every setting).
      r.S = selection_from_stressing(k.probability, base_mill.grid, stressing);
      pbm::MillConfigOptions mo;
      mo.external_kernels = true;
      mo.fidelity = st.mill_preset;
      const pbm::MillConfig mc = pbm::load_mill_config(mill, mo);
      const PbmKernels pk = kernels_to_pbm(k, mc.grid, stressing);
      pbm::Kernels mk;
      mk.S_per_s = pk.S_per_s;
      mk.b = pk.b;
      const pbm::MillResult res = pbm::run_mill(mc, mk);
      r.p75 = pbm::percent_passing_75um(
          pbm::cumulative_from_fractions(mc.grid, res.outputs.back().mass_fraction));
      rows.push_back(r);
    }

    const Row* ref = nullptr;
    for (const auto& r : rows)
      if (r.name == (ref_is_preset ? reference : std::string("reference"))) ref = &r;
    if (!ref) throw InputError("(command line)", "--reference", reference, "one of --presets");

    std::printf("fidelity_study (pulvis %s): %s, mill %s; reference = %s\n", pulvis::version,
                config.c_str(), mill.c_str(), ref->name.c_str());
    std::printf(
        "reference: f_Mat = %.4g kg/(J m) [95%% %.4g, %.4g], x*W_m,min = %.4g J m/kg [95%% %.4g, "
        "%.4g], t10(%g J/kg) = %.4g, t10(%g J/kg) = %.4g, %% passing 75 um = %.3f %%\n",
        ref->f_mat, ref->f_mat_ci_low, ref->f_mat_ci_high, ref->x_w_min, ref->x_w_min_ci_low,
        ref->x_w_min_ci_high, W_lo, ref->t10_lo, W_hi, ref->t10_hi, ref->p75);
    std::printf("%-10s %7s %6s %5s %4s %4s %7s %10s %10s %9s %9s %9s %9s %9s %9s %9s\n", "setting",
                "across", "R_um", "dt_sf", "rep", "n_W", "spheres", "pack_cpu_s", "imp_cpu_s",
                "cpu/ref", "d_fMat", "d_xWmin", "d_t10_lo", "d_t10_hi", "dS_max", "d_p75_pt");
    const fs::path csv = fs::path(out) / "fidelity_study.csv";
    std::ofstream o(csv);
    o << "# fidelity_study, pulvis " << pulvis::version << ", config " << config << ", mill "
      << mill << ", reference " << ref->name << "; errors relative to the reference (d_p75_pt in "
      << "percentage points, dS_max = max_i |S_i - S_ref,i| / max_i S_ref,i)\n"
      << "setting,spheres_across,sphere_radius_um,dt_safety,repeats,energies,spheres,"
         "packing_cpu_s,impacts_cpu_s,cpu_over_ref,f_mat,x_w_min,t10_lo,t10_hi,p75_pct,"
         "d_f_mat_rel,d_x_w_min_rel,d_t10_lo_rel,d_t10_hi_rel,d_S_max_rel,d_p75_pt\n";
    for (const auto& r : rows) {
      const double dS = (r.S - ref->S).cwiseAbs().maxCoeff() / std::max(1e-300, ref->S.maxCoeff());
      const double cpu_ratio = r.impacts_cpu_s / ref->impacts_cpu_s;
      std::printf(
          "%-10s %7.3g %6.3g %5.3g %4d %4d %7d %10.1f %10.1f %9.3g %+9.3f %+9.3f %+9.3f %+9.3f "
          "%9.3f %+9.2f\n",
          r.name.c_str(), r.spheres_across, r.radius_um, r.dt_safety, r.repeats, r.energies,
          r.spheres, r.packing_cpu_s, r.impacts_cpu_s, cpu_ratio, rel(r.f_mat, ref->f_mat),
          rel(r.x_w_min, ref->x_w_min), rel(r.t10_lo, ref->t10_lo), rel(r.t10_hi, ref->t10_hi), dS,
          r.p75 - ref->p75);
      o << r.name << ',' << r.spheres_across << ',' << r.radius_um << ',' << r.dt_safety << ','
        << r.repeats << ',' << r.energies << ',' << r.spheres << ',' << r.packing_cpu_s << ','
        << r.impacts_cpu_s << ',' << cpu_ratio << ',' << r.f_mat << ',' << r.x_w_min << ','
        << r.t10_lo << ',' << r.t10_hi << ',' << r.p75 << ',' << rel(r.f_mat, ref->f_mat) << ','
        << rel(r.x_w_min, ref->x_w_min) << ',' << rel(r.t10_lo, ref->t10_lo) << ','
        << rel(r.t10_hi, ref->t10_hi) << ',' << dS << ',' << r.p75 - ref->p75 << '\n';
    }
    o.close();
    std::printf(
        "(cpu: process CPU seconds, taken under whatever load the machine had; imp_cpu_s = the "
        "campaign's impacts with the source packing cached, pack_cpu_s = generating that packing "
        "once; errors relative to the reference, d_p75_pt in percentage points, dS_max = max_i "
        "|S_i - S_ref,i| / max_i S_ref,i)\nwrote %s\n",
        csv.string().c_str());
    if (no_plot) return 0;
    // Error against CPU time, log-log: one point per setting and quantity.
    const fs::path gp = fs::path(out) / "fidelity.gp", png = fs::path(out) / "fidelity.png";
    {
      std::ofstream g(gp);
      g << "set terminal pngcairo size 900,600 noenhanced\nset output '" << png.string() << "'\n"
        << "set datafile separator ','\nset logscale xy\nset key outside right\n"
        << "set xlabel 'campaign CPU time (impacts) [s]'\n"
        << "set ylabel '|error| against the reference (relative; % passing 75 um: points/100)'\n"
        << "set title 'fidelity presets: error against CPU time (reference: " << ref->name
        << ")'\nset yrange [1e-4:*]\n"
        << "plot for [c in '16 17 18 19 20'] '" << csv.string()
        << "' every ::0 using 9:(abs(column(int(c)))>1e-4 ? abs(column(int(c))) : 1e-4)"
           ":(stringcolumn(1)) with linespoints pt 7 title word('f_Mat x*W_m,min t10(lo) t10(hi) "
           "S_i', int(c)-15), '"
        << csv.string()
        << "' using 9:(abs($21)/100>1e-4 ? abs($21)/100 : 1e-4) with linespoints pt 5 title "
           "'% passing 75 um', '"
        << csv.string() << "' using 9:(1e-4):1 with labels offset 0,1 notitle\n";
    }
    const std::string cmd = "gnuplot '" + gp.string() + "' 2>/dev/null";
    if (std::system(cmd.c_str()) == 0)
      std::printf("wrote %s\n", png.string().c_str());
    else
      std::printf("no plot (gnuplot missing or failed)\n");
    return 0;
  });
}
