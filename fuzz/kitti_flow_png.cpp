// KITTI optical flow maps (uint16 RGB PNG: u, v, valid).
#include "data/kitti_io.hpp"
#include "fuzz_util.hpp"

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  const auto file = epc::fuzz::write_file("flow.png", epc::fuzz::as_text(data, size));
  epc::fuzz::reads_or_rejects([&] { (void)epc::data::read_kitti_flow_png(file); });
  return 0;
}
