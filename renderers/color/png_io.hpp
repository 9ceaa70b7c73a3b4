// PNG writing and reading (OpenCV codecs) for RGB / RGBA / grey images stored top row first.
#pragma once
#include <cstdint>
#include <string>
#include <vector>

namespace td::render {

// An 8-bit image, row-major, top row first, `channels` interleaved bytes per pixel (1, 3 or 4).
struct Image8 {
  int width = 0, height = 0, channels = 3;
  std::vector<uint8_t> pixels;
};

// Encodes `image` as PNG and writes it atomically (temp name + rename). Channels are RGB(A) order.
// Throws td::engine::Error for a malformed image, InputError naming `path` when writing fails.
void writePng(const std::string& path, const Image8& image);

// Reads a PNG (or any format OpenCV decodes) as RGB (channels = 3) or RGBA (channels = 4).
// Throws td::engine::InputError naming `path` when it is missing or not an image.
Image8 readPng(const std::string& path, int channels = 3);

}  // namespace td::render
