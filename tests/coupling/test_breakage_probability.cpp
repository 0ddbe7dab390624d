// Vogel & Peukert breakage probability: binomial intervals against hand values, and the maximum
// likelihood fit against synthetic outcomes drawn from the model itself (known truth).
#include <catch2/catch.hpp>
#include <cmath>
#include <random>
#include <vector>

#include "coupling/breakage_probability.hpp"

using namespace pulvis::coupling;

TEST_CASE("Wilson intervals equal the hand-computed score intervals") {
  // Hand values from p~ = (k + z^2/2)/(n + z^2), half = z sqrt(n) / (n + z^2) sqrt(p(1-p) +
  // z^2/4n), z = 1.959964: 0/10 -> [0, 0.277533], 10/10 -> [0.722467, 1], 5/10 -> [0.236593,
  // 0.763407] (the 5/10 value is the one tabulated by Newcombe 1998, method 3), 3/20 -> [0.052369,
  // 0.360419].
  auto w = wilson_interval(0, 10);
  CHECK(w.low == 0.0);
  CHECK(w.high == Approx(0.277533).margin(1e-6));
  w = wilson_interval(10, 10);
  CHECK(w.low == Approx(0.722467).margin(1e-6));
  CHECK(w.high == 1.0);
  w = wilson_interval(5, 10);
  CHECK(w.low == Approx(0.236593).margin(1e-6));
  CHECK(w.high == Approx(0.763407).margin(1e-6));
  w = wilson_interval(3, 20);
  CHECK(w.low == Approx(0.052369).margin(1e-6));
  CHECK(w.high == Approx(0.360419).margin(1e-6));
  CHECK_THROWS_AS(wilson_interval(3, 2), std::invalid_argument);
  CHECK_THROWS_AS(wilson_interval(0, 0), std::invalid_argument);
}

TEST_CASE("Clopper-Pearson intervals equal the exact beta-quantile values") {
  // 0/10: upper = 1 - 0.025^(1/10) = 0.308497 (closed form); 5/10: [0.187086, 0.812914]
  // (Newcombe 1998, method 5); 3/20: [0.032071, 0.378927].
  auto c = clopper_pearson_interval(0, 10);
  CHECK(c.low == 0.0);
  CHECK(c.high == Approx(1 - std::pow(0.025, 0.1)).margin(1e-9));
  c = clopper_pearson_interval(10, 10);
  CHECK(c.low == Approx(std::pow(0.025, 0.1)).margin(1e-9));
  CHECK(c.high == 1.0);
  c = clopper_pearson_interval(5, 10);
  CHECK(c.low == Approx(0.187086).margin(1e-6));
  CHECK(c.high == Approx(0.812914).margin(1e-6));
  c = clopper_pearson_interval(3, 20);
  CHECK(c.low == Approx(0.032071).margin(1e-6));
  CHECK(c.high == Approx(0.378927).margin(1e-6));
}

TEST_CASE("P(x, W) follows the Vogel-Peukert formula and its threshold") {
  // f = 5 kg/(J m), C = 0.05 J m/kg, x = 2 mm: W_min = 25 J/kg.
  CHECK(breakage_probability(2e-3, 25.0, 5, 0.05) == 0.0);
  CHECK(breakage_probability(2e-3, 10.0, 5, 0.05) == 0.0);
  CHECK(breakage_probability(2e-3, 60.0, 5, 0.05) == Approx(1 - std::exp(-0.35)).epsilon(1e-14));
  // k impacts multiply the exponent.
  CHECK(breakage_probability(2e-3, 60.0, 5, 0.05, 3) == Approx(1 - std::exp(-1.05)).epsilon(1e-14));
}

namespace {
// N trials per cell drawn from the model with (f, C): sizes 1, 2, 4 mm and energies 15 .. 320 J/kg
// straddle the thresholds W_min = 50, 25, 12.5 J/kg, so both parameters are identified.
std::vector<ProbabilityCell> synthetic_cells(int n_per_cell, std::uint64_t seed, double f,
                                             double C) {
  std::mt19937_64 rng(seed);
  std::vector<ProbabilityCell> cells;
  for (double x : {1e-3, 2e-3, 4e-3})
    for (double W : {15.0, 30.0, 60.0, 120.0, 240.0, 320.0}) {
      std::bernoulli_distribution draw(breakage_probability(x, W, f, C));
      ProbabilityCell c{x, W, 1.0, n_per_cell, 0};
      for (int k = 0; k < n_per_cell; ++k) c.broken += draw(rng) ? 1 : 0;
      cells.push_back(c);
    }
  return cells;
}
}  // namespace

