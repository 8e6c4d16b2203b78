// calib_velo_to_cam.txt (and calib_imu_to_velo.txt: the same R, T reader).
#include "data/calibration.hpp"
#include "fuzz_util.hpp"

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  const auto file = epc::fuzz::write_file("calib_velo_to_cam.txt", epc::fuzz::as_text(data, size));
  epc::fuzz::reads_or_rejects([&] { (void)epc::data::read_calib_rigid(file).matrix(); });
  return 0;
}
