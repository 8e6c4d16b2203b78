"""PyTorch twins of EPC-VK's three networks (nets/depth_net.cpp, nets/motion_net.cpp,
nets/flow_net.cpp, nets/layers.cpp): the same layers, channel counts, kernel sizes, strides,
dilations, paddings, batch norms, activations, upsampling and outputs, configured like the
C++ configs: DepthNet(width, h, w), MotionNet(width, h, w, sources=2), FlowNet(width, h, w).

Only for benchmarking (bench/bench_torch.py): nothing of the project's build or tests needs
this file or PyTorch.

Every block can append (name, output shape, parameter count) to a trace list, with the same
names and in the same order as the C++ Trace that `epc-bench --describe NET` prints, so that
the twin can be checked against the C++ networks layer by layer.
"""
import math

import torch
import torch.nn as nn
import torch.nn.functional as F

NONE, RELU, LEAKY, SIGMOID = "none", "relu", "leaky_relu", "sigmoid"
LEAKY_SLOPE = 0.1  # nets/layers.cpp activate(): leaky_relu(x, 0.1)


def scaled(channels, width):
    """nets::scaled: max(1, llround(channels * width)) (llround rounds halves away from 0)."""
    return max(1, int(math.floor(channels * width + 0.5)))


def activate(x, act):
    if act == NONE:
        return x
    if act == RELU:
        return F.relu(x)
    if act == LEAKY:
        return F.leaky_relu(x, LEAKY_SLOPE)
    if act == SIGMOID:
        return torch.sigmoid(x)
    raise ValueError(act)


def match_size(x, h, w):
    """nets::match_size: nearest resize to h x w when the size differs."""
    if x.shape[2] == h and x.shape[3] == w:
        return x
    return F.interpolate(x, size=(h, w), mode="nearest")


def resize_bilinear(x, h, w):
    """ops::resize_bilinear = F.interpolate(bilinear, align_corners=False)."""
    return F.interpolate(x, size=(h, w), mode="bilinear", align_corners=False)


def param_count(module):
    return sum(p.numel() for p in module.parameters())


class ConvBlock(nn.Module):
    """nets::ConvBlock: conv2d ("same" padding dilation*(k-1)/2) -> batch norm -> activation;
    with batch norm the conv has no bias."""

    def __init__(self, name, cin, cout, k, stride, dilation, batch_norm, act):
        super().__init__()
        self.label = name
        self.conv = nn.Conv2d(cin, cout, k, stride=stride, padding=dilation * (k - 1) // 2, dilation=dilation,
                              bias=not batch_norm)
        # ops::BatchNorm2d: PyTorch's conventions, momentum 0.1, eps 1e-5.
        self.bn = nn.BatchNorm2d(cout, eps=1e-5, momentum=0.1) if batch_norm else None
        self.act = act

    def forward(self, x, trace=None):
        y = self.conv(x)
        if self.bn is not None:
            y = self.bn(y)
        y = activate(y, self.act)
        if trace is not None:
            trace.append((self.label, tuple(y.shape), param_count(self)))
        return y


class UpconvBlock(nn.Module):
    """nets::UpconvBlock: conv_transpose2d (kernel 4, stride 2, padding 1) -> BN -> act."""

    def __init__(self, name, cin, cout, batch_norm, act):
        super().__init__()
        self.label = name
        self.upconv = nn.ConvTranspose2d(cin, cout, 4, stride=2, padding=1, bias=not batch_norm)
        self.bn = nn.BatchNorm2d(cout, eps=1e-5, momentum=0.1) if batch_norm else None
        self.act = act

    def forward(self, x, trace=None):
        y = self.upconv(x)
        if self.bn is not None:
            y = self.bn(y)
        y = activate(y, self.act)
        if trace is not None:
            trace.append((self.label, tuple(y.shape), param_count(self)))
        return y


def init_like_epc(module):
    """nets::init_parameters: every 4-D weight ~ N(0, 2 / (s1*s2*s3)) (He, fan = dims 1..3, for
    transposed convs too), batch-norm weights 1, every other 1-D parameter 0."""
    with torch.no_grad():
        for name, p in module.named_parameters():
            if p.dim() == 4:
                p.normal_(0.0, math.sqrt(2.0 / (p.shape[1] * p.shape[2] * p.shape[3])))
            elif name.endswith("bn.weight"):
                p.fill_(1.0)
            else:
                p.zero_()
    return module


