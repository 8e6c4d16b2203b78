// KITTI raw split files (both line formats), strict and skipping malformed lines.
#include "data/datasets.hpp"
#include "fuzz_util.hpp"

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  const auto file = epc::fuzz::write_file("split.txt", epc::fuzz::as_text(data, size));
  epc::fuzz::reads_or_rejects([&] { (void)epc::data::read_kitti_split(file); });
  epc::fuzz::reads_or_rejects([&] {
    epc::data::SkipLog log;
    (void)epc::data::read_kitti_split(file, true, &log);
  });
  return 0;
}
