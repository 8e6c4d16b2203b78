// read_safetensors on hostile files: sizes declared far beyond the file are rejected before any
// allocation, with the file and the size in the message; header bytes are quoted escaped. Each
// file is written here from its bytes (the cases fuzzing and the issue's limits named).
#include <gtest/gtest.h>

#include <unistd.h>

#include <filesystem>
#include <fstream>
#include <string>

#include "engine/checkpoint.hpp"
#include "engine/error.hpp"

namespace epc {
namespace {

namespace fs = std::filesystem;

// An 8-byte little-endian length, the header text, then `data` bytes of zeros.
fs::path write_checkpoint(const std::string& name, const std::string& header, size_t data = 0) {
  const fs::path dir = fs::temp_directory_path() / ("epc-st-read-" + std::to_string(::getpid()));
  fs::create_directories(dir);
  const fs::path f = dir / name;
  std::string bytes(8, '\0');
  for (int i = 0; i < 8; ++i) bytes[size_t(i)] = char((header.size() >> (8 * i)) & 0xFF);
  bytes += header + std::string(data, '\0');
  std::ofstream(f, std::ios::binary | std::ios::trunc) << bytes;
  return f;
}

std::string error_of(const fs::path& f) {
  try {
    (void)read_safetensors(f);
  } catch (const Error& e) {
    return e.what();
  }
  ADD_FAILURE() << f << " was accepted";
  return {};
}

TEST(SafetensorsRead, ATensorOf2To40ElementsIsRejectedNamingFileAndSize) {
  const fs::path f = write_checkpoint(
      "huge.safetensors", R"({"w":{"dtype":"F32","shape":[1099511627776],"data_offsets":[0,4398046511104]}})", 16);
  const std::string msg = error_of(f);
  EXPECT_NE(msg.find(f.string()), std::string::npos) << msg;
  EXPECT_NE(msg.find("1099511627776 elements"), std::string::npos) << msg;
  EXPECT_NE(msg.find("16 data bytes"), std::string::npos) << msg;
}

TEST(SafetensorsRead, AShapeWhoseProductOverflowsIsRejected) {
  // 2^32 * 2^32 wraps to 0 in 64 bits: with the offsets [0, 0] it used to pass as an empty tensor.
  const fs::path f = write_checkpoint(
      "wrap.safetensors", R"({"w":{"dtype":"F32","shape":[4294967296,4294967296],"data_offsets":[0,0]}})");
  const std::string msg = error_of(f);
  EXPECT_NE(msg.find(f.string()), std::string::npos) << msg;
  EXPECT_NE(msg.find("a size of 2^63 or more"), std::string::npos) << msg;
}

TEST(SafetensorsRead, ADimensionBeyondInt64IsAnErrorNamingTheFile) {
  const fs::path f = write_checkpoint(
      "dim.safetensors", R"({"w":{"dtype":"F32","shape":[0,18446744073709551615],"data_offsets":[0,0]}})");
  const std::string msg = error_of(f);
  EXPECT_NE(msg.find(f.string()), std::string::npos) << msg;
  EXPECT_NE(msg.find("a size of 2^63 or more"), std::string::npos) << msg;
}

TEST(SafetensorsRead, HeaderBytesAreQuotedEscaped) {
  // A tensor name with an escape sequence and a C1 control, as JSON \u escapes decode them.
  const fs::path f = write_checkpoint("name.safetensors", R"({"a\u001b[31m\u0085":{"dtype":"F16"}})");
  const std::string msg = error_of(f);
  EXPECT_NE(msg.find("tensor 'a\\x1b[31m\\xc2\\x85'"), std::string::npos) << msg;
  EXPECT_EQ(msg.find('\x1b'), std::string::npos) << msg;
}

TEST(SafetensorsRead, DeeplyNestedHeaderValuesAreDescribedNotDumped) {
  const fs::path f = write_checkpoint(
      "nested.safetensors", R"({"w":{"dtype":)" + std::string(5000, '[') + std::string(5000, ']') +
                                R"(,"shape":[1],"data_offsets":[0,4]}})", 4);
  const std::string msg = error_of(f);
  EXPECT_NE(msg.find("has dtype a JSON array of 1 entries"), std::string::npos) << msg;
}

}  // namespace
}  // namespace epc
