#include "core/grains.hpp"

#include "core/permute.hpp"

namespace gd {

void Grains::permute(const std::vector<std::uint32_t>& order) {
  forEachArray([&order](auto& a) { a = permuted(a, order, 1); });
}

void Grains::compact(const std::vector<char>& keep) {
  forEachArray([&keep](auto& a) {
    std::size_t out = 0;
    for (std::size_t i = 0; i < a.size(); ++i)
      if (keep[i]) a[out++] = a[i];
    a.resize(out);  // shrinks: the spare storage stays
  });
}

}  // namespace gd
