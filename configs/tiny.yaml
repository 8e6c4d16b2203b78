# Small networks at a small resolution: trains on the synthetic data (epc-synth) on a CPU.
# Every key and its default: docs/training.md.
name: tiny
seed: 1
stereo: true
model:
  height: 128
  width: 256
  depth_width: 0.25
  motion_width: 0.25
  flow_width: 0.25
  min_depth: 0.5
  max_depth: 100
data:
  format: kitti_raw
  val_drives: [2000_01_01/2000_01_01_drive_0005_sync]
  val_frames: 16
  augment: true
  threads: 2
stages:
  depth_motion:
    steps: 400
    lr: 2.0e-3
    batch: 4
  flow:
    steps: 400
    lr: 1.0e-3
    batch: 4
  hmp:
    steps: 100
    lr: 2.0e-4
    batch: 4
schedule:
  log_every: 10
  checkpoint_every: 100
  keep_checkpoints: 3
  validate_every: 100