# ----------------------------------------------------------------------------- DepthNet

DEPTH_ENCODER = (32, 64, 128, 256, 512, 512, 512)
DEPTH_DECODER = (512, 512, 256, 128, 64, 32, 16)  # deepest first
DEPTH_KERNEL = (7, 5, 3, 3, 3, 3, 3)


class _DepthDecoder(nn.Module):
    def __init__(self, prefix, enc_ch, dec_ch, outputs):
        super().__init__()
        self.up, self.iconv, self.head = nn.ModuleList(), nn.ModuleList(), nn.ModuleList()
        cin = enc_ch[6]
        for i in range(7):
            level = 7 - i
            p = f"{prefix}.level{level}"
            c = dec_ch[i]
            self.up.append(UpconvBlock(p + ".up", cin, c, True, RELU))
            inp = c + (enc_ch[level - 2] if level >= 2 else 0) + (outputs if level <= 3 else 0)
            self.iconv.append(ConvBlock(p + ".iconv", inp, c, 3, 1, 1, True, RELU))
            if level <= 4:
                self.head.append(ConvBlock(p + ".out", c, outputs, 3, 1, 1, False, SIGMOID))
            cin = c

    def forward(self, skips, height, width, trace=None):
        preds = []  # coarse to fine
        x = skips[6]
        for i in range(7):
            level = 7 - i
            ref = skips[level - 2] if level >= 2 else None
            h, w = (ref.shape[2], ref.shape[3]) if ref is not None else (height, width)
            parts = [match_size(self.up[i](x, trace), h, w)]
            if ref is not None:
                parts.append(ref)
            if level <= 3:
                parts.append(resize_bilinear(preds[-1], h, w))
            x = self.iconv[i](torch.cat(parts, 1), trace)
            if level <= 4:
                preds.append(self.head[4 - level](x, trace))
        return preds[::-1]  # fine to coarse


class DepthNet(nn.Module):
    """nets::DepthNet: DispNet-like encoder-decoder with BN + ReLU, dilation 2 in the encoder's
    stride-1 convs, 4 sigmoid output scales of 2 channels mapped to depth through the disparity
    range, and the sibling edge decoder (1 channel, sigmoid)."""

    def __init__(self, width=1.0, height=256, width_px=832, min_depth=0.1, max_depth=100.0, edges=True,
                 prefix="depth"):
        super().__init__()
        if height % 32 or width_px % 32:
            raise ValueError("DepthNet: input size must be a multiple of 32")
        self.height, self.width_px = height, width_px
        self.min_depth, self.max_depth = min_depth, max_depth
        enc_ch = [scaled(c, width) for c in DEPTH_ENCODER]
        dec_ch = [scaled(c, width) for c in DEPTH_DECODER]
        self.enc_a, self.enc_b = nn.ModuleList(), nn.ModuleList()
        cin = 3
        for i in range(7):
            k = DEPTH_KERNEL[i]
            self.enc_a.append(ConvBlock(f"{prefix}.enc{i + 1}.a", cin, enc_ch[i], k, 2, 1, True, RELU))
            self.enc_b.append(ConvBlock(f"{prefix}.enc{i + 1}.b", enc_ch[i], enc_ch[i], k, 1, 2, True, RELU))
            cin = enc_ch[i]
        self.dec = _DepthDecoder(prefix + ".dec", enc_ch, dec_ch, 2)
        self.edge = _DepthDecoder(prefix + ".edge", enc_ch, dec_ch, 1) if edges else None

    def forward(self, image, trace=None):
        skips = []
        x = image
        for a, b in zip(self.enc_a, self.enc_b):
            x = b(a(x, trace), trace)
            skips.append(x)
        min_disp, max_disp = 1.0 / self.max_depth, 1.0 / self.min_depth
        depth = [1.0 / (s * (max_disp - min_disp) + min_disp)
                 for s in self.dec(skips, self.height, self.width_px, trace)]
        edges = self.edge(skips, self.height, self.width_px, trace) if self.edge is not None else []
        return {"depth": depth, "edges": edges}


# ----------------------------------------------------------------------------- MotionNet

MOTION_ENCODER = (16, 32, 64, 128, 256, 256, 256)
MOTION_KERNEL = (7, 5, 3, 3, 3, 3, 3)
POSE_SCALE = 0.01
MASK_PRIOR_LOGIT = -3.0  # nets::kMaskPriorLogit


