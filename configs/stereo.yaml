# Ablation "stereo without HMP": monocular triplets plus the right image (eq. 6), no HMP stage.
base: tiny.yaml
name: tiny_stereo
stereo: true
stages:
  flow:
    steps: 0
  hmp:
    steps: 0
