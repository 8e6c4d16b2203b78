// Training configs: YAML with `base:` chains, read strictly into a TrainConfig. The input holds
// up to three files (kPartSeparator between them), a.yaml, b.yaml and c.yaml in one folder, so
// that `base: b.yaml` (or a.yaml, a cycle) chains them; a.yaml is read.
#include "fuzz_util.hpp"
#include "train/config.hpp"

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  const auto parts = epc::fuzz::split_parts(epc::fuzz::as_text(data, size), 3);
  static const char* const kNames[] = {"a.yaml", "b.yaml", "c.yaml"};
  std::filesystem::path first;
  for (size_t i = 0; i < 3; ++i) {
    const auto p = epc::fuzz::scratch_dir() / kNames[i];
    if (i < parts.size()) epc::fuzz::write_file(kNames[i], parts[i]);
    else std::filesystem::remove(p);
    if (i == 0) first = p;
  }
  epc::fuzz::reads_or_rejects([&] { (void)epc::train::read_config(first); });
  return 0;
}
