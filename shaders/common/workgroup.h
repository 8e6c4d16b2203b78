// Work sizes that the shaders and the C++ that launches them must agree on, defined once:
// the shaders get them through epc.glsl, the host through engine/ops/op_common.hpp. Only
// preprocessor lines and comments, so that this file is both GLSL and C++.
#ifndef EPC_WORKGROUP_H
#define EPC_WORKGROUP_H

// Invocations per workgroup of the 1-D kernels: `layout(local_size_x = EPC_LOCAL) in;`,
// indexed with flat_invocation(EPC_LOCAL) over the grids of ops::detail::grid().
#define EPC_LOCAL 64u

// Element-wise kernels: floats per invocation (see ew_begin() in epc.glsl).
#define EW_CHUNK 16u

#endif
