// An RGBA8 image, rows top to bottom, and the overlays drawn on it (text, colour bar, scale bar).
#pragma once

#include <array>
#include <cstdint>
#include <string>
#include <vector>

namespace gd {

using Rgba = std::array<std::uint8_t, 4>;

struct Image {
  int width = 0, height = 0;
  std::vector<std::uint8_t> pixels;  // (height x width x 4), row 0 at the top

  Image() = default;
  Image(int w, int h, Rgba fill = {0, 0, 0, 255}) : width(w), height(h), pixels(std::size_t(w) * h * 4) {
    for (std::size_t k = 0; k < pixels.size(); k += 4)
      for (int c = 0; c < 4; ++c)
        pixels[k + c] = fill[c];
  }
  Rgba at(int x, int y) const {
    const std::size_t k = (std::size_t(y) * width + x) * 4;
    return {pixels[k], pixels[k + 1], pixels[k + 2], pixels[k + 3]};
  }
  void set(int x, int y, Rgba c) {
    if (x < 0 || y < 0 || x >= width || y >= height) return;
    const std::size_t k = (std::size_t(y) * width + x) * 4;
    for (int i = 0; i < 4; ++i)
      pixels[k + i] = c[i];
  }
  void fillRect(int x0, int y0, int w, int h, Rgba c) {
    for (int y = y0; y < y0 + h; ++y)
      for (int x = x0; x < x0 + w; ++x)
        set(x, y, c);
  }
};

// Text with the built-in 5x7 bitmap font (digits, letters, . - + / = > ( ) and space), `scale` pixels per
// font pixel; (x, y) is the top-left corner. Returns the width drawn.
int drawText(Image& img, int x, int y, const std::string& text, Rgba color, int scale = 2);
int textWidth(const std::string& text, int scale = 2);

}  // namespace gd