TEST_CASE("The maximum-likelihood fit recovers f_Mat and x W_m,min; SE shrinks as 1/sqrt(N)") {
  const double f = 5.0, C = 0.05;
  // Eight independent campaigns at N = 40 and at N = 160 trials per cell (18 cells).
  double se_f[2] = {0, 0}, se_C[2] = {0, 0};
  for (int size = 0; size < 2; ++size)
    for (std::uint64_t seed = 1; seed <= 8; ++seed) {
      const int n = size == 0 ? 40 : 160;
      const auto fit = fit_breakage_probability(synthetic_cells(n, 100 * n + seed, f, C));
      INFO("N = " << n << ", seed " << seed << ": f = " << fit.f_mat_kg_per_J_m << " +- "
                  << fit.f_mat_se << ", C = " << fit.x_w_min_J_m_per_kg << " +- "
                  << fit.x_w_min_se);
      // Asymptotic normality of the MLE: the truth lies within 3 SE (99.7 % each; 16 fits).
      CHECK(std::abs(fit.f_mat_kg_per_J_m - f) < 3 * fit.f_mat_se);
      CHECK(std::abs(fit.x_w_min_J_m_per_kg - C) < 3 * fit.x_w_min_se);
      CHECK_FALSE(fit.x_w_min_at_bound);
      // A smooth optimum: finite, positive SEs, so the flag says they are available.
      CHECK(std::isfinite(fit.f_mat_se));
      CHECK(fit.x_w_min_se > 0);
      CHECK(fit.standard_errors_available);
      CHECK_FALSE(fit.separated);
      CHECK(standard_errors_note(fit).empty());
      CHECK(fit.trials == static_cast<std::size_t>(18 * n));
      // The profile interval contains the estimate. With 160 trials per cell the likelihood is
      // nearly quadratic and the interval spans about +-1.96 SE; with 40 it is not (C is bounded
      // by C_max = 0.06 J m/kg, the smallest x W with a break, two SE above the estimate).
      CHECK(fit.f_mat_ci_low < fit.f_mat_kg_per_J_m);
      CHECK(fit.f_mat_ci_high > fit.f_mat_kg_per_J_m);
      CHECK(fit.x_w_min_ci_low < fit.x_w_min_J_m_per_kg);
      CHECK(fit.x_w_min_ci_high > fit.x_w_min_J_m_per_kg);
      if (n == 160) {
        const double width_f = fit.f_mat_ci_high - fit.f_mat_ci_low;
        CHECK(width_f / (2 * 1.96 * fit.f_mat_se) == Approx(1).margin(0.2));
        const double width_C = fit.x_w_min_ci_high - fit.x_w_min_ci_low;
        CHECK(width_C / (2 * 1.96 * fit.x_w_min_se) == Approx(1).margin(0.2));
      }
      se_f[size] += fit.f_mat_se / 8;
      se_C[size] += fit.x_w_min_se / 8;
    }
  // Four times the trials: the Fisher information grows 4x, the SE halves. Each SE is evaluated
  // at its own estimate, which scatters (most for C, whose information comes from the few cells
  // near the threshold); the mean of eight is within ~15 % of the limit, allow 20 %.
  INFO("mean SE f: " << se_f[0] << " -> " << se_f[1] << ", C: " << se_C[0] << " -> " << se_C[1]);
  CHECK(se_f[0] / se_f[1] == Approx(2).epsilon(0.2));
  CHECK(se_C[0] / se_C[1] == Approx(2).epsilon(0.2));
}

