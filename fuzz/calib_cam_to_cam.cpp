// calib_cam_to_cam.txt: the reader, then what the datasets ask of it.
#include "data/calibration.hpp"
#include "fuzz_util.hpp"

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  const auto file = epc::fuzz::write_file("calib_cam_to_cam.txt", epc::fuzz::as_text(data, size));
  epc::fuzz::reads_or_rejects([&] {
    const epc::data::CamToCamCalib c = epc::data::read_calib_cam_to_cam(file);
    (void)c.stereo_baseline();
    (void)c.S_rect(2);
    (void)c.intrinsics(3);
  });
  return 0;
}
