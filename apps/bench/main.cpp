// epc-bench: kernel benchmarks on the chosen Vulkan device (Google Benchmark underneath).
//   epc-bench [--list-devices] [--device N] [--json FILE] [--benchmark_* flags]
// Prints the devices, then one row per benchmark with the median of the repetitions.
#include <benchmark/benchmark.h>

#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <fstream>
#include <map>
#include <string>
#include <vector>

#include <nlohmann/json.hpp>

#include "apps/bench/bench_common.hpp"
#include "apps/bench/describe.hpp"
#include "apps/bench/profile_step.hpp"
#include "engine/error.hpp"
#include "engine/kernel_variant.hpp"
#include "engine/memory.hpp"

namespace {

struct Row {
  std::string name;
  double ms = 0;
  double gflops = 0, gbps = 0;
  std::string extra;  // other counters, "name=value"
  std::string label;  // the benchmark's label (e.g. the kernel variant and tile)
  int repetitions = 0;
};

// Keeps the median aggregate of every benchmark (or the single run without repetitions).
class MedianCollector : public benchmark::BenchmarkReporter {
 public:
  bool ReportContext(const Context&) override { return true; }
  void ReportRuns(const std::vector<Run>& runs) override {
    for (const Run& r : runs) {
      if (r.error_occurred) {
        errors.push_back(r.benchmark_name() + ": " + r.error_message);
        continue;
      }
      const bool aggregate = r.run_type == Run::RT_Aggregate;
      if (aggregate && r.aggregate_name != "median") continue;
      std::string name = aggregate ? r.run_name.str() : r.benchmark_name();
      if (auto at = name.find("/manual_time"); at != std::string::npos) name.erase(at, 12);
      Row row;
      row.name = name;
      row.ms = r.GetAdjustedRealTime() * unit_to_ms(r.time_unit);
      if (auto it = r.counters.find("GFLOP/s"); it != r.counters.end()) row.gflops = it->second.value;
      if (auto it = r.counters.find("GB/s"); it != r.counters.end()) row.gbps = it->second.value;
      for (const auto& [k, c] : r.counters)
        if (k != "GFLOP/s" && k != "GB/s") {
          char buf[96];
          std::snprintf(buf, sizeof buf, "%s%s=%.3g", row.extra.empty() ? "" : " ", k.c_str(), c.value);
          row.extra += buf;
        }
      row.repetitions = int(r.repetitions);
      row.label = r.report_label;
      // A median replaces the single runs collected for the same name.
      if (aggregate || !rows.count(name)) rows[name] = row;
      order_add(name);
    }
  }
  std::map<std::string, Row> rows;
  std::vector<std::string> order;
  std::vector<std::string> errors;

 private:
  void order_add(const std::string& n) {
    for (const auto& o : order)
      if (o == n) return;
    order.push_back(n);
  }
  static double unit_to_ms(benchmark::TimeUnit u) {
    switch (u) {
      case benchmark::kNanosecond: return 1e-6;
      case benchmark::kMicrosecond: return 1e-3;
      case benchmark::kMillisecond: return 1.0;
      case benchmark::kSecond: return 1e3;
    }
    return 1.0;
  }
};

void print_devices() {
  auto devices = epc::Context::list_devices();
  std::printf("Vulkan devices:\n");
  for (const auto& d : devices)
    std::printf("  [%u] %-40s %-15s Vulkan %u.%u%s\n", d.index, d.name.c_str(), d.type_name().c_str(),
                VK_API_VERSION_MAJOR(d.api_version), VK_API_VERSION_MINOR(d.api_version),
                d.has_compute_queue ? "" : " (no compute queue)");
  if (devices.empty()) std::printf("  (none)\n");
}

// The chosen device: driver, subgroups and the kernel variant the ops record (the one place
// that decides it is engine/kernel_variant.hpp).
nlohmann::json device_json(epc::Context& c) {
  VkPhysicalDeviceDriverProperties drv{VK_STRUCTURE_TYPE_PHYSICAL_DEVICE_DRIVER_PROPERTIES};
  VkPhysicalDeviceProperties2 p2{VK_STRUCTURE_TYPE_PHYSICAL_DEVICE_PROPERTIES_2};
  const bool has_driver_props = c.properties().apiVersion >= VK_API_VERSION_1_2;
  if (has_driver_props) p2.pNext = &drv;
  vkGetPhysicalDeviceProperties2(c.physical_device(), &p2);
  const auto& p = c.properties();
  std::vector<std::string> variants;
  for (epc::KernelVariant v : c.supported_kernel_variants()) variants.push_back(epc::kernel_variant_name(v));
  nlohmann::json j = {{"index", c.info().index},
                      {"name", c.info().name},
                      {"type", c.info().type_name()},
                      {"api", std::to_string(VK_API_VERSION_MAJOR(p.apiVersion)) + "." +
                                  std::to_string(VK_API_VERSION_MINOR(p.apiVersion)) + "." +
                                  std::to_string(VK_API_VERSION_PATCH(p.apiVersion))},
                      {"vendor_id", p.vendorID},
                      {"device_id", p.deviceID},
                      {"driver_version", p.driverVersion},
                      {"subgroup_size", c.subgroups().size},
                      {"kernel_variant", epc::kernel_variant_name(c.kernel_variant())},
                      {"kernel_variants_supported", variants},
                      {"memory", c.allocator().describe()}};
  if (has_driver_props) {
    j["driver_name"] = drv.driverName;
    j["driver_info"] = drv.driverInfo;
  }
  return j;
}

void print_chosen(epc::Context& c) {
  const nlohmann::json j = device_json(c);
  std::string supported;
  for (const auto& v : j["kernel_variants_supported"]) {  // (not " " + ...: GCC 12 -Wrestrict false positive)
    supported += ' ';
    supported += v.get<std::string>();
  }
  std::printf("Running on [%u] %s (%s, Vulkan %s", c.info().index, c.info().name.c_str(), c.info().type_name().c_str(),
              j["api"].get<std::string>().c_str());
  if (j.contains("driver_name"))
    std::printf(", driver %s %s", j["driver_name"].get<std::string>().c_str(), j["driver_info"].get<std::string>().c_str());
  std::printf(")\n  subgroup size %u; kernels: %s (supported:%s; EPC_KERNELS overrides)\n",
              c.subgroups().size, epc::kernel_variant_name(c.kernel_variant()), supported.c_str());
  std::printf("  memory: %s (EPC_MEMORY overrides)\n", c.allocator().describe().c_str());
  epc::bench::print_variant_table(c);
}

int usage(const char* argv0) {
  std::printf(
      "usage: %s [--list-devices] [--device N] [--json FILE] [--profile] [--describe NET] [--benchmark_filter=REGEX] [--benchmark_* ...]\n"
      "  --list-devices   print the Vulkan devices, the chosen one's driver and kernel variants, and exit\n"
      "  --device N       run on device N (default: best; EPC_DEVICE=N does the same)\n"
      "  --json FILE      also write the result table as JSON\n"
      "  --profile        print the per-op profile of a small training step and exit\n"
      "  --describe NET   print the layers of depth, motion or flow (832x256) and exit\n"
      "  Other --benchmark_* flags go to Google Benchmark (default: 3 repetitions, medians).\n",
      argv0);
  return 0;
}

}  // namespace

