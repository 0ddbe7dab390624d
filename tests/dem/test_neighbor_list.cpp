// Neighbour search (dem/neighbor_list.hpp) against an all-pairs brute force, serial and with the
// threaded scan: the list must be the same set in the same (i, j, k) order for any thread count.
#include <algorithm>
#include <catch2/catch.hpp>
#include <cmath>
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

/// Spheres on a jittered side³ lattice (spacing 2.05 R, radii 0.9-1.1 R) moving affinely
/// (translation 50 R per unit time, rotation 0.25 rad and expansion 5 % per unit time about the
/// origin) plus a random walk whose velocities are drawn again at each rebuild.
struct AffineWalk {
  std::mt19937_64 rng;
  std::normal_distribution<double> g{0, 1};
  std::vector<Vec3> x, v, w;
  std::vector<double> r;
  AffineWalk(int side, unsigned seed, double R) : rng(seed) {
    std::uniform_real_distribution<double> u(0, 1);
    for (int i = 0; i < side; ++i)
      for (int j = 0; j < side; ++j)
        for (int k = 0; k < side; ++k) {
          x.emplace_back(2.05 * R * Vec3(i, j, k) + 0.05 * Vec3(u(rng), u(rng), u(rng)));
          r.push_back(R * (0.9 + 0.2 * u(rng)));
        }
    v.resize(x.size());
    w.assign(x.size(), Vec3::Zero());
    new_velocities();
  }
  void new_velocities() {
    for (auto& vi : v) vi = 0.2 * Vec3(g(rng), g(rng), g(rng));
  }
  /// Positions at step `step` (time 1e-3·step); advances the walk by one step.
  std::vector<Vec3> at(int step, double R) {
    const double t = 1e-3 * step;
    const double a = 0.25 * t, s = 1 + 0.05 * t;
    Mat3 Q;
    Q << std::cos(a), -std::sin(a), 0, std::sin(a), std::cos(a), 0, 0, 0, 1;
    std::vector<Vec3> y(x.size());
    for (std::size_t p = 0; p < x.size(); ++p) {
      w[p] += 1e-3 * v[p];
      y[p] = s * (Q * x[p]) + Vec3(50 * R * t, 0, 0) + w[p];
    }
    return y;
  }
};

}  // namespace

TEST_CASE("find_pairs: the same pairs as a brute force, for 1 and 2 threads", "[dem][neighbors]") {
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

// The skin check (NeighborList::needs_rebuild) may skip a rebuild only when no pair beyond the
// cutoff at the build can have come within contact. Move spheres by a large affine motion
// (translation, rotation, expansion: the cases the bounding-box and affine-fit tests discount)
// plus a random part, and whenever the check says "no rebuild" every touching pair (brute
// force) must be among the listed pairs.
TEST_CASE("needs_rebuild: never skips a rebuild a touching pair needed, under affine motion",
          "[neighbor]") {
  const double R = 1.0, skin = 0.4;
  AffineWalk walk(6, 11, R);
  const std::vector<double>& r = walk.r;
  NeighborList nl(skin), nl_fp(skin);
  nl.build(walk.x, r, nullptr);
  nl_fp.build(walk.x, r, nullptr);
  int skipped = 0, rebuilt = 0;
  for (int step = 1; step <= 400; ++step) {
    const std::vector<Vec3> y = walk.at(step, R);
    // The first pass supplied by the caller (as Simulation's integration does), computed here
    // from its definition: the same answer as the list's own pass, and the same hint after.
    NeighborList::OpenFirstPass fp;
    fp.lo = Vec3::Constant(HUGE_VAL);
    fp.hi = Vec3::Constant(-HUGE_VAL);
    for (std::size_t p = 0; p < y.size(); ++p) {
      const Vec3 d = y[p] - nl_fp.x_build()[p];
      fp.d2max = std::max(fp.d2max, (d - nl_fp.translation_hint()).squaredNorm());
      fp.lo = fp.lo.cwiseMin(d);
      fp.hi = fp.hi.cwiseMax(d);
    }
    const bool with_fp = nl_fp.needs_rebuild(y, 1, fp);
    const bool own = nl.needs_rebuild(y, nullptr);
    REQUIRE(with_fp == own);
    REQUIRE(nl_fp.translation_hint() == nl.translation_hint());
    if (own) {
      ++rebuilt;
      nl.build(y, r, nullptr);
      nl_fp.build(y, r, nullptr);
      walk.new_velocities();
      continue;
    }
    ++skipped;
    const auto listed = keys(nl.pairs());
    for (const auto& k : brute_force(y, r, nullptr, 1.0, 0.0))
      REQUIRE(std::binary_search(listed.begin(), listed.end(), k));
  }
  // The affine part alone moves spheres by far more than the skin; most steps still skip.
  CHECK(skipped > 10 * rebuilt);
}

// The same walk with 2197 spheres, where the check runs on 2 threads (one parallel region: the
// translation test and the affine fit's sums over each thread's block, then the residuals). It
// must give the 1-thread answer at every step (maxima are exact; the sums only differ in
// round-off), and a skipped rebuild must never miss a touching pair (checked against a brute
// force for every 10th sphere).
TEST_CASE("needs_rebuild on 2 threads: the 1-thread answer, and no missed pair", "[neighbor]") {
  const double R = 1.0, skin = 0.4;
  AffineWalk walk(13, 12, R);
  const std::vector<double>& r = walk.r;
  NeighborList one(skin), two(skin);
  one.build(walk.x, r, nullptr, 1);
  two.build(walk.x, r, nullptr, 2);
  int skipped = 0, rebuilt = 0;
  for (int step = 1; step <= 200; ++step) {
    const std::vector<Vec3> y = walk.at(step, R);
    const bool b1 = one.needs_rebuild(y, nullptr, 1);
    const bool b2 = two.needs_rebuild(y, nullptr, 2);
    REQUIRE(b1 == b2);
    if (b2) {
      ++rebuilt;
      one.build(y, r, nullptr, 1);
      two.build(y, r, nullptr, 2);
      walk.new_velocities();
      continue;
    }
    ++skipped;
    const auto listed = keys(two.pairs());
    for (std::size_t i = 0; i < y.size(); i += 10)
      for (std::size_t j = 0; j < y.size(); ++j) {
        if (j == i || (y[j] - y[i]).norm() >= r[i] + r[j]) continue;
        const PairKey k{int(std::min(i, j)), int(std::max(i, j)), 0, 0, 0};
        REQUIRE(std::binary_search(listed.begin(), listed.end(), k));
      }
  }
  CHECK(rebuilt > 0);
  CHECK(skipped > 10 * rebuilt);
}