class MotionNet(nn.Module):
    """nets::MotionNet: SfMLearner's PoseCNN (7 stride-2 convs with BN + ReLU, 1x1 conv to 6 per
    source, spatial mean * 0.01) and the mirror mask decoder (sigmoid(logit - 3), 4 scales)."""

    def __init__(self, width=1.0, height=256, width_px=832, sources=2, mask=True, prefix="motion"):
        super().__init__()
        if height % 32 or width_px % 32:
            raise ValueError("MotionNet: input size must be a multiple of 32")
        self.height, self.width_px, self.sources = height, width_px, sources
        ch = [scaled(c, width) for c in MOTION_ENCODER]
        self.enc = nn.ModuleList()
        cin = 3 * (1 + sources)
        for i in range(7):
            self.enc.append(ConvBlock(f"{prefix}.enc{i + 1}", cin, ch[i], MOTION_KERNEL[i], 2, 1, True, RELU))
            cin = ch[i]
        self.pose = ConvBlock(prefix + ".pose", ch[6], 6 * sources, 1, 1, 1, False, NONE)
        self.has_mask = mask
        self.up, self.iconv, self.head = nn.ModuleList(), nn.ModuleList(), nn.ModuleList()
        if not mask:
            return
        up_in = ch[6]
        for level in range(7, 0, -1):
            p = f"{prefix}.mask{level}"
            c = ch[level - 2] if level >= 2 else scaled(16, width)
            self.up.append(UpconvBlock(p + ".up", up_in, c, True, RELU))
            inp = c + (ch[level - 2] if level >= 2 else 0) + (sources if level <= 3 else 0)
            self.iconv.append(ConvBlock(p + ".iconv", inp, c, 3, 1, 1, True, RELU))
            if level <= 4:
                self.head.append(ConvBlock(p + ".out", c, sources, 3, 1, 1, False, NONE))
            up_in = c

    def forward(self, target, sources, trace=None):
        x = torch.cat([target] + list(sources), 1)
        skips = []
        for b in self.enc:
            x = b(x, trace)
            skips.append(x)
        n = target.shape[0]
        pose = self.pose(skips[6], trace).mean(dim=(2, 3)) * POSE_SCALE  # [N, 6 * sources]
        out = {"pose": [pose[:, 6 * s:6 * s + 6].reshape(n, 6) for s in range(self.sources)], "mask": []}
        if not self.has_mask:
            return out
        masks = []  # coarse to fine
        for i, level in enumerate(range(7, 0, -1)):
            h, w = (skips[level - 2].shape[2], skips[level - 2].shape[3]) if level >= 2 else (self.height, self.width_px)
            parts = [match_size(self.up[i](x, trace), h, w)]
            if level >= 2:
                parts.append(skips[level - 2])
            if level <= 3:
                parts.append(resize_bilinear(masks[-1], h, w))
            x = self.iconv[i](torch.cat(parts, 1), trace)
            if level <= 4:
                masks.append(torch.sigmoid(self.head[4 - level](x, trace) + MASK_PRIOR_LOGIT))
        out["mask"] = masks[::-1]
        return out


# ----------------------------------------------------------------------------- FlowNet (PWC-Net)

FLOW_PYRAMID = (16, 32, 64, 96, 128, 196)
FLOW_DENSE = (128, 128, 96, 64, 32)
FLOW_CONTEXT = (128, 128, 128, 96, 64, 32)
FLOW_CONTEXT_DILATION = (1, 2, 4, 8, 16, 1)
FLOW_SCALE = 20.0  # PWC-Net predicts flow / 20


def correlation(a, b, max_displacement=4):
    """ops::correlation (kernel 1, stride 1): a, b [N,C,H,W] -> [N,(2d+1)^2,H,W],
    out[n, (dy+d)*(2d+1) + (dx+d), y, x] = mean_c a[n,c,y,x] * b[n,c,y+dy,x+dx], b zero outside.
    Plain PyTorch: b padded by d, then per vertical displacement the 2d+1 horizontal ones as an
    unfold (a view) multiplied with a and averaged over the channels. (A loop over all 81
    displacements with one multiply each was 3x slower forward and 1.9x backward at the
    paper-size level-2 shape 4x32x64x208.)"""
    d = max_displacement
    h = a.shape[2]
    bp = F.pad(b, (d, d, d, d))
    rows = []
    for dy in range(2 * d + 1):
        bu = bp[:, :, dy:dy + h, :].unfold(3, 2 * d + 1, 1)  # [N,C,H,W,2d+1]: b[n,c,y+dy-d,x+dx-d]
        rows.append((a.unsqueeze(-1) * bu).mean(1).permute(0, 3, 1, 2))  # [N,2d+1,H,W], dx minor
    return torch.cat(rows, 1)


