// Object-benchmark calibration (calib/NNNNNN.txt: P0..P3, R0_rect, Tr_velo_to_cam, ...).
#include "data/calibration.hpp"
#include "fuzz_util.hpp"

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  const auto file = epc::fuzz::write_file("000000.txt", epc::fuzz::as_text(data, size));
  epc::fuzz::reads_or_rejects([&] {
    const epc::data::ObjectCalib c = epc::data::read_object_calib(file);
    (void)c.stereo_baseline();
    (void)c.intrinsics(2);
    (void)epc::data::velo_to_image(c, 2);
  });
  return 0;
}
