# Ablation "mono": monocular triplets only, no HMP stage (the paper's Yang et al. baseline row).
base: tiny.yaml
name: tiny_mono
stereo: false
stages:
  flow:
    steps: 0
  hmp:
    steps: 0
loss:
  # Without these two (ours, after monodepth2; not the paper's) the monocular depth's bottom
  # rows collapse to the far end of the depth range at the CPU budgets (docs/experiments.md,
  # "Seventh round").
  min_reprojection: true
  upsample_scales: true
