#pragma once
// Cohesive bond kernel (MODEL.md §1.4, Yade CohFrictMat / CohesiveFrictional law): linear normal
// spring about u_eq, incremental shear spring, incremental bending and twisting moments from the
// relative angular velocity, tension / Mohr-Coulomb shear / optional moment breakage. A broken
// bond becomes a frictional contact (contact_law.hpp) in the same step.
#include <cmath>

#include "dem/contact_law.hpp"
#include "dem/interaction.hpp"

namespace pulvis::dem {

/// Elastic energy stored in an intact bond [J].
inline double bond_elastic_energy(const Bond& b) {
  double e = 0.5 * b.fn * b.fn / b.kn + 0.5 * b.fs.squaredNorm() / b.ks;
  if (b.kr > 0) e += 0.5 * b.mb.squaredNorm() / b.kr;
  if (b.ktw > 0) e += 0.5 * b.mtw * b.mtw / b.ktw;
  return e;
}

/// Elastic energy of a broken bond acting as a contact [J].
inline double broken_bond_elastic_energy(const Bond& b) {
  return 0.5 * b.fn * b.fn / b.kn + 0.5 * b.fs.squaredNorm() / b.ks;
}

/// Result of one bond kernel call.
struct BondStep {
  Vec3 force_on_j = Vec3::Zero();
  Vec3 moment_on_j = Vec3::Zero();  ///< pure moment (i receives its negative)
  BreakMode broke = BreakMode::none;
  double released_J = 0;  ///< elastic energy released by a break in this call
};

/// One step of an intact bond. On breakage the record is turned into a frictional contact
/// (intact = false, moments dropped, shear capped at max(F_n, 0)·tan φ; a pair in tension keeps
/// no history) and the released elastic energy is returned.
template <bool Moments, bool Friction>
inline BondStep intact_bond_force(Bond& b, const PairGeometry& g, double tan_phi, double dt) {
  BondStep out;
  b.fn = b.kn * (g.u_n_m - b.u_eq);  // F_n = K_n·(u_n - u_eq), compression positive
  rotate_into_tangent_plane(b.fs, g.n);
  const Vec3 vt = g.v_rel_m_s - g.n.dot(g.v_rel_m_s) * g.n;
  b.fs -= (b.ks * dt) * vt;  // F_s <- rotated F_s - K_s·Δu_s
  if constexpr (Moments) {
    // Δθ = (ω_j - ω_i)·dt split into twist about n and bending (MODEL §1.4).
    const double dtw = g.n.dot(g.omega_rel) * dt;
    const Vec3 dbend = g.omega_rel * dt - dtw * g.n;
    rotate_into_tangent_plane(b.mb, g.n);
    b.mb -= b.kr * dbend;
    b.mtw -= b.ktw * dtw;
  }
  BreakMode mode = BreakMode::none;
  if (-b.fn > b.a_n) {
    mode = BreakMode::tension;
  } else {
    const double fs_max = std::max(0.0, b.a_s + b.fn * tan_phi);  // Mohr-Coulomb, F_n signed
    if (b.fs.squaredNorm() > fs_max * fs_max)
      mode = BreakMode::shear;
    else if constexpr (Moments) {
      if (b.m_max > 0 && b.mb.squaredNorm() > b.m_max * b.m_max) mode = BreakMode::moment;
    }
  }
  if (mode == BreakMode::none) {
    out.force_on_j = b.fn * g.n + b.fs;
    if constexpr (Moments) out.moment_on_j = b.mb + b.mtw * g.n;
    return out;
  }
  // Breakage (irreversible): the stored energy of the trial state minus what the new contact
  // keeps is released.
  const double before = bond_elastic_energy(b);
  b.intact = false;
  b.mb.setZero();
  b.mtw = 0;
  if (g.u_n_m > 0) {
    b.fn = b.kn * g.u_n_m;
    if constexpr (Friction) {
      const double fmax = b.fn * tan_phi;
      const double s2 = b.fs.squaredNorm();
      if (s2 > fmax * fmax) b.fs *= fmax / std::sqrt(s2);
    } else {
      b.fs.setZero();
    }
  } else {
    b.fn = 0;
    b.fs.setZero();
  }
  out.broke = mode;
  out.released_J = before - broken_bond_elastic_energy(b);
  out.force_on_j = b.fn * g.n + b.fs;
  return out;
}

/// A broken bond acting as a frictional contact (u_n > 0 checked here: apart, history reset).
template <bool Friction, bool Viscous>
inline Vec3 broken_bond_force(Bond& b, const PairGeometry& g, double tan_phi, double dt,
                              KernelEnergy& e) {
  if (g.u_n_m <= 0) {
    b.fn = 0;
    b.fs.setZero();
    return Vec3::Zero();
  }
  return frictional_contact_force<Friction, Viscous>(b.kn, b.ks, b.cn, tan_phi, b.fs, b.fn, g, dt,
                                                     e);
}

}  // namespace pulvis::dem
