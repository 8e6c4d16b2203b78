// engine/atomic_file.hpp: a file is replaced whole or not at all, a failed write names the file
// and leaves neither it changed nor a temporary behind, and only temporaries are cleaned.
#include <gtest/gtest.h>

#include <unistd.h>

#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <sstream>
#include <string>

#include "engine/atomic_file.hpp"
#include "engine/error.hpp"

namespace epc {
namespace {

namespace fs = std::filesystem;

fs::path temp_dir(const std::string& name) {
  const fs::path p = fs::temp_directory_path() / ("epc_test_atomic_" + name + "_" + std::to_string(::getpid()));
  fs::remove_all(p);
  fs::create_directories(p);
  return p;
}

std::string read_text(const fs::path& f) {
  std::ifstream in(f, std::ios::binary);
  std::stringstream s;
  s << in.rdbuf();
  return s.str();
}

void write(const fs::path& f, const std::string& a, const std::string& b) {
  write_file_atomically(f, {{a.data(), a.size()}, {b.data(), b.size()}});
}

TEST(AtomicFile, ReplacesTheFileWithTheConcatenatedParts) {
  const fs::path dir = temp_dir("replace"), f = dir / "a.bin";
  write(f, "old", "");
  write(f, "new ", std::string("con\0tent", 8));
  EXPECT_EQ(read_text(f), std::string("new con\0tent", 12));
  EXPECT_EQ(std::distance(fs::directory_iterator(dir), fs::directory_iterator()), 1);  // no temporary
  fs::remove_all(dir);
}

TEST(AtomicFile, AFailedWriteNamesTheFileAndChangesNothing) {
  const fs::path dir = temp_dir("fail"), f = dir / "a.bin";
  write(f, "old", "");
  setenv("EPC_TEST_FAIL_WRITE", "a.bin", 1);
  std::string message;
  try {
    write(f, "new", "er");
  } catch (const Error& e) {
    message = e.what();
  }
  unsetenv("EPC_TEST_FAIL_WRITE");
  EXPECT_EQ(message, f.string() + ": write failed: No space left on device");
  EXPECT_EQ(read_text(f), "old");
  EXPECT_EQ(std::distance(fs::directory_iterator(dir), fs::directory_iterator()), 1);
  // A folder that does not exist: the temporary cannot be created, and the message says where.
  try {
    write(dir / "missing" / "b.bin", "x", "");
    ADD_FAILURE() << "no error";
  } catch (const Error& e) {
    EXPECT_EQ(std::string(e.what()).rfind((dir / "missing" / "b.bin").string() + ": cannot create the temporary ", 0), 0u)
        << e.what();
  }
  fs::remove_all(dir);
}

TEST(AtomicFile, RemovesOnlyTheTemporariesOfKilledWrites) {
  const fs::path dir = temp_dir("stale");
  for (const char* name : {"step_00000004.safetensors.tmp.1234", "model.safetensors.tmp.7", "keep.tmp.", "keep.tmp.12a",
                           ".tmp.5", "keep.safetensors", "keep.tmp"})
    std::ofstream(dir / name) << "x";
  fs::create_directories(dir / "folder.tmp.9");  // not a file
  EXPECT_EQ(remove_stale_temporaries(dir), 2u);
  for (const char* name : {"keep.tmp.", "keep.tmp.12a", ".tmp.5", "keep.safetensors", "keep.tmp", "folder.tmp.9"})
    EXPECT_TRUE(fs::exists(dir / name)) << name;
  EXPECT_FALSE(fs::exists(dir / "model.safetensors.tmp.7"));
  EXPECT_EQ(remove_stale_temporaries(dir / "missing"), 0u);
  fs::remove_all(dir);
}

}  // namespace
}  // namespace epc
