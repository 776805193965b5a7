#include "colmap_bridge/image_io.h"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <stdexcept>
#include <string>
#include <vector>

#include <opencv2/core.hpp>
#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>

#include "colmap_bridge/errors.h"
#include "colmap_bridge/file_utils.h"

namespace wtmvs::bridge {

namespace {

RgbImage FromMat(const cv::Mat& rgb32f) {
  RgbImage image;
  image.width = rgb32f.cols;
  image.height = rgb32f.rows;
  image.data.resize(static_cast<size_t>(3) * image.width * image.height);
  std::vector<cv::Mat> planes(3);
  for (int c = 0; c < 3; ++c) {
    planes[c] = cv::Mat(image.height, image.width, CV_32F,
                        image.data.data() + static_cast<size_t>(c) * image.width * image.height);
  }
  cv::split(rgb32f, planes);
  return image;
}

cv::Mat ToMat(const RgbImage& image) {
  std::vector<cv::Mat> planes(3);
  for (int c = 0; c < 3; ++c) {
    planes[c] = cv::Mat(image.height, image.width, CV_32F,
                        const_cast<float*>(image.data.data()) +
                            static_cast<size_t>(c) * image.width * image.height);
  }
  cv::Mat rgb;
  cv::merge(planes, rgb);
  return rgb;
}

// The 8-bit BGR image OpenCV encodes (values clamped to [0, 1] first by the
// conversion's saturation).
cv::Mat ToBgr8(const RgbImage& image) {
  cv::Mat bgr, out;
  cv::cvtColor(ToMat(image), bgr, cv::COLOR_RGB2BGR);
  bgr.convertTo(out, CV_8UC3, 255.0);
  return out;
}

}  // namespace

RgbImage ReadRgbImage(const std::string& path) {
  if (!FileExists(path)) ThrowInputError(path, "image file does not exist");
  cv::Mat raw = cv::imread(path, cv::IMREAD_UNCHANGED);
  if (raw.empty()) ThrowInputError(path, "image file cannot be decoded (corrupt or unsupported)");
  double scale = 1.0;
  switch (raw.depth()) {
    case CV_8U: scale = 1.0 / 255.0; break;
    case CV_16U: scale = 1.0 / 65535.0; break;
    case CV_32F: scale = 1.0; break;
    default: ThrowInputError(path, "unsupported pixel type (need 8 or 16 bit, or float)");
  }
  cv::Mat bgr;
  switch (raw.channels()) {
    case 1: cv::cvtColor(raw, bgr, cv::COLOR_GRAY2BGR); break;
    case 3: bgr = raw; break;
    case 4: cv::cvtColor(raw, bgr, cv::COLOR_BGRA2BGR); break;
    default: ThrowInputError(path, Str("unsupported channel count ", raw.channels()));
  }
  cv::Mat rgb;
  cv::cvtColor(bgr, rgb, cv::COLOR_BGR2RGB);
  rgb.convertTo(rgb, CV_32FC3, scale);
  return FromMat(rgb);
}

namespace {

// Encodes an 8-bit BGR image by the extension of `path` (PNG without one)
// and writes it atomically.
void WriteEncoded(const std::string& path, const cv::Mat& bgr8) {
  const size_t dot = path.find_last_of('.');
  const std::string ext = dot == std::string::npos ? ".png" : path.substr(dot);
  std::vector<uchar> bytes;
  if (!cv::imencode(ext, bgr8, bytes)) ThrowInputError(path, "cannot encode image (unknown extension?)");
  WriteFileAtomically(path, [&](std::ostream& stream) {
    stream.write(reinterpret_cast<const char*>(bytes.data()), static_cast<std::streamsize>(bytes.size()));
  });
}

}  // namespace

void WriteRgbImage(const std::string& path, const RgbImage& image) { WriteEncoded(path, ToBgr8(image)); }

namespace {

// Turbo-coloured first channel of `map` over [lo, hi]; black where `map` <= 0
// if black_invalid.
cv::Mat ColourMap(const Mat& map, double lo, double hi, bool black_invalid) {
  const double span = hi > lo ? hi - lo : 1.0;
  cv::Mat grey(map.height, map.width, CV_8U), invalid(map.height, map.width, CV_8U);
  for (int r = 0; r < map.height; ++r) {
    for (int c = 0; c < map.width; ++c) {
      const float v = map.At(r, c);
      invalid.at<uchar>(r, c) = black_invalid && !(v > 0);
      grey.at<uchar>(r, c) = static_cast<uchar>(std::lround(255 * std::clamp((v - lo) / span, 0.0, 1.0)));
    }
  }
  cv::Mat colour;
  cv::applyColorMap(grey, colour, cv::COLORMAP_TURBO);
  colour.setTo(cv::Scalar(0, 0, 0), invalid);
  return colour;
}

// A width x 30 strip: a turbo bar with the values at its ends.
cv::Mat ColourBar(int width, double lo, double hi, int precision) {
  cv::Mat strip(30, width, CV_8UC3, cv::Scalar(255, 255, 255));
  cv::Mat ramp(1, width, CV_8U);
  for (int c = 0; c < width; ++c) ramp.at<uchar>(0, c) = static_cast<uchar>(255 * c / std::max(1, width - 1));
  cv::Mat bar;
  cv::applyColorMap(ramp, bar, cv::COLORMAP_TURBO);
  cv::resize(bar, bar, cv::Size(width, 10), 0, 0, cv::INTER_NEAREST);
  bar.copyTo(strip(cv::Rect(0, 0, width, 10)));
  auto label = [&](double v) {
    char text[32];
    std::snprintf(text, sizeof(text), "%.*f", precision, v);
    return std::string(text);
  };
  const std::string right = label(hi);
  int baseline = 0;
  const cv::Size size = cv::getTextSize(right, cv::FONT_HERSHEY_SIMPLEX, 0.4, 1, &baseline);
  cv::putText(strip, label(lo), cv::Point(1, 25), cv::FONT_HERSHEY_SIMPLEX, 0.4, cv::Scalar(0, 0, 0), 1, cv::LINE_AA);
  cv::putText(strip, right, cv::Point(std::max(0, width - size.width - 1), 25), cv::FONT_HERSHEY_SIMPLEX, 0.4,
              cv::Scalar(0, 0, 0), 1, cv::LINE_AA);
  return strip;
}

}  // namespace

void WriteDepthPreviewPanel(const std::string& path, const RgbImage& image, const Mat& depth,
                            const Mat& confidence) {
  const int w = depth.width, h = depth.height;
  std::vector<float> valid;
  for (const float v : depth.data) {
    if (v > 0) valid.push_back(v);
  }
  double lo = 0, hi = 1;
  if (!valid.empty()) {
    std::sort(valid.begin(), valid.end());
    lo = valid[static_cast<size_t>(0.02 * (valid.size() - 1))];
    hi = valid[static_cast<size_t>(0.98 * (valid.size() - 1))];
  }
  const cv::Mat photo = ToBgr8(ResizeRgbImage(image, w, h));
  const int precision = hi - lo >= 10 ? 1 : (hi - lo >= 1 ? 2 : 3);
  cv::Mat depth_panel, confidence_panel, image_panel;
  cv::vconcat(ColourMap(depth, lo, hi, true), ColourBar(w, lo, hi, precision), depth_panel);
  cv::vconcat(ColourMap(confidence, 0.0, 1.0, false), ColourBar(w, 0.0, 1.0, 1), confidence_panel);
  cv::vconcat(photo, cv::Mat(30, w, CV_8UC3, cv::Scalar(255, 255, 255)), image_panel);
  const cv::Mat gap(h + 30, 4, CV_8UC3, cv::Scalar(255, 255, 255));
  cv::Mat panel;
  cv::hconcat(std::vector<cv::Mat>{image_panel, gap, depth_panel, gap, confidence_panel}, panel);
  WriteEncoded(path, panel);
}

RgbImage JpegRoundTrip(const RgbImage& image, int quality) {
  CheckOption(quality >= 1 && quality <= 100, Str("JPEG quality must be in [1, 100], got ", quality));
  std::vector<uchar> bytes;
  cv::imencode(".jpg", ToBgr8(image), bytes, {cv::IMWRITE_JPEG_QUALITY, quality});
  cv::Mat decoded = cv::imdecode(bytes, cv::IMREAD_COLOR), rgb;
  cv::cvtColor(decoded, rgb, cv::COLOR_BGR2RGB);
  rgb.convertTo(rgb, CV_32FC3, 1.0 / 255.0);
  return FromMat(rgb);
}

RgbImage ResizeRgbImage(const RgbImage& image, int new_width, int new_height) {
  if (new_width == image.width && new_height == image.height) return image;
  const bool shrink = new_width <= image.width && new_height <= image.height;
  cv::Mat resized;
  cv::resize(ToMat(image), resized, cv::Size(new_width, new_height), 0, 0,
             shrink ? cv::INTER_AREA : cv::INTER_LINEAR);
  return FromMat(resized);
}

void NetworkSizeOptions::Check() const {
  CheckOption(size_multiple >= 1, Str("size_multiple must be >= 1, got ", size_multiple));
  CheckOption(max_image_size <= 0 || max_image_size >= size_multiple,
              Str("max_image_size (", max_image_size, ") must be at least size_multiple (", size_multiple, ")"));
}

void ComputeNetworkSize(int width, int height, const NetworkSizeOptions& options,
                        int* new_width, int* new_height) {
  options.Check();
  double scale = 1.0;
  if (options.max_image_size > 0 && std::max(width, height) > options.max_image_size) {
    scale = static_cast<double>(options.max_image_size) / std::max(width, height);
  }
  auto round_to = [&](double v, int limit) {
    const int m = options.size_multiple;
    int r = static_cast<int>(std::lround(v / m)) * m;
    // Never exceed the scaled size limit when a cap is given.
    if (options.max_image_size > 0 && r > limit) r -= m;
    return std::max(m, r);
  };
  const int limit = options.max_image_size > 0 ? options.max_image_size : 1 << 30;
  *new_width = round_to(width * scale, limit);
  *new_height = round_to(height * scale, limit);
}

NetworkInput LoadNetworkInput(const std::string& path, const MvsCamera& camera,
                              const NetworkSizeOptions& options) {
  RgbImage image = ReadRgbImage(path);
  if (image.width != camera.width || image.height != camera.height) {
    ThrowInputError(path, Str("image is ", image.width, "x", image.height,
                              " but its camera in the sparse model is ", camera.width, "x",
                              camera.height));
  }
  int w = 0, h = 0;
  ComputeNetworkSize(image.width, image.height, options, &w, &h);
  NetworkInput input;
  input.image = ResizeRgbImage(image, w, h);
  input.camera = camera.Rescaled(w, h);
  return input;
}

}  // namespace wtmvs::bridge
