// Shared definitions for all EPC-VK compute shaders.
#ifndef EPC_GLSL
#define EPC_GLSL

// EPC_LOCAL, the local size of the 1-D kernels, and EW_CHUNK: shared with the C++ side.
#include "workgroup.h"

// Element-wise kernels: each invocation owns EW_CHUNK consecutive floats, read and written as
// vec4 where the chunk is whole (tensors start 16-byte aligned, so chunks are vec4-aligned),
// element by element in the tail. Measured on lavapipe (relu, 27 MB): a contiguous chunk per
// lane ran 2-3x faster than one float per lane or lane-interleaved vec4s.

// Flat invocation index over a 2-D grid of 1-D workgroups of `local_size` invocations (the
// grid wraps into y past 65535 groups; see ops::detail::grid in engine/ops/op_common.hpp).
// The size is passed in because gl_WorkGroupSize reads as 1 on lavapipe (Mesa 22.3).
uint flat_invocation(uint local_size) {
  return (gl_WorkGroupID.y * gl_NumWorkGroups.x + gl_WorkGroupID.x) * local_size + gl_LocalInvocationID.x;
}
uint ew_begin() { return flat_invocation(EPC_LOCAL) * EW_CHUNK; }

#endif
