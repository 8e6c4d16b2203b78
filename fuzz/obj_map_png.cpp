// KITTI 2015 obj_map (8- or 16-bit grey PNG of object ids).
#include "data/kitti_io.hpp"
#include "fuzz_util.hpp"

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  const auto file = epc::fuzz::write_file("obj_map.png", epc::fuzz::as_text(data, size));
  epc::fuzz::reads_or_rejects([&] { (void)epc::data::read_obj_map_png(file); });
  return 0;
}