TEST_CASE("The analytic information matrix agrees with finite differences of -ln L") {
  const auto cells = synthetic_cells(60, 5, 5.0, 0.05);
  const auto fit = fit_breakage_probability(cells);
  const double f = fit.f_mat_kg_per_J_m, C = fit.x_w_min_J_m_per_kg;
  // Central second differences with steps 1e-4 of each parameter: truncation error O(h^2) ~ 1e-8
  // relative, rounding ~ eps L / h^2 ~ 1e-6 relative; compare at 1e-3.
  const double hf = 1e-4 * f, hc = 1e-4 * C;
  auto L = [&](double a, double b) { return breakage_neg_log_likelihood(cells, a, b); };
  const double Hff = (L(f + hf, C) - 2 * L(f, C) + L(f - hf, C)) / (hf * hf);
  const double Hcc = (L(f, C + hc) - 2 * L(f, C) + L(f, C - hc)) / (hc * hc);
  const double Hfc =
      (L(f + hf, C + hc) - L(f + hf, C - hc) - L(f - hf, C + hc) + L(f - hf, C - hc)) /
      (4 * hf * hc);
  const double det = Hff * Hcc - Hfc * Hfc;
  CHECK(std::sqrt(Hcc / det) == Approx(fit.f_mat_se).epsilon(1e-3));
  CHECK(std::sqrt(Hff / det) == Approx(fit.x_w_min_se).epsilon(1e-3));
  // At the optimum the gradient vanishes: -ln L rises on both sides along each axis.
  CHECK(L(f * (1 + 1e-3), C) > L(f, C));
  CHECK(L(f * (1 - 1e-3), C) > L(f, C));
  CHECK(L(f, C * (1 + 1e-3)) > L(f, C));
  CHECK(L(f, C * (1 - 1e-3)) > L(f, C));
}

TEST_CASE("Data that cannot identify the fit are refused") {
  std::vector<ProbabilityCell> none{{1e-3, 100, 1, 10, 0}, {2e-3, 100, 1, 10, 0}};
  CHECK_THROWS_AS(fit_breakage_probability(none), std::invalid_argument);
  std::vector<ProbabilityCell> all{{1e-3, 100, 1, 10, 10}, {2e-3, 100, 1, 10, 10}};
  CHECK_THROWS_AS(fit_breakage_probability(all), std::invalid_argument);
}

TEST_CASE("An optimum on a kink of -ln L (threshold at an unbroken cell) still gives intervals") {
  // A fast fidelity-study campaign (2 repeats, 1.2 mm): 0/2 broke at 3 J/kg, 1/2 at 5.48 and 10,
  // 2/2 at 20 and 100. -ln L falls as C rises to x * 3 J/kg (the 3 J/kg cell's P -> 0) and is
  // smooth only on either side: the maximum sits on that kink, the Hessian of the smooth part is
  // not positive definite there, and only the profile intervals are meaningful.
  const double x = 1e-3 * 1.2;  // as the campaign reads sizes_mm = [1.2]
  const std::vector<ProbabilityCell> cells{{x, 3, 1, 2, 0},
                                           {x, 3 * std::sqrt(10.0 / 3), 1, 2, 1},
                                           {x, 10, 1, 2, 1},
                                           {x, 20, 1, 2, 2},
                                           {x, 100, 1, 2, 2}};
  const auto fit = fit_breakage_probability(cells);
  // With these exact values nmsimplex2 ends just below the kink, where the 3 J/kg cell's slope
  // enters H_fC and the matrix is indefinite (the case the fidelity study met); just above it
  // the Hessian exists. Either way the fit must return, and the intervals below must hold.
  if (fit.information_singular)
    CHECK(std::isnan(fit.f_mat_se));
  else
    CHECK(fit.f_mat_se > 0);
  // The flag follows the SEs themselves: available iff both are finite. (With the values above
  // they come out NaN; kernels.h5 and the campaign's warning rely on the flag.)
  const bool finite = std::isfinite(fit.f_mat_se) && std::isfinite(fit.x_w_min_se);
  CHECK(fit.standard_errors_available == finite);
  CHECK(standard_errors_note(fit).empty() == finite);
  if (!finite) CHECK_THAT(standard_errors_note(fit), Catch::Contains("profile-likelihood"));
  // Two cells with some broken and some not, at different x W: not separated, so the reason is
  // the kink's own, and f_Mat is bounded (checked with the intervals below).
  CHECK_FALSE(fit.separated);
  CHECK_FALSE(outcomes_separation(cells).separated);
  if (!finite) CHECK_THAT(standard_errors_note(fit), Catch::Contains("kink of -ln L"));
  if (!finite) CHECK_THAT(standard_errors_note(fit), !Catch::Contains("unbounded"));
  // Independent truth: brute force over a grid of (ln f, C). The fit is at least as good as
  // the best grid point (up to the grid's last digits) and lies near it.
  double best = 1e300, best_f = 0, best_C = 0;
  for (int i = 0; i <= 400; ++i)
    for (int j = 0; j <= 400; ++j) {
      const double f = std::exp(std::log(10.0) + i * std::log(1e4 / 10) / 400);
      const double C = x * 5.477 * j / 400;
      const double v = breakage_neg_log_likelihood(cells, f, C);
      if (v < best) best = v, best_f = f, best_C = C;
    }
  INFO("grid: f = " << best_f << ", C = " << best_C << ", -ln L = " << best
                    << "; fit: f = " << fit.f_mat_kg_per_J_m << ", C = " << fit.x_w_min_J_m_per_kg
                    << ", -ln L = " << fit.neg_log_likelihood);
  CHECK(fit.neg_log_likelihood <= best + 1e-6);
  // The kink: C = x * 3 J/kg (grid steps 1.6e-5 in C, 1.7 % in f).
  CHECK(fit.x_w_min_J_m_per_kg == Approx(x * 3).epsilon(0.01));
  CHECK(fit.f_mat_kg_per_J_m == Approx(best_f).epsilon(0.05));
  // Finite profile intervals around the estimate; at their ends the profiled -ln L (minimised
  // over C by brute force, 4000 points) has risen by chi2_1(0.95)/2 = 1.92.
  REQUIRE(fit.f_mat_ci_low < fit.f_mat_kg_per_J_m);
  REQUIRE(fit.f_mat_ci_high > fit.f_mat_kg_per_J_m);
  CHECK(std::isfinite(fit.f_mat_ci_high));
  auto profile = [&](double f) {
    double m = 1e300;
    for (int j = 0; j < 4000; ++j)
      m = std::min(m, breakage_neg_log_likelihood(cells, f, x * 5.477 * j / 4000));
    return m - fit.neg_log_likelihood;
  };
  CHECK(profile(fit.f_mat_ci_low) == Approx(1.92).margin(0.02));
  CHECK(profile(fit.f_mat_ci_high) == Approx(1.92).margin(0.02));
  CHECK(fit.x_w_min_ci_low < fit.x_w_min_J_m_per_kg);
  CHECK(fit.x_w_min_ci_high > fit.x_w_min_J_m_per_kg);
}


