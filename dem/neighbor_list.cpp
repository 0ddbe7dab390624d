#include "dem/neighbor_list.hpp"

#include <omp.h>

#include <Eigen/Eigenvalues>
#include <algorithm>
#include <array>
#include <cmath>
#include <cstdint>
#include <stdexcept>
#include <tuple>

#include "dem/parallel_blocks.hpp"

namespace pulvis::dem {
namespace {

inline bool pair_less(const NeighborPair& a, const NeighborPair& b) {
  return std::tie(a.j, a.k[0], a.k[1], a.k[2]) < std::tie(b.j, b.k[0], b.k[1], b.k[2]);
}

inline int floor_div(int a, int n) {
  return a >= 0 ? a / n : -((-a + n - 1) / n);
}

/// Threads for a loop over n spheres: fewer than ~1000 spheres per thread is not worth a
/// parallel region.
inline int threads_for_spheres(std::size_t n, int threads) {
  return std::clamp(int(n / 1024), 1, std::max(threads, 1));
}

}  // namespace

std::vector<NeighborPair> find_pairs(const std::vector<Vec3>& x, const std::vector<double>& radius,
                                     const PeriodicCell* cell, double factor, double extra_m,
                                     int threads) {
  std::vector<NeighborPair> out;
  PairSearchScratch scratch;
  find_pairs(x, radius, cell, factor, extra_m, threads, out, scratch);
  return out;
}

void find_pairs(const std::vector<Vec3>& x, const std::vector<double>& radius,
                const PeriodicCell* cell, double factor, double extra_m, int threads,
                std::vector<NeighborPair>& out, PairSearchScratch& scratch) {
  const std::size_t n = x.size();
  out.clear();
  if (n < 2) return;
  const double r_max = *std::max_element(radius.begin(), radius.end());
  const double cut_max = factor * 2.0 * r_max + extra_m;
  const int nt = threads_for_spheres(n, threads);

  // Bin coordinates: fractional coordinates of H (periodic) or of the bounding box (open). In
  // both cases a bin's thickness across each axis is width/nb >= cut_max / reach.
  Mat3 to_unit;  // x -> unit-cube coordinates
  Vec3 origin = Vec3::Zero();
  Vec3 width;  // perpendicular width of the unit cube's image per axis
  std::vector<Vec3i>& wrap = scratch.wrap;
  wrap.assign(n, Vec3i::Zero());
  if (cell) {
    to_unit = cell->H_inv();
    width = cell->perpendicular_widths_m();
  } else {
    // Exact in any order (min and max), so the same box for any thread count.
    Vec3 lo = x[0], hi = x[0];
#pragma omp parallel num_threads(nt) if (nt > 1)
    {
      Vec3 tlo = x[0], thi = x[0];
#pragma omp for schedule(static) nowait
      for (std::size_t p = 0; p < n; ++p) {
        tlo = tlo.cwiseMin(x[p]);
        thi = thi.cwiseMax(x[p]);
      }
#pragma omp critical(pulvis_find_pairs_box)
      {
        lo = lo.cwiseMin(tlo);
        hi = hi.cwiseMax(thi);
      }
    }
    const Vec3 ext = (hi - lo).cwiseMax(Vec3::Constant(cut_max * 1e-3));
    origin = lo;
    to_unit = ext.cwiseInverse().asDiagonal();
    width = ext;
  }
  std::array<int, 3> nb, reach;
  // Cap the number of bins at ~8 per sphere (sparse open scenes), keeping bins >= cut_max.
  double h = cut_max;
  const double max_bins = 8.0 * double(n) + 64.0;
  for (;;) {
    double total = 1;
    for (int a = 0; a < 3; ++a) total *= std::max(1.0, std::floor(width[a] / h));
    if (total <= max_bins) break;
    h *= 1.25;
  }
  for (int a = 0; a < 3; ++a) {
    nb[a] = int(std::max(1.0, std::floor(width[a] / h)));
    const double thick = width[a] / nb[a];
    reach[a] = cell ? int(std::ceil(cut_max / thick - 1e-12)) : 1;
    reach[a] = std::max(reach[a], 1);
    if (!cell) reach[a] = 1;  // open: bins are at least cut_max thick
  }
  const std::size_t nbins = std::size_t(nb[0]) * nb[1] * nb[2];
  std::vector<std::array<int, 3>>& bin_of = scratch.bin_of;
  std::vector<std::uint32_t>&start = scratch.start, &order = scratch.order, &fill = scratch.fill;
  std::vector<std::uint32_t>& bin_index = scratch.bin_index;
  bin_of.resize(n);
  bin_index.resize(n);
  start.assign(nbins + 1, 0);
  order.resize(n);
#pragma omp parallel for num_threads(nt) if (nt > 1) schedule(static)
  for (std::size_t p = 0; p < n; ++p) {
    Vec3 s = to_unit * (x[p] - origin);
    for (int a = 0; a < 3; ++a) {
      if (cell) {
        const double fl = std::floor(s[a]);
        wrap[p][a] = int(fl);
        s[a] -= fl;
      }
      bin_of[p][a] = std::clamp(int(s[a] * nb[a]), 0, nb[a] - 1);
    }
    bin_index[p] =
        std::uint32_t((std::size_t(bin_of[p][2]) * nb[1] + bin_of[p][1]) * nb[0] + bin_of[p][0]);
  }
  for (std::size_t p = 0; p < n; ++p) ++start[bin_index[p] + 1];
  for (std::size_t b = 0; b < nbins; ++b) start[b + 1] += start[b];
  // The spheres in bin order, with their positions and radii alongside (the scan streams
  // through them instead of gathering x[j], radius[j]).
  std::vector<PairSearchScratch::Binned>& binned = scratch.binned;
  binned.resize(n);
  {
    fill.assign(start.begin(), start.end() - 1);
    for (std::size_t p = 0; p < n; ++p) {
      const std::uint32_t q = fill[bin_index[p]]++;
      order[q] = std::uint32_t(p);
      binned[q] = {x[p], radius[p]};
    }
  }

  // Each thread scans a contiguous block of spheres i and the blocks are concatenated in
  // order, so the list (sorted by i, then j, k) is the same for every thread count.
  // Sphere i's pairs are gathered in `cand` and sorted by (j, k) (a handful). Open scenes:
  // every candidate j (the spheres of the bins around i's) is written and the count advances by
  // the test (j > i and within the cutoff), without a branch per candidate. Periodic scenes: a
  // candidate costs more (its image), so the spheres up to i are skipped in each bin (listed in
  // increasing order) and the distance test is a branch (measured faster on the fcc bench).
  auto scan = [&](std::size_t i_lo, std::size_t i_hi, std::vector<NeighborPair>& dst,
                  std::vector<NeighborPair>& cand) {
    const std::uint32_t* const ord = order.data();
    const PairSearchScratch::Binned* const bx = binned.data();
    for (std::size_t i = i_lo; i < i_hi; ++i) {
      std::size_t cnt = 0;
      const Vec3 xi = x[i];
      const double ri = radius[i];
      const std::uint32_t ui = std::uint32_t(i);
      // Candidates q in [q0, q1) of one bin row, seen through image img (zero when open) whose
      // shift is s_img: that of k when j has i's wrap (nearly always), computed otherwise.
      auto take = [&](std::uint32_t q0, std::uint32_t q1, const Vec3i& img, const Vec3& s_img) {
        if (cnt + (q1 - q0) > cand.size()) cand.resize(cnt + (q1 - q0));
        NeighborPair* const c = cand.data();
        if (!cell) {
          for (std::uint32_t q = q0; q < q1; ++q) {
            const std::uint32_t j = ord[q];
            const Vec3 r = bx[q].x - xi;
            const double cut = factor * (ri + bx[q].r) + extra_m;
            c[cnt] = {std::int32_t(i), std::int32_t(j), Vec3i::Zero()};
            cnt += std::size_t((j > ui) & (r.squaredNorm() < cut * cut));
          }
          return;
        }
        const Vec3i wi = wrap[i];
        for (std::uint32_t q = q0; q < q1; ++q) {
          const std::uint32_t j = ord[q];
          Vec3i k = img;
          Vec3 r = bx[q].x - xi;
          if (wrap[j] == wi) {
            r += s_img;
          } else {
            k = img - wrap[j] + wi;
            r += cell->shift(k);
          }
          const double cut = factor * (ri + bx[q].r) + extra_m;
          if (r.squaredNorm() < cut * cut)
            c[cnt++] = {std::int32_t(i), std::int32_t(j), k};  // j > i
        }
      };
      if (!cell) {
        // Open: the bins (x-1 .. x+1) of a row are consecutive in bin order, one range each.
        const int x0 = std::max(bin_of[i][0] - 1, 0), x1 = std::min(bin_of[i][0] + 1, nb[0] - 1);
        for (int tz = std::max(bin_of[i][2] - 1, 0); tz <= std::min(bin_of[i][2] + 1, nb[2] - 1);
             ++tz)
          for (int ty = std::max(bin_of[i][1] - 1, 0); ty <= std::min(bin_of[i][1] + 1, nb[1] - 1);
               ++ty) {
            const std::size_t row = (std::size_t(tz) * nb[1] + ty) * nb[0];
            take(start[row + x0], start[row + x1 + 1], Vec3i::Zero(), Vec3::Zero());
          }
      } else {
        for (int oz = -reach[2]; oz <= reach[2]; ++oz)
          for (int oy = -reach[1]; oy <= reach[1]; ++oy)
            for (int ox = -reach[0]; ox <= reach[0]; ++ox) {
              const int o[3] = {ox, oy, oz};
              int t[3];
              Vec3i img;
              for (int a = 0; a < 3; ++a) {
                const int ta = bin_of[i][a] + o[a];
                img[a] = floor_div(ta, nb[a]);
                t[a] = ta - img[a] * nb[a];
              }
              const std::size_t b = (std::size_t(t[2]) * nb[1] + t[1]) * nb[0] + t[0];
              // A bin lists its spheres in increasing order: skip those up to i.
              std::uint32_t q0 = start[b];
              while (q0 < start[b + 1] && ord[q0] <= ui) ++q0;
              take(q0, start[b + 1], img, cell->shift(img));
            }
      }
      NeighborPair* const c = cand.data();
      if (cnt <= 32) {
        for (std::size_t u = 1; u < cnt; ++u) {  // insertion sort: a handful of pairs
          const NeighborPair v = c[u];
          std::size_t w = u;
          for (; w > 0 && pair_less(v, c[w - 1]); --w) c[w] = c[w - 1];
          c[w] = v;
        }
      } else {
        std::sort(c, c + cnt, pair_less);
      }
      dst.insert(dst.end(), c, c + cnt);
    }
  };
  if (scratch.cand.size() < std::size_t(nt)) scratch.cand.resize(std::size_t(nt));
  if (nt == 1) {
    scan(0, n, out, scratch.cand[0]);
    return;
  }
  // Blocks of spheres taken by the threads as they come free, joined in block order: the list
  // does not depend on who scanned what. Each thread has its own candidate buffer.
  fill_in_blocks(nt, n, scratch.part, out,
                 [&](std::size_t lo, std::size_t hi, std::vector<NeighborPair>& dst) {
                   scan(lo, hi, dst, scratch.cand[std::size_t(omp_get_thread_num())]);
                 });
}

void NeighborList::build(const std::vector<Vec3>& x, const std::vector<double>& radius,
                         const PeriodicCell* cell, int threads) {
  find_pairs(x, radius, cell, 1.0, skin_m_, threads, pairs_, scratch_);
  x_build_ = x;
  translation_hint_ = Vec3::Zero();
  H_build_ = cell ? cell->H() : Mat3::Identity();
  H_build_inv_ = cell ? cell->H_inv() : Mat3::Identity();
  max_cutoff_m_ =
      radius.empty() ? 0 : 2.0 * *std::max_element(radius.begin(), radius.end()) + skin_m_;
  ++builds_;
  derive_affine_fit();
}

void NeighborList::derive_affine_fit() {
  affine_fit_ = false;
  const std::size_t n = x_build_.size();
  if (n < 4) return;
  Vec3 m = Vec3::Zero();
  for (const auto& x : x_build_) m += x;
  m /= double(n);
  Mat3 S = Mat3::Zero();
  for (const auto& x : x_build_) S += (x - m) * (x - m).transpose();
  // Coplanar or collinear centres: no unique fit, keep the translation-only tests.
  const Eigen::SelfAdjointEigenSolver<Mat3> eig(S, Eigen::EigenvaluesOnly);
  if (!(eig.eigenvalues()[0] > 1e-12 * eig.eigenvalues()[2])) return;
  xb_mean_ = m;
  xb_moment_inv_ = S.inverse();
  affine_fit_ = true;
}

bool NeighborList::needs_rebuild(const std::vector<Vec3>& x, const PeriodicCell* cell,
                                 int threads) {
  if (x.size() != x_build_.size()) return true;
  // A pair separation r = A·r_build + δ_j - δ_i with A = H·H_build⁻¹ the affine map of the cell
  // and δ the displacement relative to it, so |r| - |r_build| <= ||A - I||·|r_build| + 2·max|δ|.
  // Pairs first met beyond R_i + R_j + skin stay apart while ||A - I||·cutoff + 2·max|δ| < skin.
  Mat3 A = Mat3::Identity();
  double strain = 0;
  if (cell) {
    A = cell->H() * H_build_inv_;
    strain = (A - Mat3::Identity()).norm();  // Frobenius >= spectral norm
  }
  const double budget = skin_m_ - strain * max_cutoff_m_;
  if (budget <= 0) return true;
  // The bound only needs max |δ_j - δ_i| over pairs, which a common translation c of all
  // spheres leaves unchanged: 2·max|δ - c| bounds it for any c. First c = the hint, the centre
  // of the displacements' bounding box at the previous check (zero after a build), in the same
  // pass that finds the box; an agglomerate in flight moves little in one step, so this pass
  // usually settles it. When it fails, c = the centre of the current box. Only min and max are
  // reduced: the answer does not depend on the order, hence not on the thread count. Periodic
  // cells keep c = 0: positions are wrapped at rebuilds only, and a rebuild every skin/2 of
  // drift keeps them near the cell.
  const std::ptrdiff_t n = std::ptrdiff_t(x.size());
  const int nt = threads_for_spheres(std::size_t(n), threads);
  auto delta = [&](std::ptrdiff_t p) -> Vec3 {
    return cell ? Vec3(x[p] - A * x_build_[p]) : Vec3(x[p] - x_build_[p]);
  };
  const double lim2 = 0.25 * budget * budget;
  double d2max = 0;
  if (cell) {  // no bounding box needed: the periodic test stops at max|δ|
#pragma omp parallel for num_threads(nt) if (nt > 1) schedule(static) reduction(max : d2max)
    for (std::ptrdiff_t p = 0; p < n; ++p) d2max = std::max(d2max, delta(p).squaredNorm());
    return d2max > lim2;
  }
  const Vec3 hint = translation_hint_;
  const Vec3* xp = x.data();
  const Vec3* xb = x_build_.data();
  OpenFirstPassSum sum;
#pragma omp declare reduction(first_pass:OpenFirstPassSum \
                              : omp_out.merge(omp_in)) initializer(omp_priv = OpenFirstPassSum{})
#pragma omp parallel for num_threads(nt) if (nt > 1) schedule(static) reduction(first_pass : sum)
  for (std::ptrdiff_t p = 0; p < n; ++p) sum.add(xp[p], xb[p], hint);
  return open_needs_rebuild(x, threads, sum.result());
}

