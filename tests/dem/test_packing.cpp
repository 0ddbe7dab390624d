#include <Eigen/LU>
#include <catch2/catch.hpp>
#include <cmath>
#include <filesystem>
#include <fstream>
#include <numbers>
#include <stdexcept>

#include "common/error.hpp"
#include "common/h5_file.hpp"
#include "dem/packing.hpp"
#include "tests/test_tmp.hpp"

using namespace pulvis;
using namespace pulvis::dem;
namespace fs = std::filesystem;

namespace {
fs::path temp_file(const std::string& name) {
  return pulvis::test::tmp_path("pulvis_test_packing_" + name);
}

void write_text(const fs::path& p, const std::string& text) {
  std::ofstream(p) << text;
}

// Expects InputError whose message names the file and contains every one of WORDS.
void require_input_error(const fs::path& p, const std::vector<std::string>& words) {
  try {
    (void)read_packing_csv(p.string());
    FAIL("no InputError for " << p);
  } catch (const InputError& e) {
    const std::string m = e.what();
    CHECK(m.find(p.string()) != std::string::npos);
    for (const auto& w : words) {
      INFO(m);
      CHECK(m.find(w) != std::string::npos);
    }
  }
}

double periodic_overlap_max(const Packing& p) {  // largest overlap / min radius, brute force
  const auto& L = *p.box_m;
  double worst = -1e300;
  for (std::size_t i = 0; i < p.size(); ++i)
    for (std::size_t j = i + 1; j < p.size(); ++j) {
      double d2 = 0;
      for (int k = 0; k < 3; ++k) {
        double d = p.center_m[i][k] - p.center_m[j][k];
        d -= L[k] * std::round(d / L[k]);
        d2 += d * d;
      }
      const double u = p.radius_m[i] + p.radius_m[j] - std::sqrt(d2);
      worst = std::max(worst, u / std::min(p.radius_m[i], p.radius_m[j]));
    }
  return worst;
}
}  // namespace

TEST_CASE("Packing CSV round trip keeps every value and the box") {
  Packing p;
  p.center_m = {{0.1, 0.2, 0.3}, {1.0 / 3.0, 2e-7, -4.5e-5}, {7, 8, 9}};
  p.radius_m = {1e-4, 1.0000000000000002e-4, 0.99e-4};
  p.box_m = std::array<double, 3>{1e-2, 2e-2, 3e-2};
  const auto path = temp_file("roundtrip.csv");
  write_packing_csv(path.string(), p);
  const Packing q = read_packing_csv(path.string());
  CHECK(q.center_m == p.center_m);  // shortest round-trip text: exact
  CHECK(q.radius_m == p.radius_m);
  REQUIRE(q.box_m);
  CHECK(*q.box_m == *p.box_m);
  fs::remove(path);

  // Columns in another order, extra column, comments and blank lines.
  const auto other = temp_file("reordered.csv");
  write_text(other, "# from elsewhere\nradius_m, id ,z_m,y_m,x_m\n\n2e-4,7,3,2,1\r\n");
  const Packing r = read_packing_csv(other.string());
  REQUIRE(r.size() == 1);
  CHECK(r.center_m[0] == std::array<double, 3>{1, 2, 3});
  CHECK(r.radius_m[0] == 2e-4);
  CHECK_FALSE(r.box_m);
  fs::remove(other);
}

TEST_CASE("Bad packing CSVs are input errors naming file, line and column") {
  const auto p = temp_file("bad.csv");
  write_text(p, "x_m,y_m,radius_m\n0,0,1e-4\n");
  require_input_error(p, {"line 1", "missing column 'z_m'"});
  write_text(p, "x_m,y_m,z_m,radius_m\n0,0,0,1e-4\n0,abc,0,1e-4\n");
  require_input_error(p, {"line 3", "'y_m'", "abc", "number"});
  write_text(p, "x_m,y_m,z_m,radius_m\n0,0,0,-1e-4\n");
  require_input_error(p, {"line 2", "'radius_m'", "-1e-4", "positive"});
  write_text(p, "x_m,y_m,z_m,radius_m\n0,0,0,0\n");
  require_input_error(p, {"line 2", "'radius_m'"});
  write_text(p, "x_m,y_m,z_m,radius_m\n0,0,0\n");
  require_input_error(p, {"line 2", "fields"});
  write_text(p, "x_m,y_m,z_m,radius_m\n0,0,nan,1e-4\n");
  require_input_error(p, {"line 2", "'z_m'"});
  write_text(p, "0,0,0,1e-4\n");  // data without a header
  require_input_error(p, {"line 1", "missing column"});
  write_text(p, "");
  require_input_error(p, {"header"});
  fs::remove(p);
  CHECK_THROWS_AS(read_packing_csv("/nonexistent/pulvis_packing.csv"), InputError);
}

