# The main job's schedule (scripts/demo.sh): tiny.yaml with shorter stages, so that the whole
# story (synthesize, train, infer, evaluate) fits about 20 minutes on 2 CPU cores (5 minutes
# measured), with the options of small.yaml that make the mask S learn (docs/training.md,
# "The mask S"; docs/experiments.md, "Fourth round").
base: tiny.yaml
name: demo
model:
  pose_translation_scale: 0.1
  pose_scale_search: 25
stages:
  depth_motion:
    steps: 250
  flow:
    steps: 80
  hmp:
    steps: 40
    lr: 1.0e-3
loss:
  flow_levels: 3
  flow_smoothness_order: 2
  seg: 8.0
  seg_label: rigid_minus_flow
  seg_error_threshold: 0.015
  seg_pool: 13
  seg_balance: true
schedule:
  checkpoint_every: 100
  validate_every: 125
