#include "pbm/dynamic.hpp"

#include <cmath>
#include <stdexcept>
#include <string>

#include "pbm/batch_mill.hpp"
#include "pbm/cvode.hpp"

namespace pulvis::pbm {

DynamicCircuitResult simulate_mixer_circuit(const Eigen::VectorXd& S, const Eigen::MatrixXd& b,
                                            const std::vector<double>& mixer_tau_s,
                                            const Eigen::VectorXd& c,
                                            const Eigen::VectorXd& fresh_feed_kg_s,
                                            const std::vector<Eigen::VectorXd>& initial_holdup_kg,
                                            const std::vector<double>& times_s,
                                            const SolverOptions& opts) {
  const Eigen::MatrixXd A = grinding_matrix(S, b);  // validates S and b
  const Eigen::Index n = S.size();
  const auto K = static_cast<Eigen::Index>(mixer_tau_s.size());
  if (K == 0) throw std::invalid_argument("simulate_mixer_circuit: no mixers");
  for (double t : mixer_tau_s)
    if (!(std::isfinite(t) && t > 0))
      throw std::invalid_argument(
          "simulate_mixer_circuit: mixer residence times must be > 0 s, "
          "got " +
          std::to_string(t));
  if (c.size() != n || fresh_feed_kg_s.size() != n)
    throw std::invalid_argument("simulate_mixer_circuit: c or feed size differs from S");
  for (Eigen::Index i = 0; i < n; ++i)
    if (!(c[i] >= 0 && c[i] <= 1))
      throw std::invalid_argument("simulate_mixer_circuit: c[" + std::to_string(i) +
                                  "] must be in [0, 1]");
  if (!initial_holdup_kg.empty() && static_cast<Eigen::Index>(initial_holdup_kg.size()) != K)
    throw std::invalid_argument("simulate_mixer_circuit: need one initial hold-up per mixer");

  // Constant Jacobian of the linear hold-up balances (dynamic.hpp): block (k,k) = A - I/tau_k,
  // block (k,k-1) = I/tau_{k-1}, block (0,K-1) += C/tau_K (rejects back to the first mixer).
  const Eigen::Index N = n * K;
  Eigen::MatrixXd J = Eigen::MatrixXd::Zero(N, N);
  for (Eigen::Index k = 0; k < K; ++k) {
    const double inv_tau = 1.0 / mixer_tau_s[static_cast<std::size_t>(k)];
    J.block(k * n, k * n, n, n) = A;
    J.block(k * n, k * n, n, n).diagonal().array() -= inv_tau;
    if (k > 0) J.block(k * n, (k - 1) * n, n, n).diagonal().array() += 1.0 / mixer_tau_s[k - 1];
  }
  const double inv_tau_last = 1.0 / mixer_tau_s.back();
  J.block(0, (K - 1) * n, n, n).diagonal() += c * inv_tau_last;
  Eigen::VectorXd g = Eigen::VectorXd::Zero(N);
  g.head(n) = fresh_feed_kg_s;

  Eigen::VectorXd y0 = Eigen::VectorXd::Zero(N);
  for (Eigen::Index k = 0; k < static_cast<Eigen::Index>(initial_holdup_kg.size()); ++k) {
    if (initial_holdup_kg[k].size() != n)
      throw std::invalid_argument("simulate_mixer_circuit: initial hold-up " + std::to_string(k) +
                                  " has the wrong number of classes");
    y0.segment(k * n, n) = initial_holdup_kg[k];
  }
  Cvode cv(
      y0, 0.0,
      [&J, &g](double, const Eigen::Ref<const Eigen::VectorXd>& y,
               Eigen::Ref<Eigen::VectorXd> ydot) { ydot.noalias() = J * y + g; },
      [&J](double, const Eigen::Ref<const Eigen::VectorXd>&, Eigen::Ref<Eigen::MatrixXd> jac) {
        jac = J;
      },
      opts,
      "the hold-up balances of a " + std::to_string(K) + "-mixer circuit (" + std::to_string(n) +
          " classes)");

  DynamicCircuitResult r;
  double prev = 0;
  for (double t : times_s) {
    if (!(std::isfinite(t) && t >= prev))
      throw std::invalid_argument("simulate_mixer_circuit: times must be ascending and >= 0 s");
    prev = t;
    const Eigen::VectorXd y = cv.advance_to(t);
    const Eigen::VectorXd P = y.tail(n) * inv_tau_last;
    r.times_s.push_back(t);
    r.mill_product.push_back(P);
    r.returned.push_back(c.cwiseProduct(P));
    r.product.push_back(P - r.returned.back());
    r.holdup_kg.push_back(y.sum());
  }
  const Eigen::VectorXd y_end = times_s.empty() ? y0 : Eigen::VectorXd(cv.advance_to(cv.time()));
  for (Eigen::Index k = 0; k < K; ++k) r.final_holdup_kg.push_back(y_end.segment(k * n, n));
  return r;
}

}  // namespace pulvis::pbm
