// Stressing model -> S_i and b_ij (hand case), and the kernels.h5 round trip and its checks.
#include <catch2/catch.hpp>
#include <cmath>
#include <filesystem>
#include <fstream>
#include <random>

#include "common/error.hpp"
#include "common/h5_file.hpp"
#include "common/toml_util.hpp"
#include "coupling/kernels_file.hpp"
#include "coupling/kernels_to_pbm.hpp"
#include "coupling/stressing.hpp"
#include "pbm/breakage.hpp"
#include "tests/test_tmp.hpp"

using namespace pulvis::coupling;
namespace fs = std::filesystem;

namespace {

fs::path fresh_dir(const std::string& name) {
  const fs::path d = pulvis::test::tmp_path("pulvis_test_coupling_" + name);
  fs::remove_all(d);
  fs::create_directories(d);
  return d;
}

// Kernels by hand: f = 5 kg/(J m), C = 0.05 J m/kg; one measured t_n curve with t(2) = 0.6,
// t(4) = 0.3, t(8) = 0.15, t(16) = 0.075 (its t10 = 0.1259); JK A = 0.5, b = 500 t/kWh, so that
// even the lowest energy, 20 J/kg = 5.6e-3 kWh/t, has t10 = 0.5 (1 - e^-2.78) = 0.469 > 0.1259.
Kernels hand_kernels() {
  Kernels k;
  k.probability.f_mat_kg_per_J_m = 5;
  k.probability.x_w_min_J_m_per_kg = 0.05;
  k.jk.A = 0.5;
  k.jk.b_per_kWh_per_t = 500;
  CellTn c;
  c.size_m = 2e-3;
  c.W_J_per_kg = 100;
  c.n_broken = 5;
  c.curve = TnCurve{{1, 2, 4, 8, 16}, {1, 0.6, 0.3, 0.15, 0.075}, 16};
  k.tn = {c};
  k.tn_n = c.curve.n;
  k.cells = {{2e-3, 100, 1, 10, 5}};
  k.cell_ci = {wilson_interval(5, 10)};
  return k;
}

Stressing hand_stressing() {
  Stressing s;
  s.frequency_per_s = 2;
  s.W_J_per_kg = {20, 60, 200};
  s.weight = {0.5, 0.3, 0.2};
  return s;
}

// Synthetic campaign: outcomes drawn from P with f = 5, C = 0.05; broken parents split into a
// Gaudin-Schuhmann-like set (mass fraction finer than y x equal to y: pieces of relative size
// 0.75, 0.375, ... carrying 1/2, 1/4, ...), unbroken ones stay whole.
std::vector<ImpactOutcome> synthetic_outcomes(std::uint64_t seed) {
  std::mt19937_64 rng(seed);
  std::vector<ImpactOutcome> out;
  for (double x : {1e-3, 2e-3, 4e-3})
    for (double W : {15.0, 40.0, 120.0, 320.0})
      for (int r = 0; r < 12; ++r) {
        ImpactOutcome o;
        o.size_m = x;
        o.W_m_J_per_kg = W;
        o.repeat = r;
        o.seed = rng();
        o.parent_mass_kg = 1e-5;
        o.x_res_m = x / 20;
        o.broken = std::bernoulli_distribution(breakage_probability(x, W, 5, 0.05))(rng);
        if (o.broken) {
          double left = 1.0, y = 1.0;
          for (int k = 0; k < 9; ++k, y /= 2) {
            o.fragment_size_m.push_back(0.75 * y * x);
            o.fragment_mass_kg.push_back(0.5 * left * o.parent_mass_kg);
            left *= 0.5;
          }
          o.fragment_size_m.push_back(0.75 * y * x);
          o.fragment_mass_kg.push_back(left * o.parent_mass_kg);
          o.largest_fraction = 0.5;
          o.t10 = fraction_finer(o, 10) * (1 + 0.05 * std::log(W / 100));
        } else {
          o.fragment_size_m = {x};
          o.fragment_mass_kg = {o.parent_mass_kg};
          o.largest_fraction = 1;
          o.t10 = 0;
        }
        out.push_back(o);
      }
  return out;
}

}  // namespace