int main(int argc, char** argv) {
  std::string json_path;
  bool list_only = false, profile = false, has_repetitions = false;
  std::string describe_net;
  std::vector<char*> bench_args{argv[0]};
  for (int i = 1; i < argc; ++i) {
    std::string a = argv[i];
    auto value = [&](const char* flag) -> std::string {
      if (a.rfind(std::string(flag) + "=", 0) == 0) return a.substr(std::strlen(flag) + 1);
      if (i + 1 >= argc) {
        std::fprintf(stderr, "epc-bench: %s needs a value\n", flag);
        std::exit(2);
      }
      return argv[++i];
    };
    if (a == "--help" || a == "-h") return usage(argv[0]);
    if (a == "--list-devices") list_only = true;
    else if (a == "--profile") profile = true;
    else if (a.rfind("--describe", 0) == 0) describe_net = value("--describe");
    else if (a.rfind("--json", 0) == 0) json_path = value("--json");
    else if (a.rfind("--device", 0) == 0) setenv("EPC_DEVICE", value("--device").c_str(), 1);
    else if (a.rfind("--benchmark_", 0) == 0) {
      has_repetitions |= a.rfind("--benchmark_repetitions", 0) == 0;
      bench_args.push_back(argv[i]);
    } else {
      std::fprintf(stderr, "epc-bench: unknown argument '%s' (see --help)\n", argv[i]);
      return 2;
    }
  }
  try {
    print_devices();
    epc::Context& ctx = epc::bench::ctx();
    print_chosen(ctx);
    std::printf("\n");
    if (list_only) return 0;
    if (profile) return epc::bench::print_step_profile();
    if (!describe_net.empty()) return epc::bench::describe(describe_net);
  } catch (const epc::Error& e) {
    std::fprintf(stderr, "epc-bench: %s\n", e.what());
    return 1;
  }
  std::string reps = "--benchmark_repetitions=3";
  if (!has_repetitions) bench_args.push_back(reps.data());
  int bargc = int(bench_args.size());
  benchmark::Initialize(&bargc, bench_args.data());
  MedianCollector collector;
  benchmark::RunSpecifiedBenchmarks(&collector);

  std::printf("%-44s %12s %10s %10s  %s\n", "benchmark (median)", "ms", "GFLOP/s", "GB/s", "other [label]");
  for (const auto& n : collector.order) {
    const Row& r = collector.rows[n];
    std::printf("%-44s %12.3f %10.2f %10.2f  %s%s\n", r.name.c_str(), r.ms, r.gflops, r.gbps, r.extra.c_str(),
                r.label.empty() ? "" : (" [" + r.label + "]").c_str());
  }
  for (const auto& e : collector.errors) std::fprintf(stderr, "error: %s\n", e.c_str());
  if (!json_path.empty()) {
    nlohmann::json j;
    j["device"] = device_json(epc::bench::ctx());
    for (const auto& n : collector.order) {
      const Row& r = collector.rows[n];
      j["benchmarks"].push_back({{"name", r.name}, {"median_ms", r.ms}, {"gflops", r.gflops}, {"gbps", r.gbps},
                                 {"other", r.extra}, {"label", r.label}, {"repetitions", r.repetitions}});
    }
    std::ofstream out(json_path);
    out << j.dump(2) << "\n";
    if (!out) {
      std::fprintf(stderr, "epc-bench: cannot write %s\n", json_path.c_str());
      return 1;
    }
  }
  return collector.errors.empty() ? 0 : 1;
}
