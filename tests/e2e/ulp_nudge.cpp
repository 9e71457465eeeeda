// ulp_nudge IN.exr OUT.exr: copies an EXR with one float moved by one ulp,
// so the e2e suite can show that exr_identical catches the smallest change.
#include <OpenImageIO/imageio.h>

#include <cmath>
#include <cstdio>
#include <vector>

int main(int argc, char** argv) {
  if (argc != 3) return 2;
  auto in = OIIO::ImageInput::open(argv[1]);
  if (!in) return 2;
  OIIO::ImageSpec spec = in->spec();
  std::vector<float> px(static_cast<std::size_t>(spec.width) * spec.height * spec.nchannels);
  if (!in->read_image(0, 0, 0, spec.nchannels, OIIO::TypeDesc::FLOAT, px.data())) return 2;
  in->close();
  float& v = px[px.size() / 2 / spec.nchannels * spec.nchannels];  // R of a middle pixel
  v = std::nextafter(v, 2.0f);
  spec.set_format(OIIO::TypeDesc::FLOAT);
  auto out = OIIO::ImageOutput::create(argv[2]);
  if (!out || !out->open(argv[2], spec) || !out->write_image(OIIO::TypeDesc::FLOAT, px.data()))
    return 2;
  out->close();
  return 0;
}
