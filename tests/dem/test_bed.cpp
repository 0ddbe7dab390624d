// The periodic bed of agglomerates (issue 7, dem/bed.hpp): servo, energy balance, unbreakable
// bonds, rate independence at low inertial number, one agglomerate against the same agglomerate
// alone, bad input. Soft spheres (E = 1e8 Pa) keep the time step large and the tests short; every
// check compares with an independent truth (target stress, conservation of energy, free-space
// run), never with an earlier output of this code.
#include <catch2/catch.hpp>
#include <cmath>
#include <filesystem>
#include <map>
#include <set>

#include "common/error.hpp"
#include "common/toml_util.hpp"
#include "dem/bed.hpp"
#include "dem/bed_config.hpp"

using namespace pulvis;
using namespace pulvis::dem;

namespace {

constexpr double kR = 100e-6;

const Packing& source() {
  // One small dense packing shared by all tests (random insertion + frictionless compression).
  static const Packing p = quick_dense_packing(1500, kR, 11);
  return p;
}

Material soft_coal(double cohesion_Pa) {
  Material m;
  m.young_Pa = 1e8;
  m.stiffness_ratio = 0.46;
  m.density_kg_m3 = 1350;
  m.friction_deg = 30;
  m.normal_cohesion_Pa = cohesion_Pa;
  m.shear_cohesion_Pa = 0.5 * cohesion_Pa;
  m.interaction_ratio = 1.05;
  return m;
}

BedSpec servo_spec(double cohesion_Pa, double rate_1_s, double end_strain) {
  BedSpec s;
  s.material = soft_coal(cohesion_Pa);
  s.feed = {{0.8e-3, 1.0}};
  s.agglomerates = 12;
  s.solid_fraction = 0.15;
  s.loading = BedLoading::shear_servo;
  s.strain_rate_1_s = rate_1_s;
  s.end_strain = end_strain;
  s.confining_stress_Pa = 1e5;  // p/E = 1e-3: small overlaps
  s.servo_max_rate_1_s = 400;   // compaction of the dilute start
  s.samples = 40;
  s.seed = 3;
  return s;
}

struct Run {
  BedResult result;
};

const Run& unbreakable_servo_run() {
  static const Run r = [] {
    BedSimulation bed(servo_spec(1e30, 100, 0.1), source());
    bed.prepare();
    bed.load();
    return Run{bed.result()};
  }();
  return r;
}

}  // namespace

TEST_CASE("bed: the contact stress equals the servo target at steady state", "[bed]") {
  const BedResult& r = unbreakable_servo_run().result;
  REQUIRE(r.confined);
  REQUIRE(r.samples.size() > 10);
  double mean = 0;
  int n = 0;
  for (std::size_t k = r.samples.size() / 2; k < r.samples.size(); ++k, ++n)
    mean += r.samples[k].stress_Pa(1, 1);
  mean /= n;
  // The servo holds the mean over many updates; 5 % covers the fluctuation of a bed of 12
  // agglomerates (a few dozen load-bearing contacts).
  CHECK(-mean == Approx(1e5).epsilon(0.05));
}

TEST_CASE("bed: no breakage when bonds cannot break", "[bed]") {
  const BedResult& r = unbreakable_servo_run().result;
  CHECK(r.bonds_broken_prep == 0);
  CHECK(r.broken_tension + r.broken_shear + r.broken_moment == 0);
  CHECK(r.samples.back().bonds_intact == r.bonds_initial);
  CHECK(r.fragments.size() == r.parents.size());
  for (const auto& c : r.classes) CHECK(c.broken_mass_kg == 0);
}

TEST_CASE("bed: the energy input equals stored + dissipated + released", "[bed]") {
  BedSimulation bed(servo_spec(4e5, 100, 0.1), source());
  bed.prepare();
  bed.load();
  const BedResult r = bed.result();
  const BedSample& a = r.samples.front();
  const BedSample& b = r.samples.back();
  INFO("bonds broken " << r.broken_tension + r.broken_shear);
  const double input = b.work_cell_J - a.work_cell_J;
  const double change = (b.kinetic_J - a.kinetic_J) + (b.elastic_J - a.elastic_J) +
                        (b.dissipated_J - a.dissipated_J) + (b.released_J - a.released_J);
  REQUIRE(input > 0);
  // Leapfrog energy errors are O(dt²) per oscillation and bounded; 1 % of the input covers them.
  CHECK(change == Approx(input).epsilon(0.01));
  // The macroscopic stress power ∫V·σ:L dt is an independent estimate of the same input: it
  // misses the kinetic (Reynolds) stress and is sampled every servo_every steps, so 10 %.
  CHECK(b.work_stress_J == Approx(input).epsilon(0.10));
}