TEST_CASE("Packing HDF5 round trip with provenance") {
  PackingSpec spec;
  spec.seed = 42;
  spec.n_spheres = 3;
  PackingReport rep;
  rep.solid_fraction = 0.63;
  Packing p;
  p.center_m = {{1, 2, 3}, {4, 5, 6}, {7, 8, 9.5}};
  p.radius_m = {1, 2, 3};
  p.box_m = std::array<double, 3>{10, 11, 12};
  const auto path = temp_file("roundtrip.h5");
  write_packing_h5(path.string(), p, &spec, &rep);
  const Packing q = read_packing_h5(path.string());
  CHECK(q.center_m == p.center_m);
  CHECK(q.radius_m == p.radius_m);
  REQUIRE(q.box_m);
  CHECK(*q.box_m == *p.box_m);
  CHECK(packing_h5_spec_hash(path.string()) == spec_hash(spec));
  auto f = H5File::open_read(path.string());
  CHECK(f.attr_int("/", "seed") == 42);
  CHECK(f.attr_double("/", "solid_fraction") == 0.63);
  CHECK(f.attr_string("/", "pulvis_version").size() > 0);
  CHECK(f.attr_double("/", "spec_radius_m") == spec.radius_m);
  fs::remove(path);
  CHECK_THROWS_AS(read_packing_h5("/nonexistent/pulvis_packing.h5"), InputError);

  // The hash changes with any field and with the seed, and is stable for equal specs.
  PackingSpec other = spec;
  CHECK(spec_hash(other) == spec_hash(spec));
  other.seed = 43;
  CHECK(spec_hash(other) != spec_hash(spec));
  other = spec;
  other.r_rel_fuzz = 0.1;
  CHECK(spec_hash(other) != spec_hash(spec));
}

TEST_CASE("Random rotations are orthonormal with det 1 and uniform on SO(3)") {
  Eigen::Matrix3d mean = Eigen::Matrix3d::Zero();
  const int n = 20000;
  double trace_sq = 0;
  for (int s = 0; s < n; ++s) {
    const Eigen::Matrix3d R = random_rotation(static_cast<std::uint64_t>(s));
    if (s < 200) {
      CHECK((R.transpose() * R - Eigen::Matrix3d::Identity()).norm() < 1e-13);
      CHECK(R.determinant() == Approx(1.0).epsilon(1e-13));
    }
    mean += R;
    trace_sq += R.trace() * R.trace();
  }
  mean /= n;
  // Haar measure: E[R] = 0 and each entry has variance 1/3, so the mean of n draws has standard
  // deviation sqrt(1/(3n)) = 0.0041; 5σ = 0.02. tr(R) is the character of the spin-1
  // representation, so E[tr²] = 1 and E[tr⁴] = 3: tr² has standard deviation sqrt(2), its mean
  // over n draws 0.010; 0.06 is 6σ.
  CHECK(mean.cwiseAbs().maxCoeff() < 0.02);
  CHECK(trace_sq / n == Approx(1.0).margin(0.06));
  CHECK((random_rotation(7) - random_rotation(7)).norm() == 0.0);  // reproducible
}

TEST_CASE("Random insertion: no overlap, the requested solid fraction, reproducible") {
  PackingSpec spec;
  spec.n_spheres = 1500;
  spec.r_rel_fuzz = 0.2;
  spec.initial_solid_fraction = 0.25;
  spec.seed = 5;
  const Packing p = insert_random_spheres(spec);
  REQUIRE(p.size() == 1500);
  CHECK(solid_fraction(p) == Approx(0.25).epsilon(1e-12));
  CHECK(periodic_overlap_max(p) <= 0.0);
  for (double r : p.radius_m) {
    CHECK(r >= 0.8 * spec.radius_m);
    CHECK(r <= 1.2 * spec.radius_m);
  }
  for (const auto& c : p.center_m)
    for (int k = 0; k < 3; ++k) CHECK((c[k] >= 0 && c[k] < (*p.box_m)[k]));
  CHECK(insert_random_spheres(spec).center_m == p.center_m);
  spec.seed = 6;
  CHECK(insert_random_spheres(spec).center_m != p.center_m);
}

