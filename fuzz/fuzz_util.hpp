#pragma once
// What every fuzz target shares: the readers take paths, so each input is written to a file in
// a folder of this process first; a reader may throw epc::Error and nothing else (any other
// exception escapes LLVMFuzzerTestOneInput and libFuzzer reports it as a crash).
#include <unistd.h>

#include <cstddef>
#include <cstdint>
#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <string>
#include <string_view>
#include <vector>

#include "engine/error.hpp"

namespace epc::fuzz {

// $TMPDIR/epc-fuzz-<pid>, made on first use, removed at exit.
inline const std::filesystem::path& scratch_dir() {
  static const std::filesystem::path dir = [] {
    const auto d = std::filesystem::temp_directory_path() / ("epc-fuzz-" + std::to_string(::getpid()));
    std::filesystem::create_directories(d);
    std::atexit([] { std::error_code ec; std::filesystem::remove_all(scratch_dir(), ec); });
    return d;
  }();
  return dir;
}

inline std::filesystem::path write_file(const std::string& name, std::string_view bytes) {
  const std::filesystem::path p = scratch_dir() / name;
  std::ofstream(p, std::ios::binary | std::ios::trunc).write(bytes.data(), std::streamsize(bytes.size()));
  return p;
}

inline std::string_view as_text(const uint8_t* data, size_t size) {
  return {reinterpret_cast<const char*>(data), size};
}

// Inputs that stand for several files hold them one after another, separated by this line.
constexpr std::string_view kPartSeparator = "\n%%%%\n";

// The first max_parts - 1 separators split; the last part keeps the rest.
inline std::vector<std::string_view> split_parts(std::string_view input, size_t max_parts) {
  std::vector<std::string_view> parts;
  while (parts.size() + 1 < max_parts) {
    const size_t at = input.find(kPartSeparator);
    if (at == std::string_view::npos) break;
    parts.push_back(input.substr(0, at));
    input.remove_prefix(at + kPartSeparator.size());
  }
  parts.push_back(input);
  return parts;
}

// Runs f, for which an epc::Error is the expected outcome of a bad input. The error must name
// the file (a path under scratch_dir()) and be printable UTF-8 (bytes of the file escaped); any
// other exception escapes to libFuzzer.
template <class F>
void reads_or_rejects(F&& f) {
  try {
    f();
  } catch (const epc::Error& e) {
    const std::string_view msg = e.what();
    if (msg.find(scratch_dir().string()) == std::string_view::npos) {
      std::fprintf(stderr, "error message does not name the file: %s\n", epc::printable(msg, 4096).c_str());
      std::abort();
    }
    std::string doubled;  // printable() keeps printable UTF-8 and doubles backslashes, nothing else
    for (const char c : msg) doubled += c == '\\' ? std::string("\\\\") : std::string(1, c);
    if (epc::printable(msg, msg.size()) != doubled) {
      std::fprintf(stderr, "error message holds raw bytes: %s\n", epc::printable(msg, 4096).c_str());
      std::abort();
    }
  }
}

}  // namespace epc::fuzz
