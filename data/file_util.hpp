#pragma once
// Existence checks that never throw (a permission problem or a dangling link reads as "not
// there"; the caller's own error then names the path).
#include <filesystem>
#include <system_error>

namespace epc::data {

inline bool is_file(const std::filesystem::path& p) {
  std::error_code ec;
  return std::filesystem::is_regular_file(p, ec);
}

inline bool is_dir(const std::filesystem::path& p) {
  std::error_code ec;
  return std::filesystem::is_directory(p, ec);
}

}  // namespace epc::data
