// Re-ordering of per-item arrays: the one way grains, their skin paths and contact rows are permuted or
// compacted.
#pragma once

#include <cstdint>
#include <vector>

namespace gd {

// b[k] = a[order[k]]: new item k takes old item order[k] (order may be shorter than a: a compaction). b has
// storage for `spare` more items.
template <class T>
std::vector<T> permuted(const std::vector<T>& a, const std::vector<std::uint32_t>& order,
                        std::size_t spare = 0) {
  std::vector<T> b;
  b.reserve(order.size() + spare);
  for (const std::uint32_t k : order)
    b.push_back(a[k]);
  return b;
}

}  // namespace gd
