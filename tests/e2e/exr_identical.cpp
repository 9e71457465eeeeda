// exr_identical A.exr B.exr: exit 0 when both images have the same size,
// channel names and every float bit for bit (NaN payloads and the sign of
// zero included); 1 otherwise, naming the first difference; 2 on a read error.
// The farm's determinism contract is bitwise, so thresholds do not apply.
#include <OpenImageIO/imageio.h>

#include <cstdio>
#include <cstring>
#include <memory>
#include <string>
#include <vector>

namespace {

bool read(const char* path, OIIO::ImageSpec& spec, std::vector<float>& px) {
  auto in = OIIO::ImageInput::open(path);
  if (!in) {
    std::fprintf(stderr, "exr_identical: cannot read %s: %s\n", path, OIIO::geterror().c_str());
    return false;
  }
  spec = in->spec();
  px.resize(static_cast<std::size_t>(spec.width) * spec.height * spec.nchannels);
  bool ok = in->read_image(0, 0, 0, spec.nchannels, OIIO::TypeDesc::FLOAT, px.data());
  if (!ok) std::fprintf(stderr, "exr_identical: %s: %s\n", path, in->geterror().c_str());
  return ok;
}

}  // namespace

int main(int argc, char** argv) {
  if (argc != 3) {
    std::fprintf(stderr, "usage: exr_identical A.exr B.exr\n");
    return 2;
  }
  OIIO::ImageSpec a, b;
  std::vector<float> pa, pb;
  if (!read(argv[1], a, pa) || !read(argv[2], b, pb)) return 2;
  if (a.width != b.width || a.height != b.height || a.nchannels != b.nchannels) {
    std::printf("differ: %dx%dx%d vs %dx%dx%d\n", a.width, a.height, a.nchannels, b.width, b.height,
                b.nchannels);
    return 1;
  }
  for (int c = 0; c < a.nchannels; ++c) {
    if (a.channel_name(c) != b.channel_name(c)) {
      std::printf("differ: channel %d is %s vs %s\n", c, a.channel_name(c).c_str(),
                  b.channel_name(c).c_str());
      return 1;
    }
  }
  std::size_t diffs = 0, first = 0;
  for (std::size_t i = 0; i < pa.size(); ++i) {
    if (std::memcmp(&pa[i], &pb[i], sizeof(float)) != 0) {
      if (diffs++ == 0) first = i;
    }
  }
  if (diffs) {
    std::size_t px = first / a.nchannels;
    std::printf("differ: %zu values; first at pixel (%zu,%zu) channel %s: %.9g vs %.9g\n", diffs,
                px % a.width, px / a.width, a.channel_name(first % a.nchannels).c_str(), pa[first],
                pb[first]);
    return 1;
  }
  std::printf("identical: %dx%d, %d channels\n", a.width, a.height, a.nchannels);
  return 0;
}
