// Pipelines are built once per (shader, specialization constants); the on-disk pipeline
// cache is written atomically and a damaged file is ignored, never fatal.
#include <gtest/gtest.h>

#include <cstdlib>
#include <filesystem>
#include <fstream>

#include "engine/context.hpp"
#include "engine/error.hpp"
#include "engine/kernel.hpp"
#include "tests/support/test_env.hpp"

namespace epc {
namespace {

namespace fs = std::filesystem;

TEST(KernelCache, OnePipelinePerShaderAndConstants) {
  KernelCache& k = test::ctx().kernels();
  const Kernel& a = k.get("unary", 2, {0});
  const Kernel& b = k.get("unary", 2, {0});
  const Kernel& c = k.get("unary", 2, {2});
  EXPECT_EQ(&a, &b);
  EXPECT_NE(a.pipeline, c.pipeline);
  EXPECT_EQ(a.layout, c.layout);  // layouts are shared by binding count
}

// Spec structs (docs/kernels.md, "The C++ side") give the words of the shader's constant_ids.
TEST(KernelCache, SpecStructsGiveTheConstantWords) {
  enum class Code : uint32_t { Seven = 7 };
  EXPECT_EQ(spec_words(true, false, 5u, -1, Code::Seven, 1.0f),
            (std::vector<uint32_t>{1, 0, 5, 0xffffffffu, 7, 0x3f800000u}));
  EXPECT_EQ(binding_bits({0, 1, 4}), 0b10011u);
  struct UnarySpec {
    uint32_t op = 0;
    std::vector<uint32_t> constants() const { return spec_words(op); }
  };
  KernelCache& k = test::ctx().kernels();
  EXPECT_EQ(&k.get("unary", 2, UnarySpec{.op = 2}), &k.get("unary", 2, {2}));
}

// A constant list of another length than the shader's constant_ids is a mistake.
TEST(KernelCache, ConstantsOfAnotherCountAreErrors) {
  KernelCache& k = test::ctx().kernels();
  EXPECT_THROW(k.get("unary", 2, {0, 1}), Error);   // unary.comp: OP only
  EXPECT_THROW(k.get("binary", 3, {1, 0}), Error);  // binary.comp: OP, BROADCAST, ROW_CHUNKS
  EXPECT_THROW(k.get("fill", 1, {0}), Error);       // fill.comp: none
}

TEST(KernelCache, UnknownShaderAndWrongBindingsAreErrors) {
  KernelCache& k = test::ctx().kernels();
  try {
    k.get("no_such_shader", 1);
    FAIL();
  } catch (const Error& e) {
    EXPECT_NE(std::string(e.what()).find("no_such_shader"), std::string::npos);
  }
  k.get("fill", 1);
  EXPECT_THROW(k.get("fill", 3), Error);
}

class CacheDir : public ::testing::Test {
 protected:
  void SetUp() override {
    dir_ = fs::temp_directory_path() / ("epc-cache-test-" + std::to_string(::getpid()));
    fs::remove_all(dir_);
    old_ = std::getenv("EPC_CACHE_DIR") ? std::getenv("EPC_CACHE_DIR") : "";
    setenv("EPC_CACHE_DIR", dir_.c_str(), 1);
  }
  void TearDown() override {
    if (old_.empty()) unsetenv("EPC_CACHE_DIR");
    else setenv("EPC_CACHE_DIR", old_.c_str(), 1);
    fs::remove_all(dir_);
  }
  // A context with validation on whose messages this test checks itself.
  static void build_some(Context& c) {
    c.kernels().get("unary", 2, {3});
    c.kernels().get("binary", 3, {1, 0, 0});
  }
  static void expect_clean(Context& c) {
    auto msgs = c.take_validation_messages();
    EXPECT_TRUE(msgs.empty()) << (msgs.empty() ? "" : msgs.front());
  }
  fs::path dir_;
  std::string old_;
};

TEST_F(CacheDir, CacheSurvivesRestartAndCorruption) {
  ContextOptions o;
  o.validation = true;
  fs::path file;
  {
    Context c(o);
    build_some(c);
    file = c.kernels().cache_file();
    expect_clean(c);
  }  // destruction writes the cache
  ASSERT_TRUE(fs::exists(file));
  const auto good_size = fs::file_size(file);
  EXPECT_GT(good_size, 24u);
  EXPECT_FALSE(fs::exists(file.string() + ".tmp." + std::to_string(::getpid())));
  {
    Context c(o);
    EXPECT_TRUE(c.kernels().cache_load_note().empty()) << c.kernels().cache_load_note();
    build_some(c);
    expect_clean(c);
  }
  // Flip a byte in the payload: checksum mismatch, ignored.
  {
    std::fstream f(file, std::ios::in | std::ios::out | std::ios::binary);
    f.seekp(std::streamoff(good_size / 2));
    char ch = 0;
    f.read(&ch, 1);
    f.seekp(std::streamoff(good_size / 2));
    ch = char(ch ^ 0x5a);
    f.write(&ch, 1);
  }
  {
    Context c(o);
    EXPECT_NE(c.kernels().cache_load_note().find("checksum"), std::string::npos) << c.kernels().cache_load_note();
    build_some(c);
    expect_clean(c);
  }
  // Truncated, then plain garbage.
  fs::resize_file(file, fs::file_size(file) - 1);
  {
    Context c(o);
    EXPECT_NE(c.kernels().cache_load_note().find("truncated"), std::string::npos) << c.kernels().cache_load_note();
    build_some(c);
    expect_clean(c);
  }
  { std::ofstream(file, std::ios::trunc) << "not a pipeline cache"; }
  {
    Context c(o);
    EXPECT_NE(c.kernels().cache_load_note().find("header"), std::string::npos) << c.kernels().cache_load_note();
    build_some(c);
    expect_clean(c);
  }
}

}  // namespace
}  // namespace epc