// Hidden ([.]: more than 5 CPU minutes, too slow for CI; not completed once): 10 agglomerates
// of 0.7 mm (237 spheres), σ_c = 0.4 MPa, confined shear under 0.1 MPa to γ = 0.1 at 5 and 15 1/s (a factor
// 3); I = γ̇·D·sqrt(ρ/p) ≈ 5·7e-4·sqrt(1350/1e5) ≈ 4e-4 and 1.2e-3 at the target pressure
// (larger at the bed's lower mean pressure). The same preparation for both (fixed prep rate).
// Tolerance: the broken-bond counts N ≈ 100-200 fluctuate at least like Poisson counts, the
// difference of two by sqrt(N1 + N2) ≈ 10-14 % of N; 25 % is about 2 sigma. Run it with
// `test_dem "[bed-slow]"`; the result measured once is in docs/bed.md.
TEST_CASE("bed: breakage per unit strain does not depend on the strain rate at low I",
          "[.][bed-slow]") {
  auto run = [](double rate) {
    BedSpec s = servo_spec(4e5, rate, 0.1);
    s.feed = {{0.7e-3, 1.0}};
    s.agglomerates = 10;
    s.prep_strain_rate_1_s = 2000;  // the same preparation for both rates
    s.samples = 10;
    BedSimulation bed(s, source());
    bed.prepare();
    bed.load();
    return bed.result();
  };
  const BedResult slow = run(5), fast = run(15);
  auto broken = [](const BedResult& r) {
    return double(r.broken_tension + r.broken_shear + r.broken_moment);
  };
  for (const BedResult* r : {&slow, &fast}) {
    const BedSample& a = r->samples[r->samples.size() / 2];
    const BedSample& b = r->samples.back();
    const double half = double(b.broken_tension + b.broken_shear + b.broken_moment -
                               a.broken_tension - a.broken_shear - a.broken_moment);
    WARN("spheres " << r->spheres << " I " << b.inertial_number << " p "
                    << -b.stress_Pa.trace() / 3 << " broken " << broken(*r) << " second half "
                    << half << " prep broken " << r->bonds_broken_prep << " confined "
                    << r->confined << " S_strain " << r->classes[0].selection_per_strain
                    << " steps " << r->steps);
  }
  CHECK(broken(fast) == Approx(broken(slow)).epsilon(0.25));
}

TEST_CASE("bed: a run interrupted at a checkpoint and resumed is bit-identical", "[bed]") {
  // Truth: the uninterrupted run of the same spec (same thread count). Any state the checkpoint
  // missed (a contact's shear history, the neighbour list as built, a bond's equilibrium
  // distance, the servo's L, a partial stress average...) changes the floating-point trajectory
  // of a breaking bed within a few steps, so bit equality of every sphere, event and sample is
  // a sharp test.
  BedSpec spec = servo_spec(4e5, 100, 0.03);
  spec.samples = 7;
  const BedResult whole = run_bed(spec, source());
  const long total = whole.steps;
  REQUIRE(total > 100);
  // Stop between servo updates and between samples (partial averages in flight).
  const long stop = total / 2 + 3;
  REQUIRE(stop % spec.servo_every != 0);

  const auto dir = std::filesystem::temp_directory_path() / "pulvis_test_bed_resume";
  std::filesystem::remove_all(dir);
  BedOutputs out;
  out.dir = dir.string();
  out.progress = false;
  out.config_hash = "hash-a";
  out.checkpoint_every_s = 0;
  out.stop_after_steps = stop;
  REQUIRE_FALSE(run_bed_resumable(spec, source(), out).has_value());
  REQUIRE(std::filesystem::exists(dir / "checkpoint.h5"));

  SECTION("resumed") {
    out.stop_after_steps = -1;
    const std::optional<BedResult> resumed = run_bed_resumable(spec, source(), out);
    REQUIRE(resumed.has_value());
    const BedResult& r = *resumed;
    CHECK_FALSE(std::filesystem::exists(dir / "checkpoint.h5"));  // removed once complete
    REQUIRE(r.samples.size() == whole.samples.size());
    const long broken_whole = whole.broken_tension + whole.broken_shear + whole.broken_moment;
    INFO("bonds broken while loading " << broken_whole);
    CHECK(broken_whole > 0);  // the comparison covers breakage after the stop
    CHECK(r.broken_tension == whole.broken_tension);
    CHECK(r.broken_shear == whole.broken_shear);
    CHECK(r.broken_moment == whole.broken_moment);
    CHECK(r.steps == whole.steps);
    for (std::size_t k = 0; k < r.samples.size(); ++k) {
      const BedSample &a = r.samples[k], &b = whole.samples[k];
      INFO("sample " << k);
      CHECK(a.time_s == b.time_s);
      CHECK(a.strain == b.strain);
      CHECK(a.stress_Pa == b.stress_Pa);
      CHECK(a.velocity_gradient == b.velocity_gradient);
      CHECK(a.work_cell_J == b.work_cell_J);
      CHECK(a.work_stress_J == b.work_stress_J);
      CHECK(a.kinetic_J == b.kinetic_J);
      CHECK(a.elastic_J == b.elastic_J);
      CHECK(a.dissipated_J == b.dissipated_J);
      CHECK(a.bonds_intact == b.bonds_intact);
      CHECK(a.class_remaining_fraction == b.class_remaining_fraction);
    }
    REQUIRE(r.fragments.size() == whole.fragments.size());
    for (std::size_t f = 0; f < r.fragments.size(); ++f)
      CHECK(r.fragments[f].mass_kg == whole.fragments[f].mass_kg);
  }
  SECTION("a changed config is refused") {
    out.stop_after_steps = -1;
    out.config_hash = "hash-b";
    try {
      run_bed_resumable(spec, source(), out);
      FAIL("no error");
    } catch (const InputError& e) {
      CHECK(e.key() == "config_hash");
      CHECK(std::string(e.what()).find("config changed") != std::string::npos);
    }
  }
  std::filesystem::remove_all(dir);
}

