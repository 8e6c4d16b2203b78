// Push constants shared by the conv2d shaders (must match ConvPush in engine/ops/conv2d.cpp).
// Sizes are those of the convolution itself (input x [N,C,H,W], weight [OC,C,KH,KW], output
// y [N,OC,OH,OW]) whatever the pass; padding is signed so that derived convolutions may use it.
#ifndef CONV2D_PUSH_GLSL
#define CONV2D_PUSH_GLSL
layout(push_constant) uniform ConvPush {
  uint N, C, H, W;          // input
  uint OC, OH, OW, KH;      // output channels and size, kernel height
  uint KW, SH, SW; int PH;  // kernel width, stride, padding (rows)
  int PW; uint DH, DW;      // padding (columns), dilation
  uint flags;               // CONV_HAS_BIAS, CONV_ACCUMULATE below
  uint split_rows;          // weight and bias gradients: output rows (n, oy) per split
  uint splits;              // weight and bias gradients: number of splits (partial sums)
  uint n0;                  // first batch image of this dispatch (forward, backward data)
  float slope;              // CONV_LEAKY_RELU's negative slope
} pc;
const uint CONV_HAS_BIAS = 1u;    // add bias[oc] (forward)
const uint CONV_ACCUMULATE = 2u;  // add to the output instead of overwriting it
const uint CONV_LEAKY_RELU = 4u;  // forward: y = leaky_relu(conv + bias), as unary_ops writes it
const uint CONV_RELU = 8u;        // forward: y = relu(conv + bias), as unary_ops writes it
float conv_activate(float v) {
  if ((pc.flags & CONV_RELU) != 0u) return max(v, 0.0);
  return (pc.flags & CONV_LEAKY_RELU) != 0u ? (v > 0.0 ? v : pc.slope * v) : v;
}
#endif
