// PNG writing and reading through OpenCV's codecs, with RGB <-> BGR conversion and atomic writes.
#include "renderers/color/png_io.hpp"

#include <opencv2/core.hpp>
#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>

#include "engine/core/atomic_file.hpp"
#include "engine/core/error.hpp"

namespace td::render {

void writePng(const std::string& path, const Image8& image) {
  const int c = image.channels;
  if (image.width <= 0 || image.height <= 0 || (c != 1 && c != 3 && c != 4) ||
      image.pixels.size() != static_cast<size_t>(image.width) * image.height * c) {
    throw td::engine::Error("writePng(" + path + "): image is " + std::to_string(image.width) +
                            "x" + std::to_string(image.height) + "x" + std::to_string(c) +
                            " with " + std::to_string(image.pixels.size()) + " bytes");
  }
  const cv::Mat view(image.height, image.width, CV_8UC(c),
                     const_cast<uint8_t*>(image.pixels.data()));
  cv::Mat bgr;
  if (c == 3)
    cv::cvtColor(view, bgr, cv::COLOR_RGB2BGR);
  else if (c == 4)
    cv::cvtColor(view, bgr, cv::COLOR_RGBA2BGRA);
  else
    bgr = view;
  std::vector<uchar> bytes;
  if (!cv::imencode(".png", bgr, bytes)) throw td::engine::InputError(path, "PNG encoding failed");
  td::engine::writeFileAtomic(path, std::string(bytes.begin(), bytes.end()));
}

Image8 readPng(const std::string& path, int channels) {
  if (channels != 3 && channels != 4) {
    throw td::engine::Error("readPng(" + path + "): channels must be 3 or 4");
  }
  const std::string bytes = td::engine::readFile(path);
  const cv::Mat raw(1, static_cast<int>(bytes.size()), CV_8UC1, const_cast<char*>(bytes.data()));
  const cv::Mat bgr = cv::imdecode(raw, channels == 4 ? cv::IMREAD_UNCHANGED : cv::IMREAD_COLOR);
  if (bgr.empty()) throw td::engine::InputError(path, "not a readable image");
  cv::Mat rgb;
  if (channels == 3) {
    cv::cvtColor(bgr, rgb, bgr.channels() == 4 ? cv::COLOR_BGRA2RGB : cv::COLOR_BGR2RGB);
  } else if (bgr.channels() == 4) {
    cv::cvtColor(bgr, rgb, cv::COLOR_BGRA2RGBA);
  } else if (bgr.channels() == 3) {
    cv::cvtColor(bgr, rgb, cv::COLOR_BGR2RGBA);
  } else {
    cv::cvtColor(bgr, rgb, cv::COLOR_GRAY2RGBA);
  }
  if (rgb.depth() != CV_8U) throw td::engine::InputError(path, "not an 8-bit image");
  Image8 out;
  out.width = rgb.cols;
  out.height = rgb.rows;
  out.channels = channels;
  out.pixels.assign(rgb.data, rgb.data + rgb.total() * rgb.elemSize());
  return out;
}

}  // namespace td::render
