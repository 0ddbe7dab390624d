#pragma once
// Linked-cell neighbour search with a Verlet skin (half list, each pair once). In a periodic
// cell the bins are laid out in fractional coordinates of H, so a sheared or compressed cell is
// searched exactly (Lees-Edwards through the deformed cell); PeriodicCell::reduce keeps H
// compact at large strain.
#include <algorithm>
#include <array>
#include <cmath>
#include <cstddef>
#include <cstdint>
#include <vector>

#include "dem/periodic_cell.hpp"
#include "dem/vec3.hpp"

namespace pulvis::dem {

struct NeighborPair {
  std::int32_t i, j;  ///< i < j
  Vec3i k;            ///< image offset of j (shift = H·k); zero without a cell
};

/// All pairs with |x_j - x_i + H·k| < factor·(R_i + R_j) + extra_m, sorted by (i, j, k).
/// Without a cell (nullptr) the search is open (bins over the bounding box).
/// Periodic: positions must lie inside the cell within a small tolerance (wrapped).
/// `threads` OpenMP threads share the spheres; the result does not depend on their number.
std::vector<NeighborPair> find_pairs(const std::vector<Vec3>& x, const std::vector<double>& radius,
                                     const PeriodicCell* cell, double factor, double extra_m,
                                     int threads = 1);
/// Buffers find_pairs reuses from call to call (no allocation, no page faults per rebuild).
struct PairSearchScratch {
  std::vector<Vec3i> wrap;
  std::vector<std::array<int, 3>> bin_of;
  std::vector<std::uint32_t> start, order, fill;
  std::vector<std::vector<NeighborPair>> part;  // per block (fill_in_blocks)
  std::vector<std::uint32_t> bin_index;         // per sphere: its bin
  struct Binned {                               // a sphere in bin order
    Vec3 x;
    double r;
  };
  std::vector<Binned> binned;
  std::vector<std::vector<NeighborPair>> cand;  // per thread: one sphere's candidates
};
/// The same into `out` (overwritten; its capacity is kept).
void find_pairs(const std::vector<Vec3>& x, const std::vector<double>& radius,
                const PeriodicCell* cell, double factor, double extra_m, int threads,
                std::vector<NeighborPair>& out, PairSearchScratch& scratch);

class NeighborList {
 public:
  explicit NeighborList(double skin_m = 0) : skin_m_(skin_m) {}
  double skin_m() const { return skin_m_; }
  void set_skin(double skin_m) { skin_m_ = skin_m; }

  /// Pairs within R_i + R_j + skin; records the build state for needs_rebuild.
  void build(const std::vector<Vec3>& x, const std::vector<double>& radius,
             const PeriodicCell* cell, int threads = 1);
  const std::vector<NeighborPair>& pairs() const { return pairs_; }

  /// True when some pair may have come within contact unseen since the build: twice the largest
  /// displacement relative to an affine motion, plus the strain of that motion times the cutoff,
  /// exceeds the skin. The affine motion is the cell's in a periodic scene and, in an open
  /// scene, the least-squares fit of the displacements (a flying, spreading agglomerate moves
  /// nearly affinely); see neighbor_list.cpp.
  /// Remembers the centre of the displacements' bounding box as the translation to try first at
  /// the next check (open scenes), so it is not const; the answer does not depend on the hint.
  bool needs_rebuild(const std::vector<Vec3>& x, const PeriodicCell* cell, int threads = 1);