TEST_CASE("bed: a bed with one agglomerate matches the same agglomerate alone", "[bed]") {
  BedSpec s;
  s.material = soft_coal(1e5);
  s.feed = {{0.8e-3, 1.0}};
  s.agglomerates = 1;
  s.solid_fraction = 0.01;
  s.loading = BedLoading::shear;
  s.strain_rate_1_s = 3000;  // v_x differs by ~2.4 m/s across the agglomerate: it tears
  s.damping = 0;             // Cundall damping acts on v - L·x in the bed, on v alone in space
  s.samples = 4;
  BedSimulation bed(s, source());
  bed.prepare();
  const Particles start = bed.sim().particles();
  const Mat3 H = bed.sim().cell().H();
  const double dt = bed.sim().time_step();
  s.end_strain = 600 * s.strain_rate_1_s * dt;
  BedSimulation run(s, source());
  run.prepare();
  run.load();

  // The same spheres in free space, unwrapped around sphere 0 by the minimum image, moving with
  // the mean flow v = L·x (what set_velocity_gradient imposes in the cell).
  Mat3 L = Mat3::Zero();
  L(0, 1) = s.strain_rate_1_s;
  Particles free = start;
  const Mat3 Hi = H.inverse();
  for (std::size_t i = 0; i < free.size(); ++i) {
    Vec3 f = Hi * (start.x[i] - start.x[0]);
    for (int k = 0; k < 3; ++k) f[k] -= std::round(f[k]);
    free.x[i] = start.x[0] + H * f;
    free.v[i] = L * free.x[i];
  }
  Simulation alone(free, s.material, s.bond);
  alone.create_bonds();
  REQUIRE(static_cast<long>(alone.bonds().size()) == run.result().bonds_initial);
  alone.set_time_step(dt);
  alone.run(static_cast<std::size_t>(run.result().steps));

  const auto& ev_bed = run.sim().broken_bond_events();
  const auto& ev_alone = alone.broken_bond_events();
  REQUIRE(ev_alone.size() > 5);  // the comparison covers breakage
  std::set<std::pair<int, int>> a, b;
  for (const auto& e : ev_bed) a.insert({e.i, e.j});
  for (const auto& e : ev_alone) b.insert({e.i, e.j});
  CHECK(a == b);
  // Same physics, different round-off (image shifts): the elastic energies agree closely.
  CHECK(run.sim().energy().elastic_bonds == Approx(alone.energy().elastic_bonds).epsilon(1e-6));
}

TEST_CASE("bed: bad input gives a clear InputError", "[bed]") {
  BedSpec s = servo_spec(1e6, 100, 0.1);
  SECTION("solid fraction above the packing limit") {
    s.solid_fraction = 0.5;  // > 0.64 x ~0.6 inside the agglomerates
    try {
      BedSimulation bed(s, source());
      FAIL("no error");
    } catch (const InputError& e) {
      CHECK(e.key() == "bed.solid_fraction");
      CHECK(std::string(e.what()).find("packing limit") != std::string::npos);
    }
  }
  SECTION("an agglomerate larger than half the cell") {
    s.agglomerates = 1;
    s.solid_fraction = 0.2;
    try {
      BedSimulation bed(s, source());
      FAIL("no error");
    } catch (const InputError& e) {
      CHECK(e.key() == "feed.sizes_mm");
      CHECK(std::string(e.what()).find("half the cell") != std::string::npos);
    }
  }
  SECTION("config: solid fraction above random close packing") {
    const TomlDoc doc = parse_toml(R"(
[material]
young_Pa = 1e8
stiffness_ratio = 0.46
density_kg_m3 = 1350
friction_deg = 30
normal_cohesion_Pa = 1e6
shear_cohesion_Pa = 5e5
alpha_r = 2
alpha_tw = 2
interaction_ratio = 1.05
[feed]
sizes_mm = [0.8]
[bed]
solid_fraction = 0.7
[loading]
mode = "shear"
strain_rate_1_s = 100
end_strain = 0.1
)",
                                   "bad_bed.toml");
    try {
      read_bed_config(doc);
      FAIL("no error");
    } catch (const InputError& e) {
      CHECK(e.file() == "bad_bed.toml");
      CHECK(e.key() == "bed.solid_fraction");
    }
  }
}
