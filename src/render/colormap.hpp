// Colour scales: the discrete contact-number scale (0 pink, as the paper shows isolated grains, then 1 ... >=
// 6) and a perceptually uniform continuous map (viridis, interpolated from its key colours).
#pragma once

#include <algorithm>
#include <cmath>

#include "render/image.hpp"

namespace gd {

constexpr Rgba kIsolatedPink{255, 105, 180, 255};
constexpr Rgba kExcludedGrey{150, 150, 150, 255};

inline Rgba contactNumberColor(int c) {
  static const Rgba scale[7] = {kIsolatedPink,        {49, 54, 149, 255},   {69, 117, 180, 255},
                                {116, 173, 209, 255}, {254, 224, 144, 255}, {253, 174, 97, 255},
                                {215, 48, 39, 255}};
  return scale[std::clamp(c, 0, 6)];
}

// u in [0, 1].
inline Rgba viridis(double u) {
  static const double key[9][3] = {{68, 1, 84},    {71, 44, 122},  {59, 81, 139},
                                   {44, 113, 142}, {33, 144, 141}, {39, 173, 129},
                                   {92, 200, 99},  {170, 220, 50}, {253, 231, 37}};
  if (!(u >= 0.0)) u = 0.0;
  if (u > 1.0) u = 1.0;
  const double x = u * 8.0;
  const int k = std::min(7, int(x));
  const double f = x - k;
  Rgba c{0, 0, 0, 255};
  for (int i = 0; i < 3; ++i)
    c[i] = std::uint8_t(std::lround(key[k][i] + f * (key[k + 1][i] - key[k][i])));
  return c;
}

// Position of v on a linear or logarithmic scale between lo and hi.
inline double scalePosition(double v, double lo, double hi, bool logarithmic) {
  if (logarithmic) {
    if (!(v > 0.0) || !(lo > 0.0)) return 0.0;
    return (std::log(v) - std::log(lo)) / (std::log(hi) - std::log(lo));
  }
  return hi > lo ? (v - lo) / (hi - lo) : 0.0;
}

}  // namespace gd
