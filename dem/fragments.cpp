#include "dem/fragments.hpp"

#include <algorithm>
#include <cmath>
#include <numeric>
#include <stdexcept>
#include <string>

namespace pulvis::dem {

UnionFind::UnionFind(std::size_t n) : parent_(n), rank_(n, 0) {
  std::iota(parent_.begin(), parent_.end(), 0);
}

int UnionFind::find(int i) {
  // Path halving: every other node on the path points to its grandparent.
  while (parent_[i] != i) {
    parent_[i] = parent_[parent_[i]];
    i = parent_[i];
  }
  return i;
}

bool UnionFind::unite(int a, int b) {
  a = find(a);
  b = find(b);
  if (a == b) return false;
  if (rank_[a] < rank_[b]) std::swap(a, b);
  parent_[b] = a;
  if (rank_[a] == rank_[b]) ++rank_[a];
  return true;
}

std::vector<int> fragment_ids(std::size_t n_spheres,
                              const std::vector<std::pair<int, int>>& bonds) {
  UnionFind uf(n_spheres);
  const long long n = static_cast<long long>(n_spheres);
  for (const auto& [a, b] : bonds) {
    if (a < 0 || b < 0 || a >= n || b >= n)
      throw std::invalid_argument("fragment_ids: bond (" + std::to_string(a) + ", " +
                                  std::to_string(b) + ") outside 0.." + std::to_string(n - 1));
    uf.unite(a, b);
  }
  std::vector<int> label(n_spheres, -1), ids(n_spheres);
  int next = 0;
  for (std::size_t i = 0; i < n_spheres; ++i) {
    const int root = uf.find(static_cast<int>(i));
    if (label[root] < 0) label[root] = next++;
    ids[i] = label[root];
  }
  return ids;
}

std::size_t fragment_count(const std::vector<int>& ids) {
  if (ids.empty()) return 0;
  return static_cast<std::size_t>(*std::max_element(ids.begin(), ids.end())) + 1;
}

std::vector<double> fragment_masses(const std::vector<int>& ids,
                                    const std::vector<double>& sphere_mass_kg) {
  if (ids.size() != sphere_mass_kg.size())
    throw std::invalid_argument("fragment_masses: " + std::to_string(ids.size()) + " ids but " +
                                std::to_string(sphere_mass_kg.size()) + " masses");
  std::vector<double> m(fragment_count(ids), 0.0);
  for (std::size_t i = 0; i < ids.size(); ++i) {
    if (ids[i] < 0) throw std::invalid_argument("fragment_masses: negative fragment id");
    m[static_cast<std::size_t>(ids[i])] += sphere_mass_kg[i];
  }
  return m;
}

double fragment_size_m(double fragment_mass_kg, double parent_mass_kg, double parent_size_m) {
  if (!(parent_mass_kg > 0))
    throw std::invalid_argument("fragment_size_m: parent mass must be > 0");
  return parent_size_m * std::cbrt(fragment_mass_kg / parent_mass_kg);
}

double t_n(const std::vector<double>& fragment_mass_kg, double parent_size_m, double n) {
  if (!(n > 1)) throw std::invalid_argument("t_n: n must be > 1");
  const double total = std::accumulate(fragment_mass_kg.begin(), fragment_mass_kg.end(), 0.0);
  if (!(total > 0)) throw std::invalid_argument("t_n: fragments have no mass");
  const double limit_m = parent_size_m / n;
  double finer = 0;
  for (double m : fragment_mass_kg)
    if (fragment_size_m(m, total, parent_size_m) < limit_m) finer += m;
  return finer / total;
}

FragmentAnalysis analyze_fragments(const std::vector<double>& sphere_mass_kg,
                                   const std::vector<std::pair<int, int>>& bonds,
                                   double parent_size_m, double broken_if_largest_below) {
  if (sphere_mass_kg.empty()) throw std::invalid_argument("analyze_fragments: no spheres");
  if (!(parent_size_m > 0))
    throw std::invalid_argument("analyze_fragments: parent size must be > 0");
  FragmentAnalysis a;
  a.parent_size_m = parent_size_m;
  a.id = fragment_ids(sphere_mass_kg.size(), bonds);
  a.mass_kg = fragment_masses(a.id, sphere_mass_kg);
  a.parent_mass_kg = std::accumulate(a.mass_kg.begin(), a.mass_kg.end(), 0.0);
  a.size_m.reserve(a.mass_kg.size());
  for (double m : a.mass_kg)
    a.size_m.push_back(fragment_size_m(m, a.parent_mass_kg, parent_size_m));
  const double m_min = *std::min_element(sphere_mass_kg.begin(), sphere_mass_kg.end());
  a.resolution_m = fragment_size_m(m_min, a.parent_mass_kg, parent_size_m);
  a.largest_fraction = *std::max_element(a.mass_kg.begin(), a.mass_kg.end()) / a.parent_mass_kg;
  a.t10 = t_n(a.mass_kg, parent_size_m, 10.0);
  a.broken = a.largest_fraction < broken_if_largest_below;
  return a;
}

}  // namespace pulvis::dem
