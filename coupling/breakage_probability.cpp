#include "coupling/breakage_probability.hpp"

#include <gsl/gsl_cdf.h>
#include <gsl/gsl_errno.h>
#include <gsl/gsl_multimin.h>

#include <algorithm>
#include <cmath>
#include <limits>
#include <stdexcept>
#include <string>

#include "common/error.hpp"
#include "common/toml_util.hpp"

namespace pulvis::coupling {

namespace {

constexpr double kInf = std::numeric_limits<double>::infinity();
// Half of the 95 % quantile of chi-square with one degree of freedom (3.841459): the profile
// likelihood interval is where -ln L rises by this much (Wilks).
constexpr double kProfileRise = 0.5 * 3.841458820694124;

void gsl_quiet() {
  static const bool once = [] {
    gsl_set_error_handler_off();
    return true;
  }();
  (void)once;
}

bool same(double a, double b) {
  return std::abs(a - b) <= 1e-9 * std::max(std::abs(a), std::abs(b));
}

// Per-cell pieces, with z = f k (x W - C) the exponent of P = 1 - e^-z and
// L(z) = -b ln(1 - e^-z) + (n - b) z the cell's negative log-likelihood.
struct CellTerms {
  double L, dL, d2L;
};
CellTerms cell_terms(double z, int n, int b) {
  if (z <= 0) return {b > 0 ? kInf : 0.0, 0.0, 0.0};
  const double one_minus_e = -std::expm1(-z);  // 1 - e^-z, accurate for small z
  const double L = -b * std::log(one_minus_e) + (n - b) * z;
  const double dL = -b * std::exp(-z) / one_minus_e + (n - b);
  const double d2L = b * std::exp(-z) / (one_minus_e * one_minus_e);
  return {L, dL, d2L};
}

double c_max_of(const std::vector<ProbabilityCell>& cells) {
  double c_max = kInf;
  for (const auto& c : cells)
    if (c.broken > 0) c_max = std::min(c_max, c.size_m * c.W_J_per_kg);
  return c_max;
}

struct Transform {
  double c_max;
  double f(double t0) const { return std::exp(t0); }
  double C(double t1) const { return c_max / (1 + std::exp(-t1)); }
  double t1_of(double C) const { return -std::log(c_max / C - 1); }
};

struct NllData {
  const std::vector<ProbabilityCell>* cells;
  Transform tr;
};

double nll_transformed(const gsl_vector* v, void* params) {
  const auto* d = static_cast<const NllData*>(params);
  const double value = breakage_neg_log_likelihood(*d->cells, d->tr.f(gsl_vector_get(v, 0)),
                                                   d->tr.C(gsl_vector_get(v, 1)));
  return std::isfinite(value) ? value : GSL_POSINF;
}

// Golden-section search of a unimodal function on [a, b] (the profiled problems are convex in
// the inner parameter, see fit_breakage_probability): robust also when the minimum is at an end.
template <class F>
double golden_min(F&& fn, double a, double b, double rel_tol = 1e-12) {
  const double g = 0.5 * (std::sqrt(5.0) - 1);
  double c = b - g * (b - a), d = a + g * (b - a);
  double fc = fn(c), fd = fn(d);
  for (int it = 0; it < 300 && (b - a) > rel_tol * (std::abs(a) + std::abs(b)) + 1e-300; ++it) {
    if (fc < fd) {
      b = d, d = c, fd = fc;
      c = b - g * (b - a), fc = fn(c);
    } else {
      a = c, c = d, fc = fd;
      d = a + g * (b - a), fd = fn(d);
    }
  }
  return fc < fd ? c : d;
}

// Bisection for the point in [lo, hi] where RISE (continuous, increasing away from the optimum
// towards the end given by `toward_hi`) crosses zero: 200 halvings reach double precision.
template <class F>
double bisect(F&& rise, double lo, double hi) {
  for (int it = 0; it < 200; ++it) {
    const double mid = 0.5 * (lo + hi);
    if (mid == lo || mid == hi) break;
    (rise(mid) > 0 ? hi : lo) = mid;
  }
  return 0.5 * (lo + hi);
}

}  // namespace

double breakage_probability(double size_m, double W_J_per_kg, double f_mat, double x_w_min,
                            double impacts) {
  const double z = f_mat * impacts * (size_m * W_J_per_kg - x_w_min);  // f x k (W - C/x)
  return z > 0 ? -std::expm1(-z) : 0.0;
}

std::vector<ProbabilityCell> probability_cells(const std::vector<ImpactOutcome>& outcomes) {
  std::vector<ProbabilityCell> cells;
  for (const auto& o : outcomes) {
    auto it = std::find_if(cells.begin(), cells.end(), [&](const ProbabilityCell& c) {
      return same(c.size_m, o.size_m) && same(c.W_J_per_kg, o.W_m_J_per_kg);
    });
    if (it == cells.end()) {
      cells.push_back({o.size_m, o.W_m_J_per_kg, 1.0, 0, 0});
      it = cells.end() - 1;
    }
    it->n += 1;
    it->broken += o.broken ? 1 : 0;
  }
  std::sort(cells.begin(), cells.end(), [](const ProbabilityCell& a, const ProbabilityCell& b) {
    return a.size_m != b.size_m ? a.size_m < b.size_m : a.W_J_per_kg < b.W_J_per_kg;
  });
  return cells;
}

BinomialInterval wilson_interval(int broken, int n, double confidence) {
  if (n < 1 || broken < 0 || broken > n || !(confidence > 0 && confidence < 1))
    throw std::invalid_argument("wilson_interval: need 0 <= broken <= n, n >= 1, 0 < conf < 1");
  gsl_quiet();
  const double z = gsl_cdf_ugaussian_Pinv(1 - 0.5 * (1 - confidence));
  const double p = static_cast<double>(broken) / n, z2n = z * z / n;
  const double centre = (p + 0.5 * z2n) / (1 + z2n);
  const double half = z / (1 + z2n) * std::sqrt(p * (1 - p) / n + 0.25 * z2n / n);
  // Exact ends for 0/n and n/n (the formula gives them up to rounding).
  return {broken == 0 ? 0.0 : std::max(0.0, centre - half),
          broken == n ? 1.0 : std::min(1.0, centre + half)};
}

BinomialInterval clopper_pearson_interval(int broken, int n, double confidence) {
  if (n < 1 || broken < 0 || broken > n || !(confidence > 0 && confidence < 1))
    throw std::invalid_argument(
        "clopper_pearson_interval: need 0 <= broken <= n, n >= 1, 0 < conf < 1");
  gsl_quiet();
  const double a = 0.5 * (1 - confidence);
  const double lo = broken == 0 ? 0.0 : gsl_cdf_beta_Pinv(a, broken, n - broken + 1);
  const double hi = broken == n ? 1.0 : gsl_cdf_beta_Qinv(a, broken + 1, n - broken);
  if (!std::isfinite(lo) || !std::isfinite(hi))
    throw RuntimeError("clopper_pearson_interval: GSL beta quantile failed");
  return {lo, hi};
}

double breakage_neg_log_likelihood(const std::vector<ProbabilityCell>& cells, double f_mat,
                                   double x_w_min) {
  double sum = 0;
  for (const auto& c : cells) {
    const double z = f_mat * c.impacts * (c.size_m * c.W_J_per_kg - x_w_min);
    sum += cell_terms(z, c.n, c.broken).L;
  }
  return sum;
}

OutcomeSeparation outcomes_separation(const std::vector<ProbabilityCell>& cells) {
  constexpr double kNaN = std::numeric_limits<double>::quiet_NaN();
  double unbroken = -kInf, broken = kInf;
  for (const auto& c : cells) {
    const double xw = c.size_m * c.W_J_per_kg;
    if (c.n - c.broken > 0) unbroken = std::max(unbroken, xw);
    if (c.broken > 0) broken = std::min(broken, xw);
  }
  if (!std::isfinite(unbroken) || !std::isfinite(broken)) return {false, kNaN, kNaN};
  return {unbroken < broken || same(unbroken, broken), unbroken, broken};
}

std::string standard_errors_note(const ProbabilityFit& fit) {
  if (fit.standard_errors_available) return "";
  if (fit.separated) {
    const std::string lo = format_number(fit.separation_unbroken_x_w),
                      hi = format_number(fit.separation_broken_x_w);
    const bool at_one = same(fit.separation_unbroken_x_w, fit.separation_broken_x_w);
    const std::string pattern =
        at_one ? "the only cells with some broken and some not sit at x*W_m = " + lo +
                     " J m/kg; every impact below it stayed whole and every one above it broke"
               : "no cell has some broken and some not: every impact up to x*W_m = " + lo +
                     " J m/kg stayed whole and every one from " + hi + " J m/kg broke";
    const std::string todo = at_one ? "just below and just above " + lo
                                    : "between " + lo + " and " + hi;
    return "no standard errors for f_Mat and x*W_m,min: f_Mat is unbounded above (its 95% "
           "interval reaches infinity) because the energies do not resolve the breakage "
           "transition (" + pattern + "); add energies with x*W_m " + todo + " J m/kg";
  }
  const std::string why =
      fit.information_singular
          ? "the best threshold x*W_m,min = " + format_number(fit.x_w_min_J_m_per_kg) +
                " J m/kg sits on the x*W_m of a cell with no break (a kink of -ln L), where the "
                "observed information is not positive definite"
          : "they are not finite";
  return "no standard errors for f_Mat and x*W_m,min: " + why +
         "; use the 95% profile-likelihood intervals (more energies near the threshold help)";
}

ProbabilityFit fit_breakage_probability(const std::vector<ProbabilityCell>& cells) {
  gsl_quiet();
  std::size_t trials = 0, broken = 0;
  for (const auto& c : cells) {
    if (!(c.size_m > 0) || !(c.W_J_per_kg >= 0) || !(c.impacts > 0) || c.n < 0 || c.broken < 0 ||
        c.broken > c.n)
      throw std::invalid_argument("fit_breakage_probability: invalid cell");
    trials += c.n;
    broken += c.broken;
  }
  if (broken == 0)
    throw std::invalid_argument("fit_breakage_probability: no impact broke; P cannot be fitted");
  if (broken == trials)
    throw std::invalid_argument(
        "fit_breakage_probability: every impact broke; add lower energies to see the threshold");
  const Transform tr{c_max_of(cells)};
  NllData data{&cells, tr};

  // Several starts (C at 10 %, 50 %, 90 % of C_max), f from the mean of -ln(1 - p) / u over the
  // cells with an interior broken fraction; keep the best optimum.
  gsl_multimin_function fn{&nll_transformed, 2, &data};
  const gsl_multimin_fminimizer_type* type = gsl_multimin_fminimizer_nmsimplex2;
  double best = kInf, best_f = 0, best_C = 0;
  for (double c_frac : {0.1, 0.5, 0.9}) {
    const double C0 = c_frac * tr.c_max;
    double f_sum = 0;
    int f_cnt = 0;
    for (const auto& c : cells) {
      const double u = c.impacts * (c.size_m * c.W_J_per_kg - C0);
      if (u <= 0 || c.n == 0) continue;
      const double p = std::clamp((c.broken + 0.5) / (c.n + 1.0), 1e-3, 1 - 1e-3);
      f_sum += -std::log1p(-p) / u;
      ++f_cnt;
    }
    const double f0 = f_cnt > 0 ? f_sum / f_cnt : 1.0 / tr.c_max;
    gsl_vector* x = gsl_vector_alloc(2);
    gsl_vector* step = gsl_vector_alloc(2);
    gsl_multimin_fminimizer* s = gsl_multimin_fminimizer_alloc(type, 2);
    if (!x || !step || !s) throw RuntimeError("fit_breakage_probability: GSL allocation failed");
    gsl_vector_set(x, 0, std::log(f0));
    gsl_vector_set(x, 1, tr.t1_of(C0));
    gsl_vector_set_all(step, 0.5);
    int status = gsl_multimin_fminimizer_set(s, &fn, x, step);
    int iter = 0;
    while (status == GSL_SUCCESS && iter < 5000) {
      ++iter;
      status = gsl_multimin_fminimizer_iterate(s);
      if (status != GSL_SUCCESS) break;
      status = gsl_multimin_test_size(gsl_multimin_fminimizer_size(s), 1e-10);
      if (status == GSL_SUCCESS) break;  // converged
      if (status == GSL_CONTINUE) status = GSL_SUCCESS;
    }
    const double value = s->fval;
    const double t0 = gsl_vector_get(s->x, 0), t1 = gsl_vector_get(s->x, 1);
    gsl_multimin_fminimizer_free(s);
    gsl_vector_free(step);
    gsl_vector_free(x);
    if (status != GSL_SUCCESS && status != GSL_ENOPROG)
      throw RuntimeError(std::string("fit_breakage_probability: nmsimplex2 failed: ") +
                         gsl_strerror(status));
    if (std::isfinite(value) && value < best) best = value, best_f = tr.f(t0), best_C = tr.C(t1);
  }
  if (!std::isfinite(best) || !(best_f > 0) || !std::isfinite(best_f))
    throw RuntimeError("fit_breakage_probability: no finite optimum of the likelihood");

  ProbabilityFit fit;
  fit.f_mat_kg_per_J_m = best_f;
  fit.trials = trials;
  // The logistic transform never reaches 0 exactly: a C below 1e-8 C_max is the boundary.
  fit.x_w_min_at_bound = best_C < 1e-8 * tr.c_max;
  fit.x_w_min_J_m_per_kg = fit.x_w_min_at_bound ? 0.0 : best_C;
  fit.neg_log_likelihood = breakage_neg_log_likelihood(cells, best_f, fit.x_w_min_J_m_per_kg);

  // Observed Fisher information: analytic Hessian in (f, C). With u = k (x W - C), z = f u:
  // H_ff = L'' u^2, H_CC = L'' f^2 k^2, H_fC = -L'' u f k - L' k.
  double hff = 0, hcc = 0, hfc = 0;
  for (const auto& c : cells) {
    const double u = c.impacts * (c.size_m * c.W_J_per_kg - fit.x_w_min_J_m_per_kg);
    if (u <= 0) continue;
    const auto t = cell_terms(best_f * u, c.n, c.broken);
    hff += t.d2L * u * u;
    hcc += t.d2L * best_f * best_f * c.impacts * c.impacts;
    hfc += -t.d2L * u * best_f * c.impacts - t.dL * c.impacts;
  }
  const double det = hff * hcc - hfc * hfc;
  if (det > 0 && hff > 0) {
    fit.f_mat_se = std::sqrt(hcc / det);
    fit.x_w_min_se = std::sqrt(hff / det);
    fit.correlation = -hfc / std::sqrt(hff * hcc);
  } else {
    // The optimum sits on a kink of -ln L: C = x W of a cell with no break, where that cell's
    // P reaches 0 (few energies, e.g. 0 of 2 broken at the lowest). The Hessian of the smooth
    // part says nothing there; the profile intervals below do not need it.
    fit.information_singular = true;
    fit.f_mat_se = fit.x_w_min_se = fit.correlation = std::numeric_limits<double>::quiet_NaN();
  }
  // Separated outcomes: -ln L keeps falling as f -> infinity (a step at the threshold), so the
  // optimizer stopped somewhere on that slope and its SEs are artefacts (finite but arbitrary).
  const auto sep = outcomes_separation(cells);
  fit.separated = sep.separated;
  fit.separation_unbroken_x_w = sep.separated ? sep.unbroken_x_w : std::nan("");
  fit.separation_broken_x_w = sep.separated ? sep.broken_x_w : std::nan("");
  fit.standard_errors_available =
      std::isfinite(fit.f_mat_se) && std::isfinite(fit.x_w_min_se) && !fit.separated;

  // Profile likelihood. For fixed f the NLL is convex in C (z linear in C, L convex in z), and
  // for fixed C convex in f: the inner minimizations are unimodal, golden section is exact enough.
  // The reference is the minimum of -ln L, for separated outcomes its infimum as f -> infinity:
  // the cells at the threshold x W = broken_x_w keep a common z = f k (x W - C) when C = x W - z/f
  // (k = 1 for DEM cells), all others reach P = 0 below and P = 1 above, so the infimum is the
  // best z for the threshold cells alone (0 with no cell there that is mixed).
  double nll0 = fit.neg_log_likelihood;
  if (fit.separated) {
    auto at_threshold = [&](double log_z) {
      double sum = 0;
      for (const auto& c : cells)
        if (same(c.size_m * c.W_J_per_kg, sep.broken_x_w))
          sum += cell_terms(c.impacts * std::exp(log_z), c.n, c.broken).L;
      return sum;
    };
    nll0 = std::min(nll0, at_threshold(golden_min(at_threshold, -40.0, 5.0)));
  }
  auto profile_f = [&](double f) {  // min over C in [0, C_max)
    auto g = [&](double C) { return breakage_neg_log_likelihood(cells, f, C); };
    const double C = golden_min(g, 0.0, tr.c_max * (1 - 1e-12));
    return std::min(g(C), g(0.0)) - nll0 - kProfileRise;
  };
  auto profile_C = [&](double C) {  // min over ln f in a wide window around the optimum
    auto g = [&](double lf) { return breakage_neg_log_likelihood(cells, std::exp(lf), C); };
    const double lf = golden_min(g, std::log(best_f) - 20, std::log(best_f) + 20);
    return g(lf) - nll0 - kProfileRise;
  };
  // Step out from the optimum in units of the SE until the rise exceeds 1.92, then bisect.
  auto bracket_and_bisect = [&](auto&& rise, double x0, double dir, double step, double lower) {
    double inner = x0, outer = x0;
    for (int k = 0; k < 60; ++k) {
      outer = x0 + dir * step;
      if (dir < 0 && outer <= lower) {
        outer = lower;
        if (rise(outer) <= 0) return lower;  // the interval reaches the bound
        break;
      }
      if (rise(outer) > 0) break;
      inner = outer;
      step *= 2;
    }
    return dir > 0 ? bisect(rise, inner, outer)
                   : bisect([&](double v) { return -rise(v); }, outer, inner);
  };
  const double f_step =
      fit.information_singular || fit.separated ? 0.25 * best_f : fit.f_mat_se;
  fit.f_mat_ci_low = bracket_and_bisect(profile_f, best_f, -1, f_step, 0.0);
  // Separated: the profile of f never rises again above best_f (-ln L falls towards nll0).
  fit.f_mat_ci_high =
      fit.separated ? kInf : bracket_and_bisect(profile_f, best_f, +1, f_step, 0.0);
  const double C_hat = fit.x_w_min_J_m_per_kg;
  double C_step = std::min(fit.x_w_min_se, 0.25 * (tr.c_max - C_hat));
  if (!(C_step > 0)) C_step = 0.01 * tr.c_max;
  fit.x_w_min_ci_low = bracket_and_bisect(profile_C, C_hat, -1, C_step, 0.0);
  // Above: the rise tends to infinity as C -> C_max; approach C_max geometrically so that no
  // trial point reaches it.
  {
    double inner = C_hat, outer = C_hat, step = C_step;
    for (int k = 0; k < 200; ++k) {
      outer = std::min(C_hat + step, tr.c_max - (tr.c_max - C_hat) * std::ldexp(1.0, -(k + 1)));
      if (profile_C(outer) > 0) break;
      inner = outer;
      step *= 2;
    }
    fit.x_w_min_ci_high = bisect(profile_C, inner, outer);
  }
  // Separated: the Hessian at the optimizer's stopping point on the falling slope gives finite
  // numbers that mean nothing; no SEs and no correlation, as with information_singular (NaN, so
  // f_mat_se, x_w_min_se and the correlation are NaN exactly when standard_errors_available is
  // false). Only here, after the intervals, whose bracketing steps used them as a scale.
  if (fit.separated)
    fit.f_mat_se = fit.x_w_min_se = fit.correlation = std::numeric_limits<double>::quiet_NaN();
  return fit;
}

}  // namespace pulvis::coupling
