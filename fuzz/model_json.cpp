// The model configuration a checkpoint carries (metadata "epc.model", JSON): the input is that
// JSON text, stored in an otherwise valid checkpoint without tensors, read by read_model_config.
#include <nlohmann/json.hpp>

#include "fuzz_util.hpp"
#include "nets/model.hpp"

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  const std::string text(epc::fuzz::as_text(data, size));
  // A JSON header can carry only valid UTF-8; other bytes would stop at the safetensors
  // reader instead of reaching the model config.
  const std::string header = nlohmann::json{{"__metadata__", {{epc::nets::kModelMetadataKey, text}}}}.dump(
      -1, ' ', false, nlohmann::json::error_handler_t::replace);
  std::string file_bytes(8, '\0');
  for (int i = 0; i < 8; ++i) file_bytes[size_t(i)] = char((uint64_t(header.size()) >> (8 * i)) & 0xFF);
  file_bytes += header;
  const auto file = epc::fuzz::write_file("model.safetensors", file_bytes);
  epc::fuzz::reads_or_rejects([&] { (void)epc::nets::read_model_config(file); });
  return 0;
}
