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

}  // namespace pulvis::dem