def correlation_reference(a, b, max_displacement=4):
    """The same, one displacement at a time (for checking correlation())."""
    d = max_displacement
    h, w = a.shape[2], a.shape[3]
    bp = F.pad(b, (d, d, d, d))
    out = [(a * bp[:, :, dy:dy + h, dx:dx + w]).mean(1) for dy in range(2 * d + 1) for dx in range(2 * d + 1)]
    return torch.stack(out, 1)


def flow_warp(image, flow):
    """ops::flow_warp: samples image at p + flow(p) in absolute pixels (pixel centres at integers),
    bilinear, taps outside the image read 0 = grid_sample(align_corners=True, zeros)."""
    n, _, h, w = image.shape
    ys, xs = torch.meshgrid(torch.arange(h, dtype=flow.dtype), torch.arange(w, dtype=flow.dtype), indexing="ij")
    x = xs + flow[:, 0]
    y = ys + flow[:, 1]
    grid = torch.stack((2.0 * x / max(w - 1, 1) - 1.0, 2.0 * y / max(h - 1, 1) - 1.0), dim=3)
    return F.grid_sample(image, grid, mode="bilinear", padding_mode="zeros", align_corners=True)


class _FlowLevel(nn.Module):
    def __init__(self, prefix, inp, width, last):
        super().__init__()
        self.dense = nn.ModuleList()
        for k in range(5):
            c = scaled(FLOW_DENSE[k], width)
            self.dense.append(ConvBlock(f"{prefix}.conv{k}", inp, c, 3, 1, 1, False, LEAKY))
            inp += c
        self.out_channels = inp
        self.predict = ConvBlock(prefix + ".predict", inp, 2, 3, 1, 1, False, NONE)
        if not last:
            self.up_flow = UpconvBlock(prefix + ".up_flow", 2, 2, False, NONE)
            self.up_feat = UpconvBlock(prefix + ".up_feat", inp, 2, False, NONE)


class FlowNet(nn.Module):
    """nets::FlowNet: PWC-Net with 2 convs per pyramid level (leaky ReLU 0.1), warp, cost volume
    (max displacement 4, leaky ReLU), dense estimators, the dilated context network at level 2;
    outputs flow in pixels at levels 2..6 and the level-2 flow upsampled to the input."""

    def __init__(self, width=1.0, height=256, width_px=832, max_displacement=4, prefix="flow"):
        super().__init__()
        if height % 64 or width_px % 64:
            raise ValueError("FlowNet: input size must be a multiple of 64")
        self.height, self.width_px, self.md = height, width_px, max_displacement
        self.ch = [scaled(c, width) for c in FLOW_PYRAMID]
        self.pyr = nn.ModuleList()
        cin = 3
        for l in range(6):
            p = f"{prefix}.pyr{l + 1}"
            self.pyr.append(nn.ModuleList([ConvBlock(p + ".a", cin, self.ch[l], 3, 2, 1, False, LEAKY),
                                           ConvBlock(p + ".b", self.ch[l], self.ch[l], 3, 1, 1, False, LEAKY)]))
            cin = self.ch[l]
        corr = (2 * max_displacement + 1) ** 2
        self.est = nn.ModuleList()
        self.context = nn.ModuleList()
        for level in range(6, 1, -1):
            inp = corr if level == 6 else corr + self.ch[level - 1] + 4
            lv = _FlowLevel(f"{prefix}.est{level}", inp, width, level == 2)
            self.est.append(lv)
            if level == 2:
                c_in = lv.out_channels
                for k in range(6):
                    c = scaled(FLOW_CONTEXT[k], width)
                    self.context.append(ConvBlock(f"{prefix}.context{k}", c_in, c, 3, 1, FLOW_CONTEXT_DILATION[k],
                                                  False, LEAKY))
                    c_in = c
                self.context.append(ConvBlock(prefix + ".context_predict", c_in, 2, 3, 1, 1, False, NONE))

    def pyramid(self, image, trace=None):
        feats = []
        x = image
        for level in self.pyr:
            for b in level:
                x = b(x, trace)
            feats.append(x)
        return feats

    def forward(self, image1, image2, trace=None):
        f1, f2 = self.pyramid(image1, trace), self.pyramid(image2, trace)
        up_flow = up_feat = None
        raw = []  # level 6 first
        for i, level in enumerate(range(6, 1, -1)):
            lv = self.est[i]
            a, b = f1[level - 1], f2[level - 1]
            if level < 6:
                b = flow_warp(b, up_flow * (FLOW_SCALE / float(1 << level)))
            corr = F.leaky_relu(correlation(a, b, self.md), LEAKY_SLOPE)
            x = corr if level == 6 else torch.cat([corr, a, up_flow, up_feat], 1)
            for c in lv.dense:
                x = torch.cat([c(x, trace), x], 1)
            flow = lv.predict(x, trace)
            if level == 2:
                c = x
                for blk in self.context:
                    c = blk(c, trace)
                flow = flow + c
            else:
                up_flow = lv.up_flow(flow, trace)
                up_feat = lv.up_feat(x, trace)
            raw.append(flow)
        levels = [raw[6 - level] * (FLOW_SCALE / float(1 << level)) for level in range(2, 7)]
        full = resize_bilinear(levels[0], self.height, self.width_px) * 4.0
        return {"levels": levels, "full": full}


