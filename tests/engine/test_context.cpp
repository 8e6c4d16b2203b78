// Device discovery and choice, and the errors for a missing or wrong device.
#include <gtest/gtest.h>

#include <cstdlib>
#include <optional>
#include <string>

#include "engine/context.hpp"
#include "engine/error.hpp"
#include "tests/support/test_env.hpp"

namespace epc {
namespace {

// Sets an environment variable for one scope and restores it afterwards.
class ScopedEnv {
 public:
  ScopedEnv(const char* name, const char* value) : name_(name) {
    if (const char* old = std::getenv(name)) old_ = old;
    if (value) setenv(name, value, 1);
    else unsetenv(name);
  }
  ~ScopedEnv() {
    if (old_) setenv(name_, old_->c_str(), 1);
    else unsetenv(name_);
  }
 private:
  const char* name_;
  std::optional<std::string> old_;
};

TEST(Context, ListsDevicesWithComputeQueues) {
  auto devices = Context::list_devices();
  ASSERT_FALSE(devices.empty());
  for (size_t i = 0; i < devices.size(); ++i) {
    EXPECT_EQ(devices[i].index, i);
    EXPECT_FALSE(devices[i].name.empty());
  }
}

TEST(Context, ChoosesADeviceAndReportsItsLimits) {
  Context& c = test::ctx();
  EXPECT_TRUE(c.info().has_compute_queue);
  EXPECT_GE(c.limits().maxStorageBufferRange, 1u << 27);
  EXPECT_TRUE(c.validation_enabled());
}

TEST(Context, PicksTheBestRankedDevice) {
  // Discrete before integrated before virtual before CPU: no listed device ranks above it.
  auto rank = [](VkPhysicalDeviceType t) {
    switch (t) {
      case VK_PHYSICAL_DEVICE_TYPE_DISCRETE_GPU: return 0;
      case VK_PHYSICAL_DEVICE_TYPE_INTEGRATED_GPU: return 1;
      case VK_PHYSICAL_DEVICE_TYPE_VIRTUAL_GPU: return 2;
      case VK_PHYSICAL_DEVICE_TYPE_CPU: return 3;
      default: return 4;
    }
  };
  ContextOptions o;
  Context c(o);
  for (const auto& d : Context::list_devices())
    if (d.has_compute_queue && d.api_version >= VK_API_VERSION_1_1) {
      EXPECT_LE(rank(c.info().type), rank(d.type));
    }
}

TEST(Context, ExplicitDeviceIndexIsHonouredAndCheckedAgainstTheList) {
  ContextOptions o;
  o.device = 0;
  Context c(o);
  EXPECT_EQ(c.info().index, 0u);
  o.device = 999;
  try {
    Context bad(o);
    FAIL() << "device 999 accepted";
  } catch (const Error& e) {
    EXPECT_NE(std::string(e.what()).find("999"), std::string::npos) << e.what();
    EXPECT_NE(std::string(e.what()).find("--list-devices"), std::string::npos) << e.what();
  }
}

TEST(Context, EnvironmentOverridesAreParsed) {
  {
    ScopedEnv d("EPC_DEVICE", "0");
    ScopedEnv v("EPC_VALIDATION", "1");
    auto o = ContextOptions::from_env();
    ASSERT_TRUE(o.device.has_value());
    EXPECT_EQ(*o.device, 0u);
    EXPECT_TRUE(o.validation);
  }
  {
    ScopedEnv d("EPC_DEVICE", "gpu");
    EXPECT_THROW(ContextOptions::from_env(), Error);
  }
  {
    ScopedEnv m("EPC_MEMORY", "discrete");
    EXPECT_EQ(ContextOptions::from_env().memory, MemoryMode::Discrete);
  }
  {
    ScopedEnv m("EPC_MEMORY", "vram");
    try {
      ContextOptions::from_env();
      FAIL() << "EPC_MEMORY=vram accepted";
    } catch (const Error& e) {
      EXPECT_NE(std::string(e.what()).find("EPC_MEMORY must be auto, unified or discrete, got 'vram'"),
                std::string::npos)
          << e.what();
    }
  }
}

DeviceCandidate good_device() {
  DeviceCandidate d;
  d.info.name = "Made-up GPU";
  d.info.type = VK_PHYSICAL_DEVICE_TYPE_DISCRETE_GPU;
  d.info.api_version = VK_API_VERSION_1_3;
  d.info.has_compute_queue = true;
  d.info.device_memory = 8ull << 30;
  d.subgroups = {32, true, true, true, true};
  return d;
}

TEST(Context, UnsuitableDevicesSayWhatTheyLack) {
  EXPECT_EQ(device_unsuitable(good_device(), std::nullopt), "");
  EXPECT_EQ(device_unsuitable(good_device(), KernelVariant::Tiled), "");
  auto lacks = [](const DeviceCandidate& d, std::optional<KernelVariant> k, const std::string& what) {
    const std::string why = device_unsuitable(d, k);
    EXPECT_NE(why.find(what), std::string::npos) << "'" << why << "' does not say '" << what << "'";
  };
  DeviceCandidate d = good_device();
  d.info.has_compute_queue = false;
  lacks(d, std::nullopt, "no compute queue");
  d = good_device();
  d.info.api_version = VK_API_VERSION_1_0;
  lacks(d, std::nullopt, "only Vulkan 1.0; EPC-VK needs 1.1");
  d = good_device();
  d.subgroups.arithmetic = false;
  lacks(d, std::nullopt, "subgroup basic and arithmetic");
  lacks(good_device(), KernelVariant::Lanes8, "EPC_KERNELS=lanes8");  // 32 lanes
  d = good_device();
  d.info.device_memory = 128ull << 20;
  lacks(d, std::nullopt, "has 128.00 MiB of device memory, EPC-VK needs at least 256.00 MiB");
  // Everything missing at once is listed at once.
  d.info.has_compute_queue = false;
  lacks(d, std::nullopt, "no compute queue; has 128.00 MiB");
}

TEST(Context, DevicesRankDiscreteFirstAndKeepTheLoadersOrderWithinAType) {
  std::vector<DeviceInfo> devices(5);
  const VkPhysicalDeviceType types[] = {VK_PHYSICAL_DEVICE_TYPE_CPU, VK_PHYSICAL_DEVICE_TYPE_DISCRETE_GPU,
                                        VK_PHYSICAL_DEVICE_TYPE_INTEGRATED_GPU, VK_PHYSICAL_DEVICE_TYPE_DISCRETE_GPU,
                                        VK_PHYSICAL_DEVICE_TYPE_OTHER};
  for (uint32_t i = 0; i < 5; ++i) devices[i].type = types[i];
  EXPECT_EQ(rank_devices(devices), (std::vector<uint32_t>{1, 3, 2, 0, 4}));
}

TEST(Context, TheChosenDeviceHasEnoughMemoryAndNamesWhatItSkipped) {
  Context& c = test::ctx();
  EXPECT_GE(c.info().device_memory, kMinDeviceMemory);
  for (const auto& d : Context::list_devices()) EXPECT_GT(d.device_memory, 0u) << d.name;
  // The chosen device is the first usable one in rank order: any device ranked before it was
  // skipped with a reason.
  for (const auto& s : c.skipped_devices()) EXPECT_NE(s.find("device "), std::string::npos) << s;
  EXPECT_FALSE(c.allocator().describe().empty());
}

TEST(Context, NoDriverGivesAnErrorNamingTheLavapipePackage) {
  ScopedEnv icd("VK_ICD_FILENAMES", "/nonexistent/epc_no_driver.json");
  ScopedEnv drv("VK_DRIVER_FILES", "/nonexistent/epc_no_driver.json");
  ContextOptions o;
  try {
    Context c(o);
    FAIL() << "a context was created without any driver";
  } catch (const Error& e) {
    EXPECT_NE(std::string(e.what()).find("mesa-vulkan-drivers"), std::string::npos) << e.what();
  }
}

}  // namespace
}  // namespace epc