TEST_CASE("Crops: centres inside, counts agree between seeds, oversized crops refused") {
  PackingSpec spec;
  spec.n_spheres = 20000;
  spec.initial_solid_fraction = 0.3;
  spec.seed = 11;
  const Packing p = insert_random_spheres(spec);
  const double L = (*p.box_m)[0];
  const double D = 0.6 * L;
  const double number_density = p.size() / (L * L * L);
  const double expected = number_density * std::numbers::pi * D * D * D / 6;  // ~2260

  const Packing a = crop_sphere(p, D, 1), b = crop_sphere(p, D, 2);
  for (const Packing* c : {&a, &b}) {
    for (const auto& x : c->center_m)
      CHECK(std::sqrt(x[0] * x[0] + x[1] * x[1] + x[2] * x[2]) <= D / 2 * (1 + 1e-12));
    // Counts of a random packing in a volume scatter at most like Poisson: 5·sqrt(2260) ≈ 240.
    CHECK(std::abs(double(c->size()) - expected) < 5 * std::sqrt(expected));
  }
  CHECK(std::abs(double(a.size()) - double(b.size())) < 5 * std::sqrt(2 * expected));
  CHECK(a.center_m != b.center_m);
  CHECK(crop_sphere(p, D, 1).center_m == a.center_m);  // reproducible from the seed

  const double t = 0.2 * L;
  const Packing disc = crop_disc(p, D, t, 3);
  const double expected_disc = number_density * std::numbers::pi * D * D / 4 * t;
  CHECK(std::abs(double(disc.size()) - expected_disc) < 5 * std::sqrt(expected_disc));
  for (const auto& x : disc.center_m) {
    CHECK(std::abs(x[2]) <= t / 2 * (1 + 1e-12));
    CHECK(std::hypot(x[0], x[1]) <= D / 2 * (1 + 1e-12));
  }

  CHECK_NOTHROW(crop_sphere(p, L, 4));  // exactly the box fits
  CHECK_THROWS_AS(crop_sphere(p, 1.01 * L, 4), std::invalid_argument);
  // A disc of diameter L and thickness L/2 fits in the cube only with its axis along a box axis
  // (half-extent h·|u_k| + a·sqrt(1 − u_k²) ≤ L/2 needs u_k = 0 or |u_k| ≥ 0.8 for every k).
  CHECK_THROWS_AS(crop_disc(p, 1.0 * L, 0.5 * L, 5), std::invalid_argument);
  CHECK_THROWS_AS(crop_sphere(p, -1, 4), std::invalid_argument);

  // Without a box the centres' bounding box bounds the crop.
  Packing loose = p;
  loose.box_m.reset();
  CHECK_NOTHROW(crop_sphere(loose, 0.5 * L, 1));
  CHECK_THROWS_AS(crop_sphere(loose, 1.0 * L, 1), std::invalid_argument);
}

TEST_CASE("Generator: dense frictionless packing at the target stress, cached and reproducible") {
  PackingSpec spec;
  spec.n_spheres = 300;  // small: the test runs ~30000 steps; 4000 spheres take ~20 s
  spec.r_rel_fuzz = 0.1;
  spec.seed = 21;
  const fs::path dir = temp_file("generator_cache");
  fs::remove_all(dir);
  PackingReport rep;
  const Packing p = load_or_generate(dir, spec, &rep);
  REQUIRE(fs::exists(packing_cache_path(dir, spec)));
  REQUIRE(p.size() == 300);
  REQUIRE(p.box_m);
  // Frictionless random close packing is φ ≈ 0.64 (Scott & Kilgour 1969; O'Hern et al. 2003);
  // 300 spheres and a finite compression rate scatter it by about ±0.01.
  CHECK(solid_fraction(p) > 0.61);
  CHECK(solid_fraction(p) < 0.66);
  CHECK(rep.solid_fraction == Approx(solid_fraction(p)).epsilon(1e-9));
  CHECK(rep.mean_stress_Pa == Approx(spec.target_stress_rel_E * spec.young_Pa).epsilon(0.05));
  CHECK(rep.unbalanced < spec.unbalanced_tol);
  // Isostatic frictionless packings have Z ≈ 6 contacts per sphere (rattlers lower the mean).
  CHECK(rep.mean_coordination > 5.0);
  CHECK(rep.mean_coordination < 6.6);
  // At p = 3e-4·E the mean overlap is ~1e-3·R; none may exceed 2 % of R (brute-force check).
  CHECK(periodic_overlap_max(p) < 0.02);
  CHECK(periodic_overlap_max(p) == Approx(rep.max_overlap_rel_R).margin(1e-3));
  for (const auto& c : p.center_m)
    for (int k = 0; k < 3; ++k) CHECK((c[k] >= 0 && c[k] < (*p.box_m)[k]));

  // Cached: the second call reads the file; a fresh generation is bit-identical.
  PackingReport rep2;
  const Packing cached = load_or_generate(dir, spec, &rep2);
  CHECK(cached.center_m == p.center_m);
  CHECK(rep2.steps == rep.steps);
  CHECK(generate_packing(spec).center_m == p.center_m);
  fs::remove_all(dir);
}
