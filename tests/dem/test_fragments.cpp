#include <catch2/catch.hpp>
#include <cmath>
#include <numeric>
#include <stdexcept>

#include "dem/fragments.hpp"

using namespace pulvis::dem;

TEST_CASE("fragment_ids: chains, cycles and isolated spheres of hand-built bond graphs") {
  // 0-1-2-3 chain, 4-5-6-4 cycle, 7 isolated, 8-9 pair given as (9, 8), a repeated bond.
  const std::vector<std::pair<int, int>> bonds = {{0, 1}, {2, 1}, {2, 3}, {4, 5},
                                                  {5, 6}, {6, 4}, {9, 8}, {0, 1}};
  const auto ids = fragment_ids(10, bonds);
  const std::vector<int> expected = {0, 0, 0, 0, 1, 1, 1, 2, 3, 3};
  CHECK(ids == expected);
  CHECK(fragment_count(ids) == 4);
  CHECK(fragment_ids(3, {}) == std::vector<int>{0, 1, 2});  // no bonds: every sphere alone
  CHECK(fragment_ids(0, {}).empty());
  CHECK_THROWS_AS(fragment_ids(3, {{0, 3}}), std::invalid_argument);
  CHECK_THROWS_AS(fragment_ids(3, {{-1, 0}}), std::invalid_argument);
}

TEST_CASE("UnionFind joins long chains in any order without losing a member") {
  // A 100000-long chain bonded from the far end backwards and a reversed star: one set each.
  const int n = 100000;
  std::vector<std::pair<int, int>> chain;
  for (int i = n - 1; i > 0; --i) chain.emplace_back(i, i - 1);
  const auto ids = fragment_ids(n, chain);
  CHECK(fragment_count(ids) == 1);
  UnionFind uf(5);
  CHECK(uf.unite(0, 1));
  CHECK(uf.unite(2, 3));
  CHECK_FALSE(uf.unite(1, 0));
  CHECK(uf.unite(3, 1));
  CHECK(uf.find(2) == uf.find(0));
  CHECK(uf.find(4) == 4);
}

TEST_CASE("An unbroken agglomerate is one fragment of its own size") {
  // Six spheres of unequal mass bonded in a ring: x_f = D exactly, nothing finer than D/10.
  const std::vector<double> m = {1, 2, 3, 1, 2, 3};
  const std::vector<std::pair<int, int>> ring = {{0, 1}, {1, 2}, {2, 3}, {3, 4}, {4, 5}, {5, 0}};
  const double D = 2e-3;
  const auto a = analyze_fragments(m, ring, D);
  REQUIRE(a.mass_kg.size() == 1);
  CHECK(a.size_m[0] == Approx(D).epsilon(1e-15));
  CHECK(a.largest_fraction == Approx(1.0));
  CHECK(a.t10 == 0.0);
  CHECK_FALSE(a.broken);
  CHECK(a.parent_mass_kg == Approx(12.0));
  // x_res = D·(1/12)^(1/3) from the lightest sphere.
  CHECK(a.resolution_m == Approx(D * std::cbrt(1.0 / 12.0)));
}

TEST_CASE("t10 and t_n of hand-built fragment sets") {
  const double D = 1.0;
  // Masses out of M_0 = 1000, sizes D·(M/1000)^(1/3) computed by hand and kept away from the
  // class limits so rounding cannot move a fragment across: 729 → 0.9, 130 → 0.5066,
  // 1.003 → 0.1001, 0.997 → 0.09990, 0.125 → 0.05, 138.875 → 0.5178.
  const std::vector<double> frag = {729, 130, 1.003, 0.997, 0.125, 138.875};
  CHECK(t_n(frag, D, 10) == Approx((0.997 + 0.125) / 1000.0).epsilon(1e-12));
  CHECK(t_n(frag, D, 2) == Approx((1.003 + 0.997 + 0.125) / 1000.0).epsilon(1e-12));
  CHECK(t_n(frag, D, 1.2) == Approx(0.271).epsilon(1e-12));  // all but the 0.9 fragment
  CHECK(t_n(frag, D, 1.1) == Approx(1.0).epsilon(1e-12));    // 0.9 < D/1.1 = 0.909
  // t_n scales with the parent: the same masses at D = 3 mm give the same fractions.
  CHECK(t_n(frag, 3e-3, 10) == Approx(t_n(frag, D, 10)));
  CHECK_THROWS_AS(t_n(frag, D, 1.0), std::invalid_argument);

  // Breakage verdict from spheres and bonds: 10 equal spheres, one 8-sphere fragment (0.8 < 0.9),
  // two singles. Single sphere size D·0.1^(1/3) = 0.464·D: coarser than D/10, t10 = 0.
  std::vector<double> m(10, 1.0);
  std::vector<std::pair<int, int>> bonds;
  for (int i = 0; i < 7; ++i) bonds.emplace_back(i, i + 1);
  const auto a = analyze_fragments(m, bonds, D);
  CHECK(a.mass_kg.size() == 3);
  CHECK(a.largest_fraction == Approx(0.8));
  CHECK(a.broken);
  CHECK(a.t10 == 0.0);
  CHECK_FALSE(analyze_fragments(m, bonds, D, 0.75).broken);  // threshold is a parameter
  // 2000 equal spheres fully broken: every fragment D·(1/2000)^(1/3) = D/12.6 < D/10 → t10 = 1.
  std::vector<double> many(2000, 1.0);
  const auto dust = analyze_fragments(many, {}, D);
  CHECK(dust.t10 == Approx(1.0));
  CHECK(dust.resolution_m == Approx(D / std::cbrt(2000.0)));
}
