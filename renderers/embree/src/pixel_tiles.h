// The passes' parallel loop: the image in square tiles handed out to the threads. A pass that
// reads neighbours (spatial reuse within a 32 px radius, reprojection) then works on a window of
// the G-buffer and reservoirs that stays in the core's cache, where whole rows (1280 px x 72 bytes
// of surface a pixel, and 65 rows of neighbours) do not. Pixels are independent (each has its own
// random streams), so the order changes no result.
#pragma once
#include <algorithm>
#include <cstdint>

namespace vr {

constexpr int kPixelTile = 32;

// fn(x, y) for every pixel; returns the sum of what fn returns (rays traced).
template <class PixelFn>
uint64_t forEachPixelTiled(int width, int height, PixelFn&& fn) {
  const int tilesX = (width + kPixelTile - 1) / kPixelTile, tilesY = (height + kPixelTile - 1) / kPixelTile;
  uint64_t total = 0;
#pragma omp parallel for schedule(dynamic, 1) reduction(+ : total)
  for (int t = 0; t < tilesX * tilesY; ++t) {
    const int x0 = (t % tilesX) * kPixelTile, y0 = (t / tilesX) * kPixelTile;
    const int x1 = std::min(width, x0 + kPixelTile), y1 = std::min(height, y0 + kPixelTile);
    for (int y = y0; y < y1; ++y)
      for (int x = x0; x < x1; ++x) total += fn(x, y);
  }
  return total;
}

// fn(x0, x1, y) for every tile's row segment [x0, x1) (at most kPixelTile pixels), in the same
// tiles: for passes that prepare a segment's pixels before running them.
template <class SegmentFn>
uint64_t forEachRowSegmentTiled(int width, int height, SegmentFn&& fn) {
  const int tilesX = (width + kPixelTile - 1) / kPixelTile, tilesY = (height + kPixelTile - 1) / kPixelTile;
  uint64_t total = 0;
#pragma omp parallel for schedule(dynamic, 1) reduction(+ : total)
  for (int t = 0; t < tilesX * tilesY; ++t) {
    const int x0 = (t % tilesX) * kPixelTile, y0 = (t / tilesX) * kPixelTile;
    const int x1 = std::min(width, x0 + kPixelTile), y1 = std::min(height, y0 + kPixelTile);
    for (int y = y0; y < y1; ++y) total += fn(x0, x1, y);
  }
  return total;
}

// fn(x0, x1, y) for every row's segments [x0, x1) of kPixelTile pixels, rows in order: for passes
// that read each pixel's own (or its reprojected, nearby) data only, which then streams.
template <class SegmentFn>
uint64_t forEachRowSegment(int width, int height, SegmentFn&& fn) {
  uint64_t total = 0;
#pragma omp parallel for schedule(dynamic, 4) reduction(+ : total)
  for (int y = 0; y < height; ++y)
    for (int x0 = 0; x0 < width; x0 += kPixelTile) total += fn(x0, std::min(width, x0 + kPixelTile), y);
  return total;
}

}  // namespace vr
