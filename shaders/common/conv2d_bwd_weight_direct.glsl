// The body of conv2d_bwd_weight_direct.comp and conv2d_bwd_weight_direct_texel.comp (see
// there); the including shader declares bindings 0 (dy) and 1 (x) and LOAD_DY(i), LOAD_X(i).
#include "conv2d_push.glsl"
layout(local_size_x_id = 0) in;
layout(constant_id = 1) const uint OCB = 32;  // output channels per invocation
layout(constant_id = 2) const uint P = 8;     // output pixels per step (multiple of 8)
layout(constant_id = 3) const uint KH_ = 3;
layout(constant_id = 4) const uint KW_ = 3;
layout(constant_id = 5) const uint SH_ = 1;
layout(constant_id = 6) const uint SW_ = 1;
layout(constant_id = 7) const uint DH_ = 1;
layout(constant_id = 8) const uint DW_ = 1;
layout(constant_id = 9) const uint KYL = 0u;   // 1: kernel rows spread over lanes
layout(constant_id = 10) const uint IC = 10u;  // x columns per row and step: (PC-1)*SW + (KW-1)*DW + 1
// Output rows per step (1, 2, 4 or 8): rows narrower than 8 pixels share a step's P pixels,
// PC = P / RS columns of each of RS rows, so that no pixel slot is idle (the 2x4 and 1x2
// planes of DepthNet's bottleneck).
layout(constant_id = 11) const uint RS = 1u;
const uint KHL = KYL != 0u ? KH_ : 1u;  // kernel rows per lane index
const uint RL = KYL != 0u ? 1u : KH_;   // kernel rows per invocation
const uint NS = P / 8u;
const uint PC = P / RS;  // columns per row and step

// [splits][OC*C*KH*KW]; with one split the weight gradient itself, added to where
// CONV_ACCUMULATE is set (each element is read and written by one invocation only).
layout(std430, binding = 2) buffer Part { float part[]; };

void main() {
  const uint lane = gl_SubgroupInvocationID;
  const uint j = gl_GlobalInvocationID.x;
  const uint c = j / KHL, kyl = j % KHL;
  const uint cc = min(c, pc.C - 1u);
  const uint obase = gl_WorkGroupID.y * OCB;
  const uint row0 = gl_WorkGroupID.z * pc.split_rows;
  const uint row1 = min(row0 + pc.split_rows, pc.N * pc.OH);
  const uint ohw = pc.OH * pc.OW;

  float acc[OCB * RL * KW_];
  [[unroll]] for (uint i = 0u; i < OCB * RL * KW_; ++i) acc[i] = 0.0;
  for (uint row = row0; row < row1; row += RS) {
    // Step rows row .. row + RS - 1 (those at or past row1 read zeros).
    uint xbase[RS];
    int iy[RS * RL];
    bool row_ok[RS * RL];
    [[unroll]] for (uint sr = 0u; sr < RS; ++sr) {
      const uint rr = min(row + sr, row1 - 1u);
      const uint n = rr / pc.OH, oy = rr % pc.OH;
      xbase[sr] = (n * pc.C + cc) * pc.H * pc.W;
      [[unroll]] for (uint kr = 0u; kr < RL; ++kr) {
        const uint ky = KYL != 0u ? kyl : kr;
        iy[sr * RL + kr] = int(oy * SH_ + ky * DH_) - pc.PH;
        row_ok[sr * RL + kr] = row + sr < row1 && iy[sr * RL + kr] >= 0 && iy[sr * RL + kr] < int(pc.H);
      }
    }
    for (uint ox0 = 0u; ox0 < pc.OW; ox0 += PC) {
      float seg[OCB * NS];
      [[unroll]] for (uint s = 0u; s < NS; ++s) {
        // This lane's pixel slot s * 8 + lane: column q of step row sr.
        const uint slot = s * 8u + lane, sr = slot / PC, ox = ox0 + slot % PC;
        const uint rr = row + sr;
        const uint dyrow = (rr / pc.OH) * pc.OC * ohw + (rr % pc.OH) * pc.OW + ox;
        [[unroll]] for (uint o = 0u; o < OCB; ++o) {
          const uint oc = obase + o;
          const bool ok = oc < pc.OC && ox < pc.OW && rr < row1;
          const float v = LOAD_DY(ok ? dyrow + oc * ohw : 0u);
          seg[o * NS + s] = ok ? v : 0.0;
        }
      }
      const int ix0 = int(ox0 * SW_) - pc.PW;
      float xr[RS * RL * IC];
      [[unroll]] for (uint sr = 0u; sr < RS; ++sr)
        [[unroll]] for (uint kr = 0u; kr < RL; ++kr)
          [[unroll]] for (uint i = 0u; i < IC; ++i) {
            const int ix = ix0 + int(i);
            const uint k = sr * RL + kr;
            const bool ok = row_ok[k] && ix >= 0 && ix < int(pc.W);
            const float v = LOAD_X(ok ? xbase[sr] + uint(iy[k]) * pc.W + uint(ix) : 0u);
            xr[k * IC + i] = ok ? v : 0.0;
          }
      [[unroll]] for (uint o = 0u; o < OCB; ++o)
        [[unroll]] for (uint p = 0u; p < P; ++p) {
          const float g = subgroupShuffle(seg[o * NS + p / 8u], p % 8u);
          const uint sr = p / PC, q = p % PC;
          [[unroll]] for (uint kr = 0u; kr < RL; ++kr)
            [[unroll]] for (uint kx = 0u; kx < KW_; ++kx)
              acc[(o * RL + kr) * KW_ + kx] += g * xr[(sr * RL + kr) * IC + q * SW_ + kx * DW_];
        }
    }
  }

  if (c >= pc.C) return;
  const uint total = pc.OC * pc.C * KH_ * KW_;
  const uint out0 = gl_WorkGroupID.z * total;
  [[unroll]] for (uint o = 0u; o < OCB; ++o) {
    const uint oc = obase + o;
    if (oc >= pc.OC) continue;
    [[unroll]] for (uint kr = 0u; kr < RL; ++kr) {
      const uint ky = KYL != 0u ? kyl : kr;
      [[unroll]] for (uint kx = 0u; kx < KW_; ++kx)
      {
        const uint i = out0 + ((oc * pc.C + c) * KH_ + ky) * KW_ + kx;
        const float v = acc[(o * RL + kr) * KW_ + kx];
        part[i] = (pc.flags & CONV_ACCUMULATE) != 0u ? part[i] + v : v;
      }
    }
  }
}