  /// The first pass of needs_rebuild in an open scene, which whoever moves the spheres can
  /// compute on the way (Simulation does, in its integration): over all spheres p, the largest
  /// |x_p - x_build_p - translation_hint()|² and the bounding box [lo, hi] of x_p - x_build_p.
  struct OpenFirstPass {
    double d2max = 0;
    Vec3 lo = Vec3::Zero(), hi = Vec3::Zero();
  };
  /// The sums of that pass, sphere by sphere (add) and over blocks of spheres (merge: max and
  /// min only, so the result does not depend on the blocks or their order).
  struct OpenFirstPassSum {
    double d2max = 0, lx = HUGE_VAL, ly = HUGE_VAL, lz = HUGE_VAL, hx = -HUGE_VAL, hy = -HUGE_VAL,
           hz = -HUGE_VAL;
    /// Sphere at x, at x_build when the list was built; hint = translation_hint().
    void add(const Vec3& x, const Vec3& x_build, const Vec3& hint) {
      // Scalars, not Vec3 min/max: the loops that call this stay in registers and vectorise.
      const double dx = x[0] - x_build[0], dy = x[1] - x_build[1], dz = x[2] - x_build[2];
      const double ex = dx - hint[0], ey = dy - hint[1], ez = dz - hint[2];
      d2max = std::max(d2max, ex * ex + ey * ey + ez * ez);
      lx = std::min(lx, dx);
      ly = std::min(ly, dy);
      lz = std::min(lz, dz);
      hx = std::max(hx, dx);
      hy = std::max(hy, dy);
      hz = std::max(hz, dz);
    }
    void merge(const OpenFirstPassSum& o) {
      d2max = std::max(d2max, o.d2max);
      lx = std::min(lx, o.lx);
      ly = std::min(ly, o.ly);
      lz = std::min(lz, o.lz);
      hx = std::max(hx, o.hx);
      hy = std::max(hy, o.hy);
      hz = std::max(hz, o.hz);
    }
    OpenFirstPass result() const { return {d2max, Vec3(lx, ly, lz), Vec3(hx, hy, hz)}; }
  };
  /// needs_rebuild with that pass supplied for these x (open scenes; same answer, same hint).
  bool needs_rebuild(const std::vector<Vec3>& x, int threads, const OpenFirstPass& first);
  const std::vector<Vec3>& x_build() const { return x_build_; }
  const Vec3& translation_hint() const { return translation_hint_; }
  std::size_t builds() const { return builds_; }

  /// Everything build() records, for exact checkpoints (dem/checkpoint.cpp).
  struct State {
    double skin_m = 0;
    std::vector<NeighborPair> pairs;
    std::vector<Vec3> x_build;
    Mat3 H_build = Mat3::Identity(), H_build_inv = Mat3::Identity();
    double max_cutoff_m = 0;
    std::size_t builds = 0;
    Vec3 translation_hint = Vec3::Zero();
  };
  State state() const {
    return {skin_m_,      pairs_,        x_build_, H_build_,
            H_build_inv_, max_cutoff_m_, builds_,  translation_hint_};
  }
  void restore(State s) {
    skin_m_ = s.skin_m;
    pairs_ = std::move(s.pairs);
    x_build_ = std::move(s.x_build);
    H_build_ = s.H_build;
    H_build_inv_ = s.H_build_inv;
    max_cutoff_m_ = s.max_cutoff_m;
    builds_ = s.builds;
    translation_hint_ = s.translation_hint;
    derive_affine_fit();
  }

 private:
  /// Open scenes: the centroid and inverse second moment of x_build for the affine fit of the
  /// displacements in needs_rebuild (none when the centres are coplanar or fewer than 4).
  void derive_affine_fit();
  /// needs_rebuild of an open scene after its first pass (see needs_rebuild in the .cpp).
  bool open_needs_rebuild(const std::vector<Vec3>& x, int threads, const OpenFirstPass& first);

  double skin_m_;
  std::vector<NeighborPair> pairs_;
  PairSearchScratch scratch_;
  std::vector<Vec3> x_build_;
  Mat3 H_build_inv_ = Mat3::Identity();
  Mat3 H_build_ = Mat3::Identity();
  double max_cutoff_m_ = 0;
  std::size_t builds_ = 0;
  Vec3 xb_mean_ = Vec3::Zero();
  Mat3 xb_moment_inv_ = Mat3::Zero();
  bool affine_fit_ = false;
  Vec3 translation_hint_ = Vec3::Zero();  // open scenes: see needs_rebuild
};

}  // namespace pulvis::dem
