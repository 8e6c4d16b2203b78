# Ablation "mono + HMP": monocular triplets, then FlowNet and the HMP fine-tuning.
base: tiny.yaml
name: tiny_mono_hmp
stereo: false
loss:
  # Without these two (ours, after monodepth2; not the paper's) the monocular depth's bottom
  # rows collapse to the far end of the depth range at the CPU budgets (docs/experiments.md,
  # "Seventh round").
  min_reprojection: true
  upsample_scales: true
