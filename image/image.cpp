// The EXR and PNG writers, through OpenImageIO.
#include "image/image.h"

#include <OpenImageIO/imageio.h>
#include <algorithm>
#include <cmath>
#include <stdexcept>

namespace relief::image {
namespace {

// The sRGB transfer function (IEC 61966-2-1): linear below the knee, a
// 1/2.4 power above it.
constexpr double kSrgbLinearKnee = 0.0031308;
constexpr double kSrgbLinearSlope = 12.92;
constexpr double kSrgbScale = 1.055;
constexpr double kSrgbGamma = 2.4;
constexpr double kSrgbOffset = 0.055;
constexpr double kByteMax = 255;
constexpr int kPngChannels = 4;  ///< RGBA

/// A linear value in [0, 1] (clamped) as an 8-bit sRGB code.
unsigned char srgb_byte(double c) {
  c = std::clamp(c, 0.0, 1.0);
  c = c <= kSrgbLinearKnee ? kSrgbLinearSlope * c
                           : kSrgbScale * std::pow(c, 1 / kSrgbGamma) - kSrgbOffset;
  return static_cast<unsigned char>(std::lround(c * kByteMax));
}

/// RGB through srgb_byte, alpha linear: the PNG preview's bytes.
std::vector<unsigned char> tone_map(const Image& img) {
  std::vector<unsigned char> px(static_cast<std::size_t>(img.width) * img.height * kPngChannels);
  for (int y = 0; y < img.height; ++y)
    for (int x = 0; x < img.width; ++x) {
      const float* p = img.at(x, y);
      unsigned char* q = &px[(static_cast<std::size_t>(y) * img.width + x) * kPngChannels];
      for (int c = 0; c < 3; ++c) q[c] = srgb_byte(p[c]);
      q[3] = static_cast<unsigned char>(std::lround(std::clamp(double(p[3]), 0.0, 1.0) * kByteMax));
    }
  return px;
}

/// The nine channels with the err plane interleaved after them (a tenth
/// channel per pixel), for the writer.
std::vector<float> with_err(const Image& img) {
  const std::size_t n = static_cast<std::size_t>(img.width) * img.height;
  std::vector<float> px(n * (Image::kChannels + 1));
  for (std::size_t i = 0; i < n; ++i) {
    std::copy_n(&img.pixels[i * Image::kChannels], Image::kChannels,
                &px[i * (Image::kChannels + 1)]);
    px[i * (Image::kChannels + 1) + Image::kChannels] = img.err[i];
  }
  return px;
}

}  // namespace

void write_exr(const Image& img, const std::string& path) {
  auto out = OIIO::ImageOutput::create(path);
  if (!out) throw std::runtime_error("cannot create " + path + ": " + OIIO::geterror());
  std::vector<float> interleaved;
  const float* data = img.pixels.data();
  int channels = Image::kChannels;
  if (img.has_err()) {
    interleaved = with_err(img);
    data = interleaved.data();
    channels = Image::kChannels + 1;
  }
  OIIO::ImageSpec spec(img.width, img.height, channels, OIIO::TypeDesc::FLOAT);
  spec.channelnames = {"R", "G", "B", "A", "Z", "N.X", "N.Y", "N.Z", "cost"};
  if (img.has_err()) spec.channelnames.push_back("err");
  spec.alpha_channel = 3;
  spec.z_channel = 4;
  spec.attribute("compression", "zip");
  if (!out->open(path, spec))
    throw std::runtime_error("cannot write " + path + ": " + out->geterror());
  if (!out->write_image(OIIO::TypeDesc::FLOAT, data)) {
    throw std::runtime_error("cannot write " + path + ": " + out->geterror());
  }
  out->close();
}

void write_png(const Image& img, const std::string& path) {
  std::vector<unsigned char> px = tone_map(img);
  auto out = OIIO::ImageOutput::create(path);
  if (!out) throw std::runtime_error("cannot create " + path + ": " + OIIO::geterror());
  OIIO::ImageSpec spec(img.width, img.height, kPngChannels, OIIO::TypeDesc::UINT8);
  if (!out->open(path, spec) || !out->write_image(OIIO::TypeDesc::UINT8, px.data())) {
    throw std::runtime_error("cannot write " + path + ": " + out->geterror());
  }
  out->close();
}

}  // namespace relief::image
