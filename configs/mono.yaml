# Ablation "mono": monocular triplets only, no HMP stage (the paper's Yang et al. baseline row).
base: tiny.yaml
name: tiny_mono
stereo: false
stages:
  flow:
    steps: 0
  hmp:
    steps: 0