namespace {
// min over C in [0, c_max) of -ln L at f, by brute force on 20000 points: the profile of f.
double brute_profile_f(const std::vector<ProbabilityCell>& cells, double f, double c_max) {
  double m = 1e300;
  for (int j = 0; j < 20000; ++j)
    m = std::min(m, breakage_neg_log_likelihood(cells, f, c_max * j / 20000));
  return m;
}
}  // namespace

TEST_CASE("Separated outcomes: f_Mat unbounded above, no SEs, the reason says which energies") {
  const double x = 1e-3;  // x W = 0.01, 0.03, 0.1, 0.3 J m/kg
  SECTION("no cell with some broken and some not") {
    const std::vector<ProbabilityCell> cells{
        {x, 10, 1, 4, 0}, {x, 30, 1, 4, 0}, {x, 100, 1, 4, 4}, {x, 300, 1, 4, 4}};
    // The data pattern: whole up to x W = 0.03, broken from 0.1.
    const auto sep = outcomes_separation(cells);
    CHECK(sep.separated);
    CHECK(sep.unbroken_x_w == Approx(0.03).epsilon(1e-12));
    CHECK(sep.broken_x_w == Approx(0.1).epsilon(1e-12));
    // Independent truth that f is unbounded: with C between the two, -ln L = -4 ln(1 - e^-z) at
    // each broken cell, z = f (x W - C) -> infinity, tends to 0 and is > 0 at any finite f; so
    // no finite f is optimal.
    const double C = 0.065;
    CHECK(breakage_neg_log_likelihood(cells, 1e1, C) > breakage_neg_log_likelihood(cells, 1e2, C));
    CHECK(breakage_neg_log_likelihood(cells, 1e4, C) < 1e-100);
    const auto fit = fit_breakage_probability(cells);  // it still returns
    CHECK(fit.separated);
    CHECK_FALSE(fit.standard_errors_available);
    // No finite optimum, so no Hessian there to invert: the SEs and the correlation are NaN
    // (the optimizer's stopping point on the falling slope would give finite, arbitrary ones).
    CHECK(std::isnan(fit.f_mat_se));
    CHECK(std::isnan(fit.x_w_min_se));
    CHECK(std::isnan(fit.correlation));
    CHECK(fit.separation_unbroken_x_w == Approx(0.03).epsilon(1e-12));
    CHECK(fit.separation_broken_x_w == Approx(0.1).epsilon(1e-12));
    CHECK(std::isinf(fit.f_mat_ci_high));
    // The lower end is where the profile has risen by 1.92 above the infimum 0 (brute force over
    // C, steps of 5e-6 J m/kg: the profile's value is good to far better than the margin).
    REQUIRE(fit.f_mat_ci_low > 0);
    CHECK(brute_profile_f(cells, fit.f_mat_ci_low, 0.1) == Approx(1.92).margin(0.02));
    const std::string note = standard_errors_note(fit);
    CHECK_THAT(note, Catch::Contains("f_Mat is unbounded above"));
    CHECK_THAT(note, Catch::Contains("no cell has some broken and some not"));
    CHECK_THAT(note, Catch::Contains("add energies with x*W_m between 0.03 and 0.1 J m/kg"));
  }
  SECTION("the only mixed cell sits at the step") {
    // 2 of 4 broke at x W = 0.03, none below, all above: a step at 0.03 with P = 1/2 there
    // (C = 0.03 - ln 2 / f, f -> infinity) reaches the binomial optimum of that cell alone,
    // 4 ln 2, which no finite f attains (the broken cells above then have P < 1).
    const std::vector<ProbabilityCell> cells{
        {x, 10, 1, 4, 0}, {x, 30, 1, 4, 2}, {x, 100, 1, 4, 4}, {x, 300, 1, 4, 4}};
    CHECK(outcomes_separation(cells).separated);
    const double inf_nll = 4 * std::log(2.0);
    auto along = [&](double f) {
      return breakage_neg_log_likelihood(cells, f, 0.03 - std::log(2.0) / f);
    };
    CHECK(along(1e2) > along(1e3));
    CHECK(along(1e5) == Approx(inf_nll).epsilon(1e-12));
    const auto fit = fit_breakage_probability(cells);
    CHECK(fit.separated);
    CHECK_FALSE(fit.standard_errors_available);
    CHECK(fit.neg_log_likelihood >= inf_nll - 1e-12);
    CHECK(std::isnan(fit.f_mat_se));
    CHECK(std::isnan(fit.x_w_min_se));
    CHECK(std::isnan(fit.correlation));
    CHECK(std::isinf(fit.f_mat_ci_high));
    CHECK(brute_profile_f(cells, fit.f_mat_ci_low, 0.03) - inf_nll == Approx(1.92).margin(0.02));
    CHECK_THAT(standard_errors_note(fit),
               Catch::Contains("the only cells with some broken and some not sit at x*W_m = 0.03"));
    CHECK_THAT(standard_errors_note(fit), Catch::Contains("just below and just above 0.03"));
  }
  SECTION("one mixed cell above a cell that all broke: not separated, SEs available") {
    // 4/4 at x W = 0.03, 3/4 at 0.1, 4/4 at 0.3: unbroken at 0.1 > broken at 0.03, no step
    // fits, and the mixed cell bounds f (its unbroken impacts cost f (x W - C) each).
    const std::vector<ProbabilityCell> cells{{x, 30, 1, 4, 4}, {x, 100, 1, 4, 3}, {x, 300, 1, 4, 4}};
    const auto sep = outcomes_separation(cells);
    CHECK_FALSE(sep.separated);
    CHECK(sep.unbroken_x_w == Approx(0.1).epsilon(1e-12));
    CHECK(sep.broken_x_w == Approx(0.03).epsilon(1e-12));
    const auto fit = fit_breakage_probability(cells);
    CHECK_FALSE(fit.separated);
    CHECK(fit.standard_errors_available);
    CHECK(standard_errors_note(fit).empty());
    CHECK(std::isfinite(fit.f_mat_se));
    REQUIRE(std::isfinite(fit.f_mat_ci_high));
    // Bounded: the profile rises by 1.92 at both ends of the f interval (brute force over C).
    CHECK(brute_profile_f(cells, fit.f_mat_ci_high, 0.03) - fit.neg_log_likelihood ==
          Approx(1.92).margin(0.02));
    CHECK(brute_profile_f(cells, fit.f_mat_ci_low, 0.03) - fit.neg_log_likelihood ==
          Approx(1.92).margin(0.02));
  }
}