bool NeighborList::needs_rebuild(const std::vector<Vec3>& x, int threads,
                                 const OpenFirstPass& first) {
  if (x.size() != x_build_.size()) return true;
  if (skin_m_ <= 0) return true;
  return open_needs_rebuild(x, threads, first);
}

bool NeighborList::open_needs_rebuild(const std::vector<Vec3>& x, int threads,
                                      const OpenFirstPass& first) {
  const std::ptrdiff_t n = std::ptrdiff_t(x.size());
  const int nt = threads_for_spheres(std::size_t(n), threads);
  const double lim2 = 0.25 * skin_m_ * skin_m_;
  const Vec3 c = 0.5 * (first.lo + first.hi);
  translation_hint_ = c;
  if (first.d2max <= lim2) return false;
  auto delta = [&](std::ptrdiff_t p) -> Vec3 { return x[p] - x_build_[p]; };

  // Then, in one parallel region (each thread over its static block of spheres):
  // 1. max|δ - c|² about the box centre c, and the sums of the affine fit δ = δ̄ + B·(x_build -
  //    x̄) + e (least squares; any B would be valid): r = (I + B)·r_build + e_j - e_i, so a pair
  //    first met beyond the cutoff stays apart while 2·max|e| < skin - ||B||·cutoff;
  // 2. if the translation test failed and the fit exists, max|e|² over the spheres.
  // The partial sums are added in thread order, after a barrier, by every thread alike.
  struct Sums {
    Vec3 d = Vec3::Zero();
    Mat3 dx = Mat3::Zero();
    double e2max = 0, a2max = 0;
  };
  std::vector<Sums> part(static_cast<std::size_t>(nt));
  bool rebuild = false;
#pragma omp parallel num_threads(nt) if (nt > 1)
  {
    const int t = omp_get_thread_num(), T = omp_get_num_threads();
    const std::ptrdiff_t p0 = n * t / T, p1 = n * (t + 1) / T;
    Sums s;
    for (std::ptrdiff_t p = p0; p < p1; ++p) {
      const Vec3 d = delta(p);
      s.e2max = std::max(s.e2max, (d - c).squaredNorm());
      if (affine_fit_) {
        s.d += d;
        s.dx += d * (x_build_[p] - xb_mean_).transpose();
      }
    }
    part[std::size_t(t)] = s;
#pragma omp barrier
    Sums tot;
    for (const auto& q : part) {
      tot.e2max = std::max(tot.e2max, q.e2max);
      tot.d += q.d;
      tot.dx += q.dx;
    }
    // Every thread reaches the same decision from the same sums.
    bool decided = true, answer = tot.e2max > lim2;
    Vec3 d_mean = Vec3::Zero();
    Mat3 B = Mat3::Zero();
    double budget_affine = 0;
    if (answer && affine_fit_) {
      d_mean = tot.d / double(n);
      B = tot.dx * xb_moment_inv_;  // Σ(x_b - x̄) = 0, so δ̄ drops out of the moment
      budget_affine = skin_m_ - B.norm() * max_cutoff_m_;  // Frobenius >= spectral
      decided = !(budget_affine > 0);                      // no budget left: rebuild
    }
    if (!decided) {
      double a2 = 0;
      for (std::ptrdiff_t p = p0; p < p1; ++p)
        a2 = std::max(a2, (delta(p) - d_mean - B * (x_build_[p] - xb_mean_)).squaredNorm());
      part[std::size_t(t)].a2max = a2;  // not a member the sums above read
#pragma omp barrier
      double a2max = 0;
      for (const auto& q : part) a2max = std::max(a2max, q.a2max);
      answer = a2max > 0.25 * budget_affine * budget_affine;
    }
    if (t == 0) rebuild = answer;  // the same on every thread
  }
  return rebuild;
}

}  // namespace pulvis::dem