# ----------------------------------------------------------------------------- helpers for the bench

def build(net, width, height, width_px):
    """The twin of nets_bench.cpp's configuration of `net` (depth, motion, flow)."""
    if net == "depth":
        m = DepthNet(width, height, width_px)
    elif net == "motion":
        m = MotionNet(width, height, width_px, 2)
    elif net == "flow":
        m = FlowNet(width, height, width_px)
    else:
        raise ValueError(net)
    return init_like_epc(m)


def inputs(net, batch, height, width_px, seed=1):
    """Random inputs in [-1, 1] like bench_common.cpp's fill_input: 1 image (depth), target +
    2 sources (motion), 2 images (flow)."""
    g = torch.Generator().manual_seed(seed)
    n = {"depth": 1, "motion": 3, "flow": 2}[net]
    return [torch.rand(batch, 3, height, width_px, generator=g) * 2 - 1 for _ in range(n)]


def run(model, net, xs, trace=None):
    """Forward; returns the output nets_bench.cpp takes the mean of (the finest one)."""
    if net == "depth":
        return model(xs[0], trace)["depth"][0]
    if net == "motion":
        return model(xs[0], xs[1:], trace)["mask"][0]
    return model(xs[0], xs[1], trace)["full"]


def _self_test():
    """python3 bench/twin_nets.py: the correlation and the warp against their definitions."""
    g = torch.Generator().manual_seed(0)
    a, b = torch.randn(2, 5, 7, 9, generator=g), torch.randn(2, 5, 7, 9, generator=g)
    r = correlation(a, b)
    assert r.shape == (2, 81, 7, 9)
    assert torch.allclose(r, correlation_reference(a, b), atol=1e-6)
    for n, y, x, dy, dx in ((0, 0, 0, -4, -4), (1, 3, 4, 2, -3), (0, 6, 8, 0, 0), (1, 6, 2, 1, 4)):
        inside = 0 <= y + dy < 7 and 0 <= x + dx < 9
        want = (a[n, :, y, x] * b[n, :, y + dy, x + dx]).mean() if inside else torch.tensor(0.0)
        assert torch.allclose(r[n, (dy + 4) * 9 + (dx + 4), y, x], want, atol=1e-6)
    img = torch.arange(12.0).reshape(1, 1, 3, 4)
    flow = torch.zeros(1, 2, 3, 4)
    flow[:, 0] = 1.0  # one pixel to the right: img[y, x + 1], 0 past the last column
    assert torch.equal(flow_warp(img, flow)[0, 0], torch.tensor([[1.0, 2, 3, 0], [5, 6, 7, 0], [9, 10, 11, 0]]))
    flow[:, 0], flow[:, 1] = 0.5, -0.25  # bilinear; the row above the image reads 0
    w = flow_warp(img, flow)[0, 0]
    assert abs(w[0, 0].item() - 0.75 * 0.5 * (0 + 1)) < 1e-6 and abs(w[1, 3].item() - 0.75 * 0.5 * 7 - 0.25 * 0.5 * 3) < 1e-6
    print("twin_nets: correlation and flow_warp match their definitions")


if __name__ == "__main__":
    _self_test()
