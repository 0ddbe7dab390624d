#pragma once
// Work split in contiguous blocks that does not change results: block c of K over `count` items
// is [count·c/K, count·(c+1)/K), and a list built block by block is the same whoever built which
// block.
#include <omp.h>

#include <algorithm>
#include <cstddef>
#include <utility>
#include <vector>

namespace pulvis::dem {

/// Block c of K over `count` items: [count·c/K, count·(c+1)/K).
inline std::pair<std::size_t, std::size_t> block_range(std::size_t count, std::size_t c,
                                                       std::size_t K) {
  return {count * c / K, count * (c + 1) / K};
}

/// `out` = the concatenation, in block order, of what fill(lo, hi, dst) appends for the K = 8·nt
/// blocks of [0, count). nt threads take the blocks as they come free (a slower core takes
/// fewer), each into its own buffer of `parts` (kept between calls: no allocation once warm),
/// then copy them into place in parallel. fill's `dst` is a private vector holding that buffer.
template <class T, class Fill>
void fill_in_blocks(int nt, std::size_t count, std::vector<std::vector<T>>& parts,
                    std::vector<T>& out, Fill&& fill) {
  const std::size_t K = 8 * std::size_t(nt);
  parts.resize(K);
#pragma omp parallel num_threads(nt)
  {
#pragma omp for schedule(dynamic, 1)
    for (std::size_t c = 0; c < K; ++c) {
      // Filled through a private header: parts[c]'s sits in a cache line with its neighbours',
      // which other threads are filling (false sharing on every append otherwise).
      std::vector<T> mine;
      mine.swap(parts[c]);
      mine.clear();
      const auto [lo, hi] = block_range(count, c, K);
      fill(lo, hi, mine);
      mine.swap(parts[c]);
    }
#pragma omp single
    {
      std::size_t total = 0;
      for (const auto& pt : parts) total += pt.size();
      out.resize(total);
    }
#pragma omp for schedule(static)
    for (std::size_t c = 0; c < K; ++c) {
      std::size_t off = 0;
      for (std::size_t u = 0; u < c; ++u) off += parts[u].size();
      std::copy(parts[c].begin(), parts[c].end(), out.begin() + std::ptrdiff_t(off));
    }
  }
}

/// Stable compaction in blocks of [0, count): count(lo, hi) is how many items of [lo, hi) are
/// kept, resize(m) sizes the output to the total, and emit(lo, hi, d) writes the kept items of
/// [lo, hi) from output index d on (d: the number kept before lo). With nt > 1 the K = 8·nt
/// blocks are counted, then emitted, by the threads as they come free; with one thread it is
/// one block and no parallel region. The output does not depend on nt. `counts` is kept
/// between calls (no allocation once warm). Returns the number kept.
template <class Count, class Resize, class Emit>
std::size_t compact_in_blocks(int nt, std::size_t count, std::vector<std::size_t>& counts,
                              Count&& count_fn, Resize&& resize, Emit&& emit) {
  if (nt <= 1) {
    const std::size_t kept = count_fn(std::size_t(0), count);
    resize(kept);
    emit(std::size_t(0), count, std::size_t(0));
    return kept;
  }
  const std::size_t K = 8 * std::size_t(nt);
  counts.resize(K + 1);
#pragma omp parallel num_threads(nt)
  {
#pragma omp for schedule(dynamic, 1)
    for (std::size_t c = 0; c < K; ++c) {
      const auto [lo, hi] = block_range(count, c, K);
      counts[c + 1] = count_fn(lo, hi);
    }
#pragma omp single
    {
      counts[0] = 0;
      for (std::size_t c = 0; c < K; ++c) counts[c + 1] += counts[c];
      resize(counts[K]);
    }
#pragma omp for schedule(dynamic, 1)
    for (std::size_t c = 0; c < K; ++c) {
      const auto [lo, hi] = block_range(count, c, K);
      emit(lo, hi, counts[c]);
    }
  }
  return counts[K];
}

}  // namespace pulvis::dem
