// Checkpoints: the safetensors reader (length, JSON header, tensor table, data ranges).
#include "engine/checkpoint.hpp"
#include "fuzz_util.hpp"

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  const auto file = epc::fuzz::write_file("model.safetensors", epc::fuzz::as_text(data, size));
  epc::fuzz::reads_or_rejects([&] { (void)epc::read_safetensors(file); });
  return 0;
}
