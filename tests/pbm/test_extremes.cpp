// Extreme inputs: selection rates over > 13 decades, 150 and 300 classes, times to 1e6 min,
// tolerances 1e-3..1e-12, a classifier of sharpness 50. Each run must solve, conserve mass, stay
// >= -atol, or throw a RuntimeError naming the cause.
#include <catch2/catch.hpp>
#include <cmath>

#include "common/error.hpp"
#include "pbm/batch_exact.hpp"
#include "pbm/batch_mill.hpp"
#include "pbm/breakage.hpp"
#include "pbm/classifier.hpp"
#include "pbm/selection.hpp"
#include "pbm/vertical_spindle_mill.hpp"

using namespace pulvis::pbm;

namespace {
struct System {
  SizeGrid grid;
  Eigen::VectorXd S;
  Eigen::MatrixXd b;
};
// Top 10 mm, ratio sqrt2: alpha 0.6 over 150 classes (0.3 over 300) spans ~13.4 decades of S.
System wide(std::size_t n) {
  SizeGrid g = SizeGrid::geometric(10e-3, std::sqrt(2.0), n);
  const double alpha = n <= 150 ? 0.6 : 0.3;
  return {g, selection_rates(g, {1.0, alpha, std::nullopt}), breakage_matrix(g, {0.5, 1.0, 5.0})};
}
const std::vector<double> times{0, 1, 60, 3600, 86400, 6e7};  // up to 1e6 min
}  // namespace

TEST_CASE("extremes: 150 classes, S over 13 decades, t to 6e7 s, rtol 1e-3..1e-12",
          "[pbm][extremes]") {
  const System s = wide(150);
  REQUIRE(std::log10(s.S[0] / s.S[148]) > 12);
  Eigen::VectorXd w0 = Eigen::VectorXd::Zero(150);
  w0[0] = 1;
  SolverOptions ex;
  ex.method = SolverOptions::Method::exact;
  const auto we = batch_grind(s.S, s.b, w0, times, ex);
  // Reid here: cond(G) ~ 3e4, so the exact solution is good to ~cond * eps ~ 1e-11.
  REQUIRE(ExactBatch(s.S, s.b).uses_reid());
  for (const auto& w : we) CHECK(std::abs(w.sum() - 1) < 1e-11);
  for (double rtol : {1e-3, 1e-6, 1e-9, 1e-12}) {
    SolverOptions o;
    o.rtol = rtol;
    o.atol = 1e-3 * rtol;
    const auto w = batch_grind(s.S, s.b, w0, times, o);
    for (std::size_t k = 0; k < times.size(); ++k) {
      INFO("rtol " << rtol << ", t = " << times[k] << " s");
      // BDF keeps the linear invariant 1^T w up to its Newton tolerance (a fraction of rtol).
      CHECK(std::abs(w[k].sum() - 1) < 10 * rtol);
      CHECK(w[k].minCoeff() >= -o.atol);
      // Global error of BDF on this dissipative system: observed <= ~3 rtol; 100 rtol margin,
      // floored by the exact solution's own accuracy.
      CHECK((w[k] - we[k]).cwiseAbs().maxCoeff() < std::max(100 * rtol, 1e-10));
    }
  }
}

TEST_CASE("extremes: 300 classes at rtol 1e-12, both methods", "[pbm][extremes]") {
  const System s = wide(300);
  Eigen::VectorXd w0 = Eigen::VectorXd::Zero(300);
  w0[0] = 0.5;
  w0[3] = 0.5;
  SolverOptions o;
  o.rtol = 1e-12;
  o.atol = 1e-15;
  const auto wb = batch_grind(s.S, s.b, w0, times, o);
  SolverOptions ex;
  ex.method = SolverOptions::Method::exact;
  const auto we = batch_grind(s.S, s.b, w0, times, ex);
  for (std::size_t k = 0; k < times.size(); ++k) {
    INFO("t = " << times[k] << " s");
    CHECK(std::abs(wb[k].sum() - 1) < 1e-10);
    CHECK(wb[k].minCoeff() >= -o.atol);
    // cond(G) ~ 5e7 here, so exact uses expm; its scaling-and-squaring loses ~1e-9 at the
    // longest time (||A t|| ~ 1e8): the comparison is bounded by that, not by BDF.
    CHECK(std::abs(we[k].sum() - 1) < 1e-8);
    CHECK((wb[k] - we[k]).cwiseAbs().maxCoeff() < 1e-8);
  }
}

