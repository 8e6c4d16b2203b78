// JPEG colour images (libjpeg-turbo through data/jpeg_codec.cpp).
#include "data/kitti_io.hpp"
#include "fuzz_util.hpp"

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  const auto file = epc::fuzz::write_file("image.jpg", epc::fuzz::as_text(data, size));
  epc::fuzz::reads_or_rejects([&] { (void)epc::data::read_image_rgb(file); });
  return 0;
}
