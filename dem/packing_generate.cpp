// Packing generator (MODEL.md §1.8): random sequential insertion of non-overlapping spheres in a
// large periodic box, then isotropic compression by a shrinking periodic cell.
#include <algorithm>
#include <cmath>
#include <numbers>
#include <stdexcept>
#include <string>

#include "common/error.hpp"
#include "dem/packing.hpp"
#include "dem/packing_rng.hpp"

namespace pulvis::dem {

namespace {

double periodic_delta(double d, double L) {
  return d - L * std::round(d / L);
}

}  // namespace

/// Random sequential insertion in a cube sized for SPEC.initial_solid_fraction. A cell grid of
/// edge ≥ 2·R_max keeps the overlap checks local.
Packing insert_random_spheres(const PackingSpec& spec) {
  if (spec.n_spheres == 0) throw std::invalid_argument("packing: n_spheres must be > 0");
  if (!(spec.radius_m > 0)) throw std::invalid_argument("packing: radius_m must be > 0");
  if (!(spec.r_rel_fuzz >= 0 && spec.r_rel_fuzz < 1))
    throw std::invalid_argument("packing: r_rel_fuzz must be in [0, 1)");
  if (!(spec.initial_solid_fraction > 0 && spec.initial_solid_fraction <= 0.3))
    throw std::invalid_argument("packing: initial_solid_fraction must be in (0, 0.3]");
  Rng rng(mix_seed(spec.seed, 0x696e7365727421ULL));
  Packing p;
  p.radius_m.resize(spec.n_spheres);
  for (auto& r : p.radius_m) r = spec.radius_m * (1 + spec.r_rel_fuzz * (2 * rng.uniform01() - 1));
  // Largest first: the hard placements happen while the box is empty.
  std::sort(p.radius_m.begin(), p.radius_m.end(), std::greater<>());
  const double L = std::cbrt(p.solid_volume_m3() / spec.initial_solid_fraction);
  p.box_m = std::array<double, 3>{L, L, L};
  const double r_max = p.radius_m.front();
  const int nc = std::max(1, static_cast<int>(std::floor(L / (2 * r_max))));
  const double cell = L / nc;
  std::vector<std::vector<int>> grid(static_cast<std::size_t>(nc) * nc * nc);
  auto cell_of = [&](double x) { return std::min(nc - 1, static_cast<int>(x / cell)); };
  auto index = [&](int a, int b, int c) {
    auto w = [&](int k) { return ((k % nc) + nc) % nc; };
    return (static_cast<std::size_t>(w(a)) * nc + w(b)) * nc + w(c);
  };
  auto overlaps = [&](const std::array<double, 3>& x, double ri, int j) {
    double d2 = 0;
    for (int k = 0; k < 3; ++k) {
      const double d = periodic_delta(x[k] - p.center_m[j][k], L);
      d2 += d * d;
    }
    const double s = ri + p.radius_m[j];
    return d2 < s * s;
  };
  auto is_free = [&](const std::array<double, 3>& x, double ri) {
    if (nc < 3) {  // the 27-cell stencil would repeat cells: check every sphere
      for (std::size_t j = 0; j < p.center_m.size(); ++j)
        if (overlaps(x, ri, static_cast<int>(j))) return false;
      return true;
    }
    const int cx = cell_of(x[0]), cy = cell_of(x[1]), cz = cell_of(x[2]);
    for (int a = -1; a <= 1; ++a)
      for (int b = -1; b <= 1; ++b)
        for (int c = -1; c <= 1; ++c)
          for (int j : grid[index(cx + a, cy + b, cz + c)])
            if (overlaps(x, ri, j)) return false;
    return true;
  };
  p.center_m.reserve(spec.n_spheres);
  for (std::size_t i = 0; i < spec.n_spheres; ++i) {
    const double ri = p.radius_m[i];
    bool placed = false;
    for (int attempt = 0; attempt < 100000 && !placed; ++attempt) {
      const std::array<double, 3> x{rng.uniform(0, L), rng.uniform(0, L), rng.uniform(0, L)};
      if (is_free(x, ri)) {
        grid[index(cell_of(x[0]), cell_of(x[1]), cell_of(x[2]))].push_back(static_cast<int>(i));
        p.center_m.push_back(x);
        placed = true;
      }
    }
    if (!placed)
      throw RuntimeError("packing: random insertion failed after 100000 attempts for sphere " +
                         std::to_string(i) + "; lower initial_solid_fraction");
  }
  return p;
}

Packing generate_packing(const PackingSpec& spec, PackingReport* report) {
  Packing p = insert_random_spheres(spec);
  // TODO(dem-aux): isotropic compression with pulvis::dem::Simulation once it is committed.
  (void)report;
  throw RuntimeError("packing: periodic compression not implemented yet (" +
                     std::to_string(p.size()) + " spheres inserted)");
}

}  // namespace pulvis::dem
