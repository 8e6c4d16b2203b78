#pragma once
// Fault injection for the crash-safety tests (docs/training.md, "Crash safety"). Compiled in
// always and inert unless the environment names a point, so that the tests kill and fail the
// same binary that is shipped:
//   EPC_TEST_KILL_AT=POINT     the process sends itself SIGKILL on reaching POINT
//   EPC_TEST_FAIL_WRITE=NAME   an atomic write of a file named NAME fails half-way through as
//                              on a full disk (ENOSPC)
// POINT is one of "step:N" (inside global step N, its gradients computed, Adam not yet run),
// "validation:N" (validation at global step N computed, not yet logged) and "write:NAME" (half
// of the file NAME written to its temporary, before the fsync and the rename).
#include <string_view>

namespace epc::fault {

// SIGKILL if EPC_TEST_KILL_AT equals `point`.
void kill_point(std::string_view point);
// True if EPC_TEST_FAIL_WRITE equals `file_name` (a file name, no folder).
bool write_fails(std::string_view file_name);

}  // namespace epc::fault
