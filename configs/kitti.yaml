# The paper's settings (EPC sec. 4.1): 832x256, full-width networks, batch 4, Adam lr 2e-3 for
# DepthNet + MotionNet, 1e-4 with batch 8 for FlowNet; HMP fine-tuning with the paper's loss
# weights. Data: a KITTI raw root (--data) with the Eigen training split file.
name: kitti
seed: 1
stereo: true
model:
  height: 256
  width: 832
  depth_width: 1.0
  motion_width: 1.0
  flow_width: 1.0
  min_depth: 0.1
  max_depth: 100
data:
  format: kitti_raw
  split: train_files.txt
  val_drives: []
  augment: true
  threads: 4
stages:
  depth_motion:
    steps: 200000
    lr: 2.0e-3
    batch: 4
  flow:
    steps: 200000
    lr: 1.0e-4
    batch: 8
  hmp:
    steps: 100000
    lr: 2.0e-3
    batch: 4
loss:
  vs: 1.0
  beta: 0.5
  dne: 0.2
  st: 0.5
  ms: 0.25
  vis: 0.8
  scales: 4
schedule:
  log_every: 50
  checkpoint_every: 5000
  keep_checkpoints: 5
  validate_every: 5000
