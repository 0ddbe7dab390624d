// Mill fidelity presets (pbm/fidelity.hpp): the preset fills [grid] refine and [solver] rtol/atol
// where the config is silent, explicit keys win, a refined grid keeps the config's top and sink
// sizes, and the size-discretisation error falls as the grid is refined. Truths: hand-computed
// grid sizes, and a batch mill whose exact solution does not depend on the grid (see below).
#include <catch2/catch.hpp>
#include <cmath>
#include <string>

#include "common/error.hpp"
#include "pbm/fidelity.hpp"
#include "pbm/mill_config.hpp"
#include "pbm/mill_run.hpp"
#include "pbm/psd.hpp"

using namespace pulvis;
using namespace pulvis::pbm;

namespace {
const std::string kBase = R"(
[grid]
top_size_um = 1000
ratio = 2
classes = 12
%GRID%
[feed]
mono_class = 3
[selection]
model = "austin"
a_per_min = 0.5
alpha = 1
[breakage]
model = "austin"
phi = 0.5
gamma = 1.0
beta = 4
[mill]
type = "batch"
times_min = [0, 2]
%SOLVER%
)";

MillConfig parse(const std::string& grid, const std::string& solver, const std::string& preset) {
  std::string t = kBase;
  t.replace(t.find("%GRID%"), 6, grid);
  t.replace(t.find("%SOLVER%"), 8, solver);
  MillConfigOptions o;
  o.fidelity = preset;
  return parse_mill_config(t, "mill.toml", o);
}
}  // namespace

TEST_CASE("mill fidelity: the preset refines the grid and sets the tolerances", "[fidelity]") {
  const MillConfig c = parse("", "", "balanced");
  const MillFidelity& p = mill_fidelity("balanced", "test", "fidelity");
  REQUIRE(p.refine == 2);
  CHECK(c.refine == 2);
  // (12 - 1) x 2 + 1 = 23 classes of ratio sqrt(2): top 1000 um, sink upper size 1000/2^11 um.
  REQUIRE(c.grid.size() == 23);
  CHECK(c.grid.upper_m_of(0) == Approx(1000e-6));
  CHECK(c.grid.upper_m_of(22) == Approx(1000e-6 / 2048));
  CHECK(c.grid.upper_m_of(1) == Approx(1000e-6 / std::sqrt(2.0)));
  CHECK(c.solver.rtol == p.rtol);
  CHECK(c.solver.atol == p.atol);
  // mono_class 3 is the config's 250-500 um class; refined, its top sub-class (upper 250 um).
  CHECK(c.feed[4] == Approx(1.0));
  CHECK(c.grid.upper_m_of(4) == Approx(250e-6));
  CHECK(c.fidelity == "balanced");
  CHECK(c.fidelity_note.find("(preset)") != std::string::npos);
}

TEST_CASE("mill fidelity: explicit config keys win over the preset", "[fidelity]") {
  const MillConfig c = parse("refine = 1", "[solver]\nrtol = 1e-7", "accurate");
  CHECK(c.grid.size() == 12);
  CHECK(c.solver.rtol == 1e-7);
  CHECK(c.solver.atol == mill_fidelity("accurate", "t", "k").atol);  // not given: the preset's
  const MillConfig none = parse("", "", "");
  CHECK(none.grid.size() == 12);
  CHECK(none.solver.rtol == SolverOptions{}.rtol);
  CHECK(none.fidelity.empty());
  CHECK_THROWS_AS(parse("", "", "quick"), InputError);
  CHECK_THROWS_AS(parse("refine = 0", "", ""), InputError);
}

TEST_CASE("mill fidelity: fast is the coarsest and loosest, accurate the finest and tightest",
          "[fidelity]") {
  const auto& ps = mill_fidelity_presets();
  REQUIRE(ps.size() == 3);
  for (std::size_t k = 1; k < ps.size(); ++k) {
    CHECK(ps[k].refine > ps[k - 1].refine);
    CHECK(ps[k].rtol < ps[k - 1].rtol);
    CHECK(ps[k].atol < ps[k - 1].atol);
  }
}

TEST_CASE("mill fidelity: the % passing at a fixed size converges as the grid is refined",
          "[fidelity]") {
  // The refined grids nest (every size of the coarse grid is one of the fine grid), so the
  // passing fraction at 125 um is read at a class boundary on all of them. With the size laws the
  // kernels are a discretisation of one continuous model, whose error falls at first order in
  // ln(ratio) (README, Ziff-McGrady): the change from refine 2 to 4 must be smaller than from
  // 1 to 2 (for first order, about half).
  double p[3];
  int k = 0;
  for (const char* preset : {"fast", "balanced", "accurate"}) {
    const MillConfig c = parse("", "", preset);
    const MillResult r = run_mill(c, *c.kernels);
    p[k++] = passing_at(cumulative_from_fractions(c.grid, r.outputs.back().mass_fraction), 125e-6);
  }
  const double d1 = std::abs(p[1] - p[0]), d2 = std::abs(p[2] - p[1]);
  INFO("passing at 125 um: " << p[0] << ", " << p[1] << ", " << p[2]);
  CHECK(d1 > 1e-4);  // the grid matters at all
  CHECK(d2 < 0.75 * d1);
}
