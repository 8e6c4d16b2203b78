#!/usr/bin/env bash
# The main job, end to end on the best Vulkan device (lavapipe on a plain CPU):
#   1. synthesize a small KITTI-like dataset with exact ground truth (epc-synth),
#   2. train the tiny networks through all three stages (epc-train, configs/demo.yaml),
#   3. infer on held-out synthetic frames and on the real KITTI frames in ../shared/data (epc-infer),
#   4. evaluate depth, scene flow, moving-object segmentation and pose (epc-eval),
# then print the tables and where the pictures are. Everything goes to runs/demo/ (RUN_DIR).
#   scripts/demo.sh [--config configs/tiny.yaml]     the full tiny schedule instead of the demo's
set -euo pipefail
cd "$(dirname "$0")/.."
CONFIG=configs/demo.yaml
if [[ "${1:-}" == "--config" ]]; then CONFIG=$2; fi
bash scripts/setup.sh
BUILD_DIR=${EPC_BUILD_DIR:-build}
cmake -S . -B "$BUILD_DIR" -DCMAKE_BUILD_TYPE=Release > /dev/null
cmake --build "$BUILD_DIR" -j "$(nproc)" --target epc-synth epc-train epc-infer epc-eval
APPS="$BUILD_DIR/apps"
RUN=${RUN_DIR:-runs/demo}
SHARED=../shared/data
rm -rf "$RUN"
mkdir -p "$RUN"
step() { printf '\n== %s ==\n' "$*"; }

step "1/4 synthetic data"
"$APPS/epc-synth" --out "$RUN/data" --width 256 --height 128 --sequences 5 --frames 60 --kitti2015-pairs 20 --seed 1 \
  --raw-motion-gt  # the ground truth of every raw frame too: the training summaries show the obj_map beside S

step "2/4 training ($CONFIG)"
"$APPS/epc-train" --config "$CONFIG" --data "$RUN/data" --out "$RUN/train"
CKPT="$RUN/train/model.safetensors"

step "3/4 inference"
"$APPS/epc-infer" -c "$CKPT" -i "$RUN/data/kitti2015/training" --type kitti2015 -o "$RUN/infer/synth_kitti2015"
"$APPS/epc-infer" -c "$CKPT" -i "$RUN/data/2000_01_01/2000_01_01_drive_0005_sync" --type kitti-raw \
  -o "$RUN/infer/synth_heldout_drive"
"$APPS/epc-infer" -c "$CKPT" -i "$SHARED/kitti2015_tiny/training" --type kitti2015 \
  --calib "$SHARED/kitti2015_tiny/calib_cam_to_cam_2011_09_26.txt" -o "$RUN/infer/kitti2015_real"
"$APPS/epc-infer" -c "$CKPT" -i "$SHARED/kitti_raw_tiny/2011_09_26/2011_09_26_drive_0023_sync" --type kitti-raw \
  -o "$RUN/infer/kitti_raw_real"

step "4/4 evaluation"
"$APPS/epc-eval" depth --gt "$RUN/data/kitti2015/training" --pred "$RUN/infer/synth_kitti2015" --split kitti2015 \
  --method "EPC tiny (synthetic, held out)" --json "$RUN/eval_depth_synth.json" --error-maps "$RUN/error_maps/depth_synth"
"$APPS/epc-eval" sceneflow --gt "$RUN/data/kitti2015/training" --pred "$RUN/infer/synth_kitti2015" \
  --method "EPC tiny (synthetic)" --json "$RUN/eval_sceneflow_synth.json" --error-maps "$RUN/error_maps/sceneflow_synth"
"$APPS/epc-eval" seg --gt "$RUN/data/kitti2015/training" --pred "$RUN/infer/synth_kitti2015" \
  --method "EPC tiny (synthetic)" --json "$RUN/eval_seg_synth.json"
"$APPS/epc-eval" pose --gt "$RUN/data/2000_01_01/2000_01_01_drive_0005_sync/image_02/poses.txt" \
  --pred "$RUN/infer/synth_heldout_drive" --method "EPC tiny (held-out drive)" --json "$RUN/eval_pose_synth.json"
"$APPS/epc-eval" depth --gt "$SHARED/kitti2015_tiny/training" --pred "$RUN/infer/kitti2015_real" --split kitti2015 \
  --calib "$SHARED/kitti2015_tiny/calib_cam_to_cam_2011_09_26.txt" --allow-missing \
  --method "EPC tiny (trained on synthetic only) on real KITTI" --json "$RUN/eval_depth_kitti.json"

step "pictures"
echo "training summaries:   $RUN/train/summary_*.png"
echo "synthetic inference:  $RUN/infer/synth_kitti2015/{depth_color,flow_color,mask,motion3d}/"
echo "real KITTI inference: $RUN/infer/kitti2015_real/ and $RUN/infer/kitti_raw_real/"
echo "error maps:           $RUN/error_maps/"
echo "metrics:              $RUN/eval_*.json, $RUN/train/metrics.jsonl"