TEST_CASE("S_i = nu sum_e w_e P(x_i, W_e) on a hand case") {
  // Grid 4, 2, 1, 0.5 mm (ratio 2; the 0.5 mm class is the sink). By hand, with
  // P = 1 - exp(-5 x (W - 0.05/x)):
  //   x = 4 mm: P = 0.139292, 0.613258, 0.976482 -> S = 2 (0.5 P1 + 0.3 P2 + 0.2 P3) = 0.897840
  //   x = 2 mm: P = 0, 0.295312, 0.826226        -> S = 0.507678
  //   x = 1 mm: P = 0, 0.048771, 0.527633        -> S = 0.240316
  //   sink: 0.
  const auto grid = pulvis::pbm::SizeGrid::geometric(4e-3, 2.0, 4);
  const auto pk = kernels_to_pbm(hand_kernels(), grid, hand_stressing());
  REQUIRE(pk.S_per_s.size() == 4);
  CHECK(pk.S_per_s(0) == Approx(0.897840).margin(1e-6));
  CHECK(pk.S_per_s(1) == Approx(0.507678).margin(1e-6));
  CHECK(pk.S_per_s(2) == Approx(0.240316).margin(1e-6));
  CHECK(pk.S_per_s(3) == 0.0);
  // Every energy's t10 is above the measured curve's, so each b^(e) is that curve on the grid,
  // whatever the weights: column 0: B = 1, t(2), t(4) -> b = 0.4, 0.3, 0.3; column 1: 0.4, 0.6;
  // column 2: 1.
  Eigen::MatrixXd expected = Eigen::MatrixXd::Zero(4, 4);
  expected.col(0).tail(3) << 0.4, 0.3, 0.3;
  expected.col(1).tail(2) << 0.4, 0.6;
  expected(3, 2) = 1;
  CHECK((pk.b - expected).cwiseAbs().maxCoeff() < 1e-14);
  REQUIRE_NOTHROW(pulvis::pbm::check_breakage_matrix(pk.b));
}

TEST_CASE("The log-normal spectrum keeps the mean; the vertical spindle derivation by hand") {
  const auto s = log_normal_stressing(3.0, 500.0, 0.8, 11);
  double mean = 0, wsum = 0;
  for (std::size_t e = 0; e < s.W_J_per_kg.size(); ++e) {
    mean += s.weight[e] * s.W_J_per_kg[e];
    wsum += s.weight[e];
  }
  CHECK(wsum == Approx(1).epsilon(1e-14));
  CHECK(mean == Approx(500).epsilon(1e-13));
  // Equal-probability classes of a log-normal are symmetric in ln W about the median.
  CHECK(std::log(s.W_J_per_kg[0]) + std::log(s.W_J_per_kg[10]) ==
        Approx(2 * std::log(s.W_J_per_kg[5])).epsilon(1e-12));

  // 3 rollers at 30 rpm: 1.5 passes/s. R = 0.8 m, delta = 5 mm: l = sqrt(2 R d - d^2) =
  // sqrt(0.008 - 0.000025) = 0.0893029 m. m_bed = 800 * 0.4 * l * 0.04 = 1.143077 kg.
  // W = F d / m_bed = 2e5 * 0.005 / 1.143077 = 874.832 J/kg. Track: 800 * 0.04 * 0.4 * 2 pi * 1.0
  // = 80.4248 kg of 200 kg hold-up -> 0.402124; nu = 1.5 * 0.402124 = 0.603186 1/s.
  VerticalSpindleStressing v;
  v.table_rpm = 30;
  v.rollers = 3;
  v.grinding_force_N = 2e5;
  v.roller_radius_m = 0.8;
  v.roller_width_m = 0.4;
  v.track_radius_m = 1.0;
  v.bed_depth_m = 0.04;
  v.bed_compression_m = 0.005;
  v.bed_bulk_density_kg_m3 = 800;
  v.holdup_kg = 200;
  v.spread_sigma_ln = 0;
  VerticalSpindleDerivation d;
  const auto vs = stressing_from_vertical_spindle(v, &d);
  CHECK(d.nip_length_m == Approx(0.0893029).epsilon(1e-6));
  CHECK(d.bed_mass_under_roller_kg == Approx(1.143077).epsilon(1e-6));
  CHECK(vs.W_J_per_kg.size() == 1);
  CHECK(vs.W_J_per_kg[0] == Approx(874.832).epsilon(1e-6));
  CHECK(vs.frequency_per_s == Approx(0.603186).epsilon(1e-6));
}

