#include "pbm/mill_run.hpp"

#include <cmath>
#include <stdexcept>

#include "common/error.hpp"
#include "pbm/batch_mill.hpp"
#include "pbm/circuit.hpp"
#include "pbm/classifier.hpp"
#include "pbm/residence.hpp"
#include "pbm/vertical_spindle_mill.hpp"

namespace pulvis::pbm {

namespace {
Eigen::VectorXd normalised(const Eigen::VectorXd& w, const char* what) {
  double total = w.sum();
  if (!(total > 0) || !std::isfinite(total))
    throw RuntimeError(std::string("the ") + what + " has no mass (sum " + std::to_string(total) +
                       ")");
  return w / total;
}
}  // namespace

MillResult run_mill(const MillConfig& cfg, const Kernels& k) {
  const auto n = static_cast<Eigen::Index>(cfg.grid.size());
  if (k.S_per_s.size() != n || k.b.rows() != n || k.b.cols() != n)
    throw std::invalid_argument("kernels do not match the grid (" + std::to_string(n) +
                                " classes)");
  MillResult r;
  switch (cfg.type) {
    case MillType::batch: {
      auto states = batch_grind(k.S_per_s, k.b, cfg.feed, cfg.times_s, cfg.solver);
      for (std::size_t t = 0; t < states.size(); ++t)
        r.outputs.push_back({cfg.times_s[t], normalised(states[t], "batch state"), std::nullopt});
      break;
    }
    case MillType::mixers: {
      Eigen::VectorXd p = mill_product(k.S_per_s, k.b, cfg.feed, cfg.residence, cfg.solver);
      r.outputs.push_back({std::nullopt, normalised(p, "mill product"), std::nullopt});
      r.scalars.push_back({"residence_time_s", cfg.residence.tau_s});
      break;
    }
    case MillType::circuit: {
      Eigen::MatrixXd M = mill_matrix(k.S_per_s, k.b, cfg.residence, cfg.solver);
      Eigen::VectorXd c = grade_efficiency(*cfg.classifier, cfg.grid);
      CircuitResult cr = closed_circuit(M, c, cfg.feed);
      r.outputs.push_back({std::nullopt, normalised(cr.product, "circuit product"), std::nullopt});
      r.scalars.push_back({"residence_time_s", cfg.residence.tau_s});
      r.scalars.push_back({"circulating_load", cr.circulating_load});
      break;
    }
    case MillType::vertical_spindle: {
      if (!cfg.times_s.empty()) {
        VsmDynamic d = simulate_vsm_startup(k.S_per_s, k.b, cfg.grid, cfg.vsm, cfg.feed,
                                            cfg.times_s, cfg.solver, cfg.startup);
        for (std::size_t t = 0; t < d.times_s.size(); ++t)
          r.outputs.push_back(
              {d.times_s[t], normalised(d.product_kg_s[t], "start-up product"), d.product_kg_s[t]});
      }
      VsmSteady s = solve_vsm_steady(k.S_per_s, k.b, cfg.grid, cfg.vsm, cfg.feed, cfg.solver);
      r.outputs.push_back(
          {std::nullopt, normalised(s.circuit.product, "mill product"), s.circuit.product});
      r.scalars.push_back({"throughput_kg_s", cfg.vsm.throughput_kg_s});
      // The steady product flow before normalising: equals throughput_kg_s by mass conservation.
      r.scalars.push_back({"product_kg_s", s.circuit.product.sum()});
      r.scalars.push_back({"holdup_kg", cfg.vsm.holdup_kg});
      r.scalars.push_back({"zone_residence_time_s", s.tau_s});
      r.scalars.push_back({"recirculation_ratio", s.recirculation_ratio});
      break;
    }
  }
  return r;
}

}  // namespace pulvis::pbm
