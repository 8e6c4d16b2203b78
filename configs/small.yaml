# tiny.yaml's networks and resolution with about 6x its steps, for the moving-object mask S
# (docs/experiments.md, "Third round", "Fourth round"): the whole schedule ran in about 70
# minutes on 2 CPU cores. Train it on more synthetic drives than the demo's, e.g.
#   epc-synth --out DATA --width 256 --height 128 --sequences 16 --frames 100 \
#             --kitti2015-pairs 20 --seed 1 --raw-motion-gt
# (the same 20 held-out KITTI 2015 pairs as the demo's data; drive 5 is the validation drive).
base: tiny.yaml
name: small
model:
  # Metric translations within reach of Adam from the start (docs/nets.md).
  pose_translation_scale: 0.1
  # The translation's length chosen by the rigid warp's error (hmp/translation_search.hpp).
  pose_scale_search: 25
stages:
  depth_motion:
    steps: 2000
    lr_decay: 0.25
  flow:
    steps: 3000
    lr_decay: 0.25
  hmp:
    steps: 400
    lr: 1.0e-3  # the mask decoder trains in this stage alone
loss:
  # The flow options that measured best at 256x128 (docs/experiments.md).
  flow_levels: 3
  flow_smoothness_order: 2
  # S also learns where the flow explains I_t and the rigid motion does not, pooled over a
  # 13x13 box (docs/training.md, "The mask S").
  seg: 8.0
  seg_label: rigid_minus_flow
  seg_error_threshold: 0.015
  seg_pool: 13
  # Class-balanced, so that S passes 0.5 where the rare label is well above its mean.
  seg_balance: true
schedule:
  checkpoint_every: 500
  keep_checkpoints: 20
  validate_every: 500