TEST_CASE("The [stressing] table is read and checked") {
  auto doc = pulvis::parse_toml(
      "[stressing]\nmodel = \"direct\"\nfrequency_per_s = 2\nenergies_J_per_kg = [20, 60, 200]\n"
      "weights = [0.5, 0.3, 0.2]\n",
      "mill.toml");
  const auto s = read_stressing(pulvis::TomlTable::root(doc).table("stressing"));
  CHECK(s.frequency_per_s == 2);
  CHECK(s.W_J_per_kg == std::vector<double>{20, 60, 200});
  auto bad = pulvis::parse_toml(
      "[stressing]\nmodel = \"direct\"\nfrequency_per_s = 2\nenergies_J_per_kg = [20, 60]\n"
      "weights = [0.5, 0.3]\n",
      "mill.toml");
  CHECK_THROWS_AS(read_stressing(pulvis::TomlTable::root(bad).table("stressing")),
                  pulvis::InputError);
  auto vsm = pulvis::parse_toml(
      "[stressing]\nmodel = \"vertical_spindle\"\ntable_rpm = 30\nrollers = 3\n"
      "grinding_force_kN = 200\nroller_radius_m = 0.8\nroller_width_m = 0.4\n"
      "track_radius_m = 1.0\nbed_depth_mm = 40\nbed_compression_mm = 50\n"
      "bed_bulk_density_kg_m3 = 800\nholdup_kg = 200\n",
      "mill.toml");
  try {
    (void)read_stressing(pulvis::TomlTable::root(vsm).table("stressing"));
    FAIL("compression beyond the bed depth accepted");
  } catch (const pulvis::InputError& e) {
    CHECK(std::string(e.what()).find("stressing.bed_compression_mm") != std::string::npos);
  }
}

// energy_utilisation multiplies every event energy, in both models: checked against the energies
// the same table gives without it (direct: the listed ones; vertical spindle: the hand case's
// F·δ/m_bed = 874.832 J/kg above, whose log-normal nodes are scaled to that mean exactly).
TEST_CASE("[stressing] energy_utilisation scales the event energies and is checked") {
  const std::string direct =
      "[stressing]\nmodel = \"direct\"\nfrequency_per_s = 2\nenergies_J_per_kg = [20, 60, 200]\n"
      "weights = [0.5, 0.3, 0.2]\n";
  const std::string spindle =
      "[stressing]\nmodel = \"vertical_spindle\"\ntable_rpm = 30\nrollers = 3\n"
      "grinding_force_kN = 200\nroller_radius_m = 0.8\nroller_width_m = 0.4\n"
      "track_radius_m = 1.0\nbed_depth_mm = 40\nbed_compression_mm = 5\n"
      "bed_bulk_density_kg_m3 = 800\nholdup_kg = 200\n";
  auto read = [](const std::string& text) {
    auto doc = pulvis::parse_toml(text, "mill.toml");
    return read_stressing(pulvis::TomlTable::root(doc).table("stressing"));
  };
  const auto d = read(direct + "energy_utilisation = 0.5\n");
  CHECK(d.W_J_per_kg == std::vector<double>{10, 30, 100});  // halves are exact in binary
  CHECK(d.weight == read(direct).weight);
  CHECK(d.frequency_per_s == 2);
  const auto plain = read(spindle), quarter = read(spindle + "energy_utilisation = 0.25\n");
  REQUIRE(quarter.W_J_per_kg.size() == plain.W_J_per_kg.size());
  double mean = 0;
  for (std::size_t e = 0; e < quarter.W_J_per_kg.size(); ++e) {
    CHECK(quarter.W_J_per_kg[e] == 0.25 * plain.W_J_per_kg[e]);  // a power of 2: exact
    mean += quarter.weight[e] * quarter.W_J_per_kg[e];
  }
  CHECK(mean == Approx(0.25 * 874.832).epsilon(1e-6));  // the hand case's 6 digits
  CHECK(quarter.frequency_per_s == plain.frequency_per_s);
  CHECK(quarter.description.find("energy utilisation 0.25") != std::string::npos);
  for (const char* bad : {"0", "-0.1", "1.5", "nan"}) {
    try {
      (void)read(direct + "energy_utilisation = " + bad + "\n");
      FAIL("energy_utilisation = " << bad << " accepted");
    } catch (const pulvis::InputError& e) {
      CHECK(std::string(e.what()).find("stressing.energy_utilisation") != std::string::npos);
    }
  }
}