TEST_CASE("extremes: a step budget too small throws a RuntimeError naming CVODE's flag",
          "[pbm][extremes]") {
  const System s = wide(150);
  Eigen::VectorXd w0 = Eigen::VectorXd::Zero(150);
  w0[0] = 1;
  SolverOptions o;
  o.rtol = 1e-12;
  o.atol = 1e-15;
  o.max_steps = 20;
  CHECK_THROWS_WITH(
      batch_grind(s.S, s.b, w0, times, o),
      Catch::Matchers::Contains("CV_TOO_MUCH_WORK") && Catch::Matchers::Contains("batch grinding"));
}

TEST_CASE("extremes: sharpness-50 classifier in a 150-class vertical spindle mill",
          "[pbm][extremes]") {
  System s = wide(150);
  s.S = selection_rates(s.grid, {1.0, 1.0, 3e-3, 2.0});
  Eigen::VectorXd feed = Eigen::VectorXd::Zero(150);
  feed.head(3) << 0.5, 0.3, 0.2;
  const VerticalSpindleMill mill{10.0, 400.0, ResidenceTime::Model::mixers_in_series, 3,
                                 Classifier{Classifier::Model::plitt, 75e-6, 50.0}};
  SolverOptions o;
  o.rtol = 1e-9;
  o.atol = 1e-12;
  const VsmSteady st = solve_vsm_steady(s.S, s.b, s.grid, mill, feed, o);
  CHECK(st.circuit.product.sum() == Approx(10.0).epsilon(1e-9));
  CHECK(st.circuit.product.minCoeff() >= -1e-12);
  // Sharp cut: nothing coarser than 1.5 x_cut reaches the product (c = 1 - e^(-0.693*1.5^50)).
  const Eigen::VectorXd c = grade_efficiency(mill.classifier, s.grid);
  for (Eigen::Index i = 0; i < 150; ++i)
    if (s.grid.mean_m_of(static_cast<std::size_t>(i)) > 1.5 * 75e-6)
      CHECK(st.circuit.product[i] <= 1e-12);
  // Against the ideal cut computed another way: a table classifier stepping from 0 to 1 within
  // 0.1 % of x_cut. The two differ only where the Plitt curve is not yet 0 or 1 at a class's
  // mean size (dev = 9.2e-4 in the class just below the cut); to first order that moves at most
  // dev times the classifier feed Q·(1 + L) between product and rejects (measured 7.9e-4 kg/s
  // against the bound 1.1e-2 kg/s).
  Classifier step{Classifier::Model::table, 75e-6, 1.0};
  step.table_size_m = {75e-6 / 1.001, 75e-6 * 1.001};
  step.table_returned = {0.0, 1.0};
  const VerticalSpindleMill ideal{mill.throughput_kg_s, mill.holdup_kg, mill.zone_model,
                                  mill.n_mixers, step};
  const VsmSteady si = solve_vsm_steady(s.S, s.b, s.grid, ideal, feed, o);
  const double dev = (c - grade_efficiency(step, s.grid)).cwiseAbs().maxCoeff();
  INFO("max |c_plitt - c_step| " << dev << ", circulating load " << st.recirculation_ratio);
  CHECK(dev > 0);
  CHECK(dev < 1e-3);
  CHECK((st.circuit.product - si.circuit.product).cwiseAbs().maxCoeff() <=
        dev * 10.0 * (1 + st.recirculation_ratio));
  const VsmDynamic d = simulate_vsm_startup(s.S, s.b, s.grid, mill, feed, {10.0, 1e5}, o);
  CHECK((d.product_kg_s.back() - st.circuit.product).cwiseAbs().maxCoeff() < 1e-6);
}
