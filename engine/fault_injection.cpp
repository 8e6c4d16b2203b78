#include "engine/fault_injection.hpp"

#include <csignal>
#include <cstdlib>

namespace epc::fault {
namespace {

// Read on every call, not once: in-process tests set and clear the variables.
bool env_is(const char* name, std::string_view value) {
  const char* v = std::getenv(name);
  return v && value == v;
}

}  // namespace

void kill_point(std::string_view point) {
  if (env_is("EPC_TEST_KILL_AT", point)) std::raise(SIGKILL);
}

bool write_fails(std::string_view file_name) { return env_is("EPC_TEST_FAIL_WRITE", file_name); }

}  // namespace epc::fault