TEST_CASE("kernels.h5 round trip; truncated file, missing attribute and another grid are errors") {
  const auto grid = pulvis::pbm::SizeGrid::geometric(8e-3, std::sqrt(2.0), 16);
  auto k = build_kernels(synthetic_outcomes(77), grid);
  k.campaign_config = "[campaign]\nsizes_mm = [1, 2, 4]\n";
  k.material = "coal A";
  const fs::path dir = fresh_dir("kernels_roundtrip");
  write_kernels(dir, k);
  REQUIRE(fs::exists(dir / "kernels_summary.csv"));
  {
    std::ifstream in(dir / "kernels_summary.csv");
    std::string first;
    std::getline(in, first);
    CHECK(first.rfind("# ", 0) == 0);
  }
  const auto r = read_kernels(dir / "kernels.h5");
  CHECK(r.probability.f_mat_kg_per_J_m == k.probability.f_mat_kg_per_J_m);
  CHECK(r.probability.x_w_min_J_m_per_kg == k.probability.x_w_min_J_m_per_kg);
  CHECK(r.probability.f_mat_se == k.probability.f_mat_se);
  CHECK(r.jk.A == k.jk.A);
  CHECK(r.jk.b_per_kWh_per_t == k.jk.b_per_kWh_per_t);
  CHECK(r.campaign_config == k.campaign_config);
  CHECK(r.material == "coal A");
  CHECK(r.seeds == k.seeds);
  REQUIRE(r.cells.size() == k.cells.size());
  for (std::size_t c = 0; c < k.cells.size(); ++c) {
    CHECK(r.cells[c].n == k.cells[c].n);
    CHECK(r.cells[c].broken == k.cells[c].broken);
    CHECK(r.tn[c].curve.t == k.tn[c].curve.t);
  }
  REQUIRE(r.grid);
  CHECK(r.breakage.b == k.breakage.b);
  CHECK(r.breakage.extrapolated == k.breakage.extrapolated);
  REQUIRE_NOTHROW(pulvis::pbm::check_breakage_matrix(r.breakage.b));
  REQUIRE(r.outcomes.size() == k.outcomes.size());
  CHECK(r.outcomes[7].seed == k.outcomes[7].seed);
  CHECK(r.outcomes[7].fragment_size_m == k.outcomes[7].fragment_size_m);

  // The same kernels on the mill: S and b from a direct stressing.
  REQUIRE_NOTHROW(check_grid_compatible(r, grid));
  const auto pk = kernels_to_pbm(r, grid, hand_stressing());
  REQUIRE_NOTHROW(pulvis::pbm::check_breakage_matrix(pk.b, 1e-12));
  // Another grid: an InputError naming the file and both grids.
  const auto other = pulvis::pbm::SizeGrid::geometric(8e-3, 2.0, 10);
  try {
    check_grid_compatible(r, other);
    FAIL("a different grid was accepted");
  } catch (const pulvis::InputError& e) {
    const std::string m = e.what();
    CHECK(m.find("kernels.h5") != std::string::npos);
    CHECK(m.find("16 classes") != std::string::npos);
    CHECK(m.find("10 classes") != std::string::npos);
  }
  CHECK_THROWS_AS(kernels_to_pbm(r, other, hand_stressing()), pulvis::InputError);

  // Truncated: the first half of the bytes.
  const fs::path cut = dir / "truncated.h5";
  {
    std::ifstream in(dir / "kernels.h5", std::ios::binary);
    std::string bytes((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
    std::ofstream out(cut, std::ios::binary);
    out.write(bytes.data(), static_cast<std::streamsize>(bytes.size() / 2));
  }
  try {
    (void)read_kernels(cut);
    FAIL("a truncated kernels file was read");
  } catch (const pulvis::InputError& e) {
    CHECK(std::string(e.what()).find("truncated.h5") != std::string::npos);
  }
  // Missing contract attribute x_w_min.
  const fs::path partial = dir / "partial.h5";
  {
    auto f = pulvis::H5File::create(partial.string());
    f.set_attr("/", "format", std::string("pulvis kernels 1"));
    f.set_attr("/", "f_mat", 1.0);
  }
  try {
    (void)read_kernels(partial);
    FAIL("a kernels file without x_w_min was read");
  } catch (const pulvis::InputError& e) {
    const std::string m = e.what();
    CHECK(m.find("partial.h5") != std::string::npos);
    CHECK(m.find("x_w_min") != std::string::npos);
  }
  CHECK_THROWS_AS(read_kernels(dir / "missing.h5"), pulvis::InputError);

  // Kernels without a grid (b comes from the t_n curves) fit any mill grid.
  const fs::path gridless = dir / "gridless";
  write_kernels(gridless, build_kernels(synthetic_outcomes(78)));
  const auto g = read_kernels(gridless / "kernels.h5");
  CHECK_FALSE(g.grid);
  REQUIRE_NOTHROW(check_grid_compatible(g, other));
  const auto pk_other = kernels_to_pbm(g, other, hand_stressing());
  REQUIRE_NOTHROW(pulvis::pbm::check_breakage_matrix(pk_other.b, 1e-12));
  CHECK(pk_other.S_per_s(0) > pk_other.S_per_s(5));  // coarser breaks more readily
  fs::remove_all(dir);
}

namespace {
// Root attribute standard_errors_available of FILE, or -1 when it is absent.
std::int64_t se_flag_in(const fs::path& file) {
  const auto f = pulvis::H5File::open_read(file.string());
  return f.has_attr("/", "standard_errors_available") ? f.attr_int("/", "standard_errors_available")
                                                      : -1;
}
// Rewrites the flag of FILE with raw HDF5 calls: absent (VALUE < 0, a file of an older writer)
// or VALUE.
void set_se_flag(const fs::path& file, std::int64_t value) {
  const hid_t f = H5Fopen(file.string().c_str(), H5F_ACC_RDWR, H5P_DEFAULT);
  REQUIRE(f >= 0);
  if (H5Aexists(f, "standard_errors_available") > 0)
    REQUIRE(H5Adelete(f, "standard_errors_available") >= 0);
  if (value >= 0) {
    const hid_t space = H5Screate(H5S_SCALAR);
    const hid_t a = H5Acreate2(f, "standard_errors_available", H5T_NATIVE_INT64, space, H5P_DEFAULT,
                               H5P_DEFAULT);
    REQUIRE(a >= 0);
    REQUIRE(H5Awrite(a, H5T_NATIVE_INT64, &value) >= 0);
    H5Aclose(a);
    H5Sclose(space);
  }
  REQUIRE(H5Fclose(f) >= 0);
}
// Overwrites the double attribute NAME of FILE's root (what another writer might have stored).
void set_attr_double(const fs::path& file, const char* name, double value) {
  const hid_t f = H5Fopen(file.string().c_str(), H5F_ACC_RDWR, H5P_DEFAULT);
  REQUIRE(f >= 0);
  const hid_t a = H5Aopen(f, name, H5P_DEFAULT);
  REQUIRE(a >= 0);
  REQUIRE(H5Awrite(a, H5T_NATIVE_DOUBLE, &value) >= 0);
  REQUIRE(H5Aclose(a) >= 0);
  REQUIRE(H5Fclose(f) >= 0);
}
std::string summary_text(const fs::path& dir) {
  std::ifstream in(dir / "kernels_summary.csv");
  return std::string((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
}
}  // namespace

TEST_CASE("kernels.h5 flags whether the probability fit has standard errors, older files too") {
  // The truth is the SEs themselves: the flag is 1 exactly when both are finite.
  const fs::path dir = fresh_dir("kernels_se_flag");
  const Kernels normal = build_kernels(synthetic_outcomes(77));  // 12 per cell: smooth optimum
  REQUIRE(std::isfinite(normal.probability.f_mat_se));
  REQUIRE(std::isfinite(normal.probability.x_w_min_se));
  // The kink case of test_breakage_probability.cpp (a fast fidelity-study campaign, 1.2 mm: 0/2,
  // 1/2, 1/2, 2/2, 2/2 broken at 3, 5.48, 10, 20, 100 J/kg): the best threshold sits on the
  // unbroken 3 J/kg cell and the SEs come out NaN.
  Kernels kink = normal;
  const double x = 1.2e-3;
  kink.probability = fit_breakage_probability({{x, 3, 1, 2, 0},
                                               {x, 3 * std::sqrt(10.0 / 3), 1, 2, 1},
                                               {x, 10, 1, 2, 1},
                                               {x, 20, 1, 2, 2},
                                               {x, 100, 1, 2, 2}});
  REQUIRE(std::isnan(kink.probability.f_mat_se));
  write_kernels(dir / "normal", normal);
  write_kernels(dir / "kink", kink);
  const fs::path normal_h5 = dir / "normal" / "kernels.h5", kink_h5 = dir / "kink" / "kernels.h5";
  CHECK(se_flag_in(normal_h5) == 1);
  CHECK(se_flag_in(kink_h5) == 0);
  CHECK(read_kernels(normal_h5).probability.standard_errors_available);
  CHECK_FALSE(read_kernels(kink_h5).probability.standard_errors_available);
  CHECK(summary_text(dir / "normal").find("\n# standard_errors_available = 1\n") !=
        std::string::npos);
  CHECK(summary_text(dir / "kink").find("\n# standard_errors_available = 0 (no standard errors") !=
        std::string::npos);

  // Separated outcomes (ci_chain's pattern: whole at 2 J/kg, broken at 300 and 3000, 2.6 mm):
  // f_Mat is unbounded above, so the optimizer's Hessian means nothing: the flag is 0,
  // `separated` is 1, the SEs and the correlation are NaN in the file, and the reason and the
  // infinite upper end survive the round trip.
  Kernels sep = normal;
  sep.probability = fit_breakage_probability(
      {{2.6e-3, 2, 1, 1, 0}, {2.6e-3, 300, 1, 1, 1}, {2.6e-3, 3000, 1, 1, 1}});
  REQUIRE(sep.probability.separated);
  write_kernels(dir / "sep", sep);
  const fs::path sep_h5 = dir / "sep" / "kernels.h5";
  CHECK(se_flag_in(sep_h5) == 0);
  CHECK(pulvis::H5File::open_read(sep_h5.string()).attr_int("/", "separated") == 1);
  {
    const auto h5 = pulvis::H5File::open_read(sep_h5.string());
    CHECK(std::isnan(h5.attr_double("/", "f_mat_se")));
    CHECK(std::isnan(h5.attr_double("/", "x_w_min_se")));
    CHECK(std::isnan(h5.attr_double("/", "f_mat_x_w_min_correlation")));
    // The fit itself is there: finite f_Mat and threshold, lower end of f's interval.
    CHECK(std::isfinite(h5.attr_double("/", "f_mat")));
    CHECK(std::isfinite(h5.attr_double("/", "f_mat_ci_low")));
  }
  const auto sep_read = read_kernels(sep_h5).probability;
  CHECK_FALSE(sep_read.standard_errors_available);
  CHECK(sep_read.separated);
  CHECK(std::isinf(sep_read.f_mat_ci_high));
  CHECK(standard_errors_note(sep_read) == standard_errors_note(sep.probability));
  CHECK(summary_text(dir / "sep")
            .find("\n# standard_errors_available = 0 (no standard errors "
                  "for f_Mat and x*W_m,min: f_Mat is unbounded above") != std::string::npos);
  CHECK_FALSE(read_kernels(normal_h5).probability.separated);
  // The header line of the fit gives no number where there is none: "se n/a", never "nan"
  // (the normal fit's SEs are finite numbers).
  for (const char* which : {"kink", "sep"}) {
    const std::string text = summary_text(dir / which);
    const std::string fit_line = text.substr(text.find("# P(x, W_m)"));
    const std::string line = fit_line.substr(0, fit_line.find('\n'));
    CHECK(line.find("f_mat_kg_per_J_m") != std::string::npos);
    CHECK(line.find("(se n/a, 95%") != std::string::npos);
    CHECK(line.find("nan") == std::string::npos);
  }
  {
    const std::string text = summary_text(dir / "normal");
    CHECK(text.find("(se n/a") == std::string::npos);
    CHECK(text.find("f_mat_kg_per_J_m = ") != std::string::npos);
  }

  // A file of an older writer, without the attribute: available iff the SEs are finite.
  set_se_flag(normal_h5, -1);
  set_se_flag(kink_h5, -1);
  REQUIRE(se_flag_in(kink_h5) == -1);
  CHECK(read_kernels(normal_h5).probability.standard_errors_available);
  CHECK_FALSE(read_kernels(kink_h5).probability.standard_errors_available);
  // A flag that contradicts the SEs is a damaged file.
  set_se_flag(kink_h5, 1);
  CHECK_THROWS_WITH(read_kernels(kink_h5), Catch::Contains("standard_errors_available"));
  // ... and so is a flag of 1 on separated outcomes.
  set_se_flag(sep_h5, 1);
  CHECK_THROWS_WITH(read_kernels(sep_h5), Catch::Contains("separated = 1"));
  // A separated file of an older writer, which stored the optimizer's finite SEs: read as NaN.
  set_se_flag(sep_h5, 0);
  set_attr_double(sep_h5, "f_mat_se", 12.5);
  set_attr_double(sep_h5, "x_w_min_se", 0.25);
  set_attr_double(sep_h5, "f_mat_x_w_min_correlation", 0.5);
  const auto old_sep = read_kernels(sep_h5).probability;
  CHECK_FALSE(old_sep.standard_errors_available);
  CHECK(std::isnan(old_sep.f_mat_se));
  CHECK(std::isnan(old_sep.x_w_min_se));
  CHECK(std::isnan(old_sep.correlation));
  fs::remove_all(dir);
}

TEST_CASE("A case file round-trips exactly; a truncated one is an input error") {
  const fs::path dir = fresh_dir("case_io");
  auto o = synthetic_outcomes(3)[47];  // 4 mm, 320 J/kg: broken with ten fragments
  REQUIRE(o.broken);
  write_case(dir, 12, o);
  CHECK(finished_cases(dir) == std::set<std::size_t>{12});
  const auto r = read_case_file(case_path(dir, 12));
  CHECK(r.size_m == o.size_m);
  CHECK(r.W_m_J_per_kg == o.W_m_J_per_kg);
  CHECK(r.seed == o.seed);
  CHECK(r.fragment_size_m == o.fragment_size_m);
  CHECK(r.fragment_mass_kg == o.fragment_mass_kg);
  CHECK(r.t10 == o.t10);
  {
    std::ifstream in(case_path(dir, 12), std::ios::binary);
    std::string bytes((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
    std::ofstream out(dir / "cases" / "case_000013.csv", std::ios::binary);
    out.write(bytes.data(), static_cast<std::streamsize>(bytes.size() * 2 / 3));
  }
  CHECK_THROWS_AS(read_case_file(case_path(dir, 13)), pulvis::InputError);
  fs::remove_all(dir);
}

// The summary's material line names the material once, whether the stored text starts with a
// material file's own "# material: SOURCE" comment or directly with its table.
TEST_CASE("kernels_summary.csv names the material once") {
  const fs::path dir = fresh_dir("kernels_material_line");
  Kernels k = build_kernels(synthetic_outcomes(77));
  k.material = "# material: /some/where/material.toml\n[material]\nyoung_Pa = 1e9\n";
  write_kernels(dir / "file", k);
  const std::string from_file = summary_text(dir / "file");
  CHECK(from_file.find("\n# material: /some/where/material.toml\n") != std::string::npos);
  CHECK(from_file.find("# material: # material:") == std::string::npos);
  k.material = "[material]\nyoung_Pa = 1e9\n";
  write_kernels(dir / "table", k);
  CHECK(summary_text(dir / "table").find("\n# material: [material]\n") != std::string::npos);
}
