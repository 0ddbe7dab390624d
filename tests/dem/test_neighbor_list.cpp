// Neighbour search (dem/neighbor_list.hpp) against an all-pairs brute force, serial and with the
// threaded scan: the list must be the same set in the same (i, j, k) order for any thread count.
#include <catch2/catch.hpp>
#include <algorithm>
#include <random>
#include <tuple>
#include <vector>

#include "dem/neighbor_list.hpp"

using namespace pulvis::dem;

namespace {

using PairKey = std::tuple<int, int, int, int, int>;

std::vector<PairKey> keys(const std::vector<NeighborPair>& pairs) {
  std::vector<PairKey> out;
  for (const auto& p : pairs) out.emplace_back(p.i, p.j, p.k[0], p.k[1], p.k[2]);
  return out;
}

/// All pairs i < j (and, periodic, the 27 images k in {-1,0,1}³: with a shear of 0.3 and a
/// cutoff far below the cell width a nearer pair has a small fractional separation) closer than
/// factor·(R_i + R_j) + extra, in (i, j, k) order.
std::vector<PairKey> brute_force(const std::vector<Vec3>& x, const std::vector<double>& r,
                                 const PeriodicCell* cell, double factor, double extra) {
  std::vector<PairKey> out;
  const int m = cell ? 1 : 0;
  for (std::size_t i = 0; i < x.size(); ++i)
    for (std::size_t j = i + 1; j < x.size(); ++j)
      for (int a = -m; a <= m; ++a)
        for (int b = -m; b <= m; ++b)
          for (int c = -m; c <= m; ++c) {
            Vec3 d = x[j] - x[i];
            if (cell) d += cell->shift(Vec3i(a, b, c));
            const double cut = factor * (r[i] + r[j]) + extra;
            if (d.squaredNorm() < cut * cut) out.emplace_back(int(i), int(j), a, b, c);
          }
  std::sort(out.begin(), out.end());
  return out;
}

}  // namespace

TEST_CASE("find_pairs: the same pairs as a brute force, for 1 and 2 threads",
          "[dem][neighbors]") {
  // 3000 spheres (enough that the threaded scan really splits them: it needs > 1024 per
  // thread) with radii 40-60 µm placed at random (overlaps allowed) at a solid fraction of ~0.4,
  // open and in a sheared cell.
  const std::size_t n = 3000;
  const double L = 1.6e-3;
  std::mt19937_64 rng(5);
  std::uniform_real_distribution<double> u(0, 1);
  std::vector<Vec3> x(n);
  std::vector<double> r(n);
  for (std::size_t q = 0; q < n; ++q) {
    x[q] = L * Vec3(u(rng), u(rng), u(rng));
    r[q] = 40e-6 + 20e-6 * u(rng);
  }
  Mat3 H = L * Mat3::Identity();
  H(0, 1) = 0.3 * L;  // sheared: bins in fractional coordinates, images with k != 0
  const PeriodicCell sheared(H);
  std::vector<Vec3> xs(n);
  for (std::size_t q = 0; q < n; ++q) xs[q] = H * (x[q] / L);  // inside the sheared cell
  for (const PeriodicCell* cell : {static_cast<const PeriodicCell*>(nullptr), &sheared}) {
    const auto& pos = cell ? xs : x;
    const auto truth = brute_force(pos, r, cell, 1.0, 10e-6);
    REQUIRE(truth.size() > n);  // a few neighbours each
    for (int threads : {1, 2}) {
      INFO((cell ? "sheared cell" : "open") << ", threads " << threads);
      CHECK(keys(find_pairs(pos, r, cell, 1.0, 10e-6, threads)) == truth);
    }
  }
}
