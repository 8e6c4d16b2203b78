// Colour images: the header-only size read of indexing time, then the full decode to RGB.
#include "data/kitti_io.hpp"
#include "fuzz_util.hpp"

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  const auto file = epc::fuzz::write_file("image.png", epc::fuzz::as_text(data, size));
  epc::fuzz::reads_or_rejects([&] { (void)epc::data::read_png_size(file); });
  epc::fuzz::reads_or_rejects([&] { (void)epc::data::read_image_rgb(file); });
  return 0;
}
